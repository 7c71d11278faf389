"""Learning core: kernels, DTW alignment, GMM/GMR reference distribution, KMP, null-space actions.

numpy/scipy/scikit-learn only (DESIGN.md §2): nothing here imports the simulator or the viewer.
"""

from sct_sim.learning.kernels import RBF, Kernel, Matern
from sct_sim.learning.kmp import KMP
from sct_sim.learning.nullspace import NullSpaceAction, spread_actions

__all__ = [
    "KMP",
    "RBF",
    "Kernel",
    "Matern",
    "NullSpaceAction",
    "spread_actions",
]
