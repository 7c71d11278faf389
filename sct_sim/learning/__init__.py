"""Learning core: kernels, DTW alignment, GMM/GMR reference distribution, KMP, null-space actions.

numpy/scipy/scikit-learn only (docs/design.md §2.2): nothing here imports the simulator or the
viewer. Typical pipeline::

    aligned = align_demos(demos, n_samples=200)
    s, mu, sigma = reference_distribution(aligned.s, aligned.positions, n_points=100)
    kmp = KMP().fit(s, mu, sigma)
    mean, cov = kmp.predict(s, actions=spread_actions(0.8, [0, 0, 0.05], 5, 0.5, 1 / 99))

Names are imported on first use (:mod:`sct_sim.lazy`), so :mod:`~sct_sim.learning.regularisers`
is read without numpy and SciPy (``sct-sim learn --help``).
"""

from typing import TYPE_CHECKING

from sct_sim.lazy import lazy_exports

if TYPE_CHECKING:
    from sct_sim.learning.dtw import AlignedDemos, align_demos, dtw_path
    from sct_sim.learning.kernels import RBF, Kernel, Matern
    from sct_sim.learning.kmp import KMP
    from sct_sim.learning.nullspace import NullSpaceAction, spread_actions
    from sct_sim.learning.reference import gmr, reference_distribution

__all__ = [
    "KMP",
    "RBF",
    "AlignedDemos",
    "Kernel",
    "Matern",
    "NullSpaceAction",
    "align_demos",
    "dtw_path",
    "gmr",
    "reference_distribution",
    "spread_actions",
]

__getattr__, __dir__ = lazy_exports(globals())
