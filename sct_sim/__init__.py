"""sct_sim: learn and adapt Shared Control Templates (SCTs) from demonstrations, in MuJoCo.

Layers (docs/design.md §2.2), each importing only the ones above it:

* :mod:`sct_sim.learning` — kernels, DTW, GMM/GMR reference distribution, KMP, null-space actions.
* :mod:`sct_sim.constraints` — generalized cylinders built from a KMP.
* :mod:`sct_sim.sct` — the template state machine and correction mode.
* :mod:`sct_sim.sim` — MuJoCo scenes, the mink controller, recording and playback.
* :mod:`sct_sim.ui` — the viser web page (only :mod:`sct_sim.cli` imports it).
"""

from sct_sim.errors import FileFormatError, InvalidInputError, NotFittedError, SctSimError

__version__ = "0.1.0"

__all__ = [
    "FileFormatError",
    "InvalidInputError",
    "NotFittedError",
    "SctSimError",
    "__version__",
]
