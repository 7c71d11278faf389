"""Orientation along a constraint's directrix: slerp in a table of one quaternion per directrix
point, at a place s ∈ [0, 1] (docs/design.md §3.11, §9.11).

The table is the demonstrations' averaged orientation at each reference input; interpolating
between the two neighbouring entries keeps the gripper's orientation continuous as the target's
place moves (the paper takes the closest mean point's, which jumps). The slerp is compiled
(:mod:`sct_sim.compiled`): a tick asks for it once per control period.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.compiled import as_float_array, compiled
from sct_sim.errors import InvalidInputError

_ZERO_ROW = "quaternions: expected non-zero quaternions, got a zero row"


@compiled
def _slerp_at(quat: np.ndarray, s: float) -> tuple[bool, float, float, float, float]:
    """(the rows were non-zero, the unit quaternion) at s: slerp of the table's two rows
    around s (n − 1) along the shorter arc."""
    n = quat.shape[0]
    x = s * (n - 1)
    j = min(int(x), n - 2)
    w = x - j
    a0, a1, a2, a3 = quat[j, 0], quat[j, 1], quat[j, 2], quat[j, 3]
    b0, b1, b2, b3 = quat[j + 1, 0], quat[j + 1, 1], quat[j + 1, 2], quat[j + 1, 3]
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3)
    nb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
    if not (na > 0.0 and nb > 0.0):
        return False, 0.0, 0.0, 0.0, 0.0
    dot = (a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3) / (na * nb)
    sign = 1.0 if dot >= 0.0 else -1.0  # q and −q are the same rotation
    angle = math.acos(min(abs(dot), 1.0))
    sin = math.sin(angle)
    if sin < 1e-9:  # nearly equal: the linear blend is exact to rounding
        w0, w1 = 1.0 - w, w
    else:
        w0, w1 = math.sin((1.0 - w) * angle) / sin, math.sin(w * angle) / sin
    w0, w1 = w0 / na, sign * w1 / nb
    q0, q1, q2, q3 = w0 * a0 + w1 * b0, w0 * a1 + w1 * b1, w0 * a2 + w1 * b2, w0 * a3 + w1 * b3
    k = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return True, q0 * k, q1 * k, q2 * k, q3 * k


@compiled
def _slerps_at(quat: np.ndarray, s: np.ndarray) -> tuple[bool, np.ndarray]:
    out = np.empty((s.shape[0], 4))
    for r in range(s.shape[0]):
        ok, out[r, 0], out[r, 1], out[r, 2], out[r, 3] = _slerp_at(quat, s[r])
        if not ok:
            return False, out
    return True, out


@compiled
def _finite(a: np.ndarray) -> bool:
    for v in a.flat:
        if not math.isfinite(v):
            return False
    return True


def orientation_at(s: ArrayLike, quaternions: ArrayLike, n: int) -> np.ndarray:
    """Slerp an orientation table of ``n`` quaternions (one per directrix point) at inputs s.

    Args:
        s: position(s) along the directrix in [0, 1].
        quaternions: (n, 4), scalar-last (x, y, z, w) as in scipy's Rotation; need not be
            normalized, signs may differ between neighbours (the shorter arc is used).
        n: the number of directrix points.

    Returns:
        Unit quaternion(s), scalar-last: (4,) for one s, ``s.shape + (4,)`` for an array.
    """
    try:
        quat = as_float_array(quaternions)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"quaternions: expected numbers, got {exc}") from None
    if n < 2 or quat.shape != (n, 4) or not _finite(quat):
        raise InvalidInputError(
            f"quaternions: expected finite shape ({n}, 4), got shape {quat.shape}"
        )
    if isinstance(s, (float, int)):  # one query (the control loop's path)
        if not 0.0 <= s <= 1.0:  # also rejects NaN
            raise InvalidInputError(f"s: expected a value in [0, 1], got {s!r}")
        ok, q0, q1, q2, q3 = _slerp_at(quat, float(s))
        if not ok:
            raise InvalidInputError(_ZERO_ROW)
        return np.array((q0, q1, q2, q3))
    s_arr = np.asarray(s, dtype=float)
    if not (np.isfinite(s_arr).all() and ((s_arr >= 0.0) & (s_arr <= 1.0)).all()):
        raise InvalidInputError("s: expected finite values in [0, 1]")
    ok, out = _slerps_at(quat, np.atleast_1d(s_arr).ravel().copy())
    if not ok:
        raise InvalidInputError(_ZERO_ROW)
    return out[0] if s_arr.ndim == 0 else out.reshape(*s_arr.shape, 4)
