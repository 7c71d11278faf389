"""Orientation along a constraint's directrix: slerp in a table of one quaternion per directrix
point, at a place s ∈ [0, 1] (docs/design.md §3.11, §9.11).

The table is the demonstrations' averaged orientation at each reference input; interpolating
between the two neighbouring entries keeps the gripper's orientation continuous as the target's
place moves (the paper takes the closest mean point's, which jumps).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.errors import InvalidInputError


def slerp(a: list[float], b: list[float], w: float) -> list[float]:
    """Slerp of two (unnormalized) quaternions along the shorter arc, plain floats."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3)
    nb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
    if not (na > 0.0 and nb > 0.0):
        raise InvalidInputError("quaternions: expected non-zero quaternions, got a zero row")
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
    return [q0 * k, q1 * k, q2 * k, q3 * k]


def orientation_at(s: ArrayLike, quaternions: ArrayLike, n: int) -> np.ndarray:
    """Slerp an orientation table of ``n`` quaternions (one per directrix point) at inputs s.

    Args:
        s: position(s) along the directrix in [0, 1].
        quaternions: (n, 4), scalar-last (x, y, z, w) as in scipy's Rotation; need not be
            normalized, signs may differ between neighbours (the shorter arc is used).
        n: the number of directrix points.

    Returns:
        Unit quaternion(s) (4,) or (K, 4), scalar-last.
    """
    quat = np.asarray(quaternions, dtype=float)
    if quat.shape != (n, 4) or not np.isfinite(quat).all():
        raise InvalidInputError(
            f"quaternions: expected finite shape ({n}, 4), got shape {quat.shape}"
        )
    if isinstance(s, (float, int)):  # one query: plain floats (the control loop's path)
        if not 0.0 <= s <= 1.0:  # also rejects NaN
            raise InvalidInputError(f"s: expected a value in [0, 1], got {s!r}")
        x = s * (n - 1)
        j = min(int(x), n - 2)
        return np.array(slerp(quat[j].tolist(), quat[j + 1].tolist(), x - j))
    s_arr = np.asarray(s, dtype=float)
    if not (np.isfinite(s_arr).all() and ((s_arr >= 0.0) & (s_arr <= 1.0)).all()):
        raise InvalidInputError("s: expected finite values in [0, 1]")
    x = np.atleast_1d(s_arr) * (n - 1)
    j = np.minimum(x.astype(int), n - 2)
    w = (x - j).tolist()
    rows = zip(quat[j].tolist(), quat[j + 1].tolist(), w, strict=True)
    out = np.array([slerp(a, b, t) for a, b, t in rows])
    return out[0] if s_arr.ndim == 0 else out
