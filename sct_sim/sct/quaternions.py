"""The two quaternion orders that meet in an SCT: MuJoCo's and the file's.

MuJoCo (the simulator, the controller, the page) writes a quaternion scalar-first,
``(w, x, y, z)``; scipy's :class:`~scipy.spatial.transform.Rotation`, which averages and
interpolates the learned orientations, writes it scalar-last, ``(x, y, z, w)``, and so does the
SCT file (``"convention": "xyzw"``). These are the only conversions between them.
"""

from __future__ import annotations

import numpy as np

#: Where each component of the other order is (one gather: the runtime converts every tick).
_TO_WXYZ = np.array([3, 0, 1, 2])
_TO_XYZW = np.array([1, 2, 3, 0])


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Scalar-last ``(..., 4)`` quaternions as scalar-first (a new float array)."""
    return np.asarray(q, dtype=float).take(_TO_WXYZ, axis=-1)


def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Scalar-first ``(..., 4)`` quaternions as scalar-last (a new float array)."""
    return np.asarray(q, dtype=float).take(_TO_XYZW, axis=-1)
