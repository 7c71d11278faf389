"""Tangents and a rotation-minimizing frame along a polyline (the cylinder's directrix Γ).

The cross-sections of the generalized cylinder (docs/design.md §3.9) are expressed in a per-point
orthonormal basis [e1, e2] of the plane ⟂ tangent. A rotation-minimizing frame (no twist about
the tangent between neighbours) makes the 2×2 section matrices of neighbouring points comparable,
so that interpolating them along a segment is meaningful. It is computed with the double
reflection method (Wang, Jüttler, Zheng, Liu, "Computation of rotation minimizing frames",
ACM TOG 2008): reflect the frame in the bisector plane of the segment, then in the plane that
maps the reflected tangent onto the next tangent.
"""

from __future__ import annotations

import numpy as np

from sct_sim.errors import InvalidInputError

# A segment shorter than this fraction of the directrix length counts as a repeated point.
REPEAT_RTOL = 1e-9


def segment_directions(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction per segment, with repeated points given the neighbouring direction.

    Args:
        points: (N, 3), N ≥ 2.

    Returns:
        (directions (N−1, 3), repeated (N−1,) bool): a segment of (near) zero length reuses the
        direction of the previous valid segment, or of the next one at the start.

    Raises:
        InvalidInputError: if all points coincide (the directrix has no direction at all).
    """
    seg = np.diff(points, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    total = lengths.sum()
    repeated = lengths <= REPEAT_RTOL * total
    if not total > 0.0 or repeated.all():
        raise InvalidInputError(
            "directrix: expected points that do not all coincide, got zero length"
        )
    idx = np.where(repeated, 0, np.arange(len(seg)))
    np.maximum.accumulate(idx, out=idx)  # forward fill from the previous valid segment
    first_valid = int(np.argmin(repeated))
    idx[: first_valid + 1] = first_valid  # leading repeats take the first valid segment
    return seg[idx] / lengths[idx, None], repeated


def polyline_tangents(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent per point: the bisector of the adjacent segment directions.

    The bisector (not the central difference) is used so that unequal segment lengths do not
    tilt the section planes. At a full reversal (a cusp, bisector of zero length) the incoming
    direction is used.

    Returns:
        (tangents (N, 3), repeated (N−1,) bool) — see :func:`segment_directions`.
    """
    dirs, repeated = segment_directions(points)
    mid = dirs[:-1] + dirs[1:]
    norm = np.linalg.norm(mid, axis=1, keepdims=True)
    cusp = norm[:, 0] < 1e-12
    mid = np.where(cusp[:, None], dirs[:-1], mid / np.where(cusp[:, None], 1.0, norm))
    return np.concatenate([dirs[:1], mid, dirs[-1:]]), repeated


def rotation_minimizing_frames(
    points: np.ndarray, tangents: np.ndarray, repeated: np.ndarray
) -> np.ndarray:
    """Rotation-minimizing frame by double reflection.

    Args:
        points: (N, 3).
        tangents: unit tangents (N, 3).
        repeated: (N−1,) segments of zero length (no first reflection for them).

    Returns:
        frames (N, 2, 3): rows e1 and e2 = t × e1, an orthonormal basis of the plane ⟂ t with
        (e1, e2, t) right-handed. e1 at the first point is the world axis least aligned with t0,
        made orthogonal to it.
    """
    n = len(points)
    eye = np.eye(3)
    # Each step is linear in the frame: e1_{i+1} = H2_i H1_i e1_i with Householder reflections,
    # so the matrices are built in one vectorized pass and only the 3-vector chain is serial.
    v1 = np.diff(points, axis=0)
    c1 = np.einsum("ij,ij->i", v1, v1)
    c1 = np.where(repeated, 1.0, c1)
    v1 = np.where(repeated[:, None], 0.0, v1)
    h1 = eye - 2.0 * v1[:, :, None] * v1[:, None, :] / c1[:, None, None]
    t_left = np.einsum("nij,nj->ni", h1, tangents[:-1])
    v2 = tangents[1:] - t_left
    c2 = np.einsum("ij,ij->i", v2, v2)
    flat = c2 < 1e-30
    v2 = np.where(flat[:, None], 0.0, v2)
    h2 = eye - 2.0 * v2[:, :, None] * v2[:, None, :] / np.where(flat, 1.0, c2)[:, None, None]
    steps = (h2 @ h1).tolist()

    t0 = tangents[0]
    axis = eye[int(np.argmin(np.abs(t0)))]
    e = axis - (axis @ t0) * t0
    e = (e / np.linalg.norm(e)).tolist()
    rows = [e]
    for m in steps[: n - 1]:
        e = [
            m[0][0] * e[0] + m[0][1] * e[1] + m[0][2] * e[2],
            m[1][0] * e[0] + m[1][1] * e[1] + m[1][2] * e[2],
            m[2][0] * e[0] + m[2][1] * e[1] + m[2][2] * e[2],
        ]
        rows.append(e)
    e1 = np.asarray(rows)
    # Remove the rounding drift of the chain: exact orthogonality to t, unit length.
    e1 -= np.einsum("ij,ij->i", e1, tangents)[:, None] * tangents
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(tangents, e1)
    return np.stack([e1, e2], axis=1)
