"""The place of a point along a generalized cylinder's directrix: the swept section plane that
holds it (docs/design.md §3.10, §9.11).

Between two sections the cylinder is swept by a plane through c(u) = μ_j + u (μ_{j+1} − μ_j)
with normal n(u) ∝ (1 − u) t_j + u t_{j+1}, frame e1(u) ∝ the blend of e1_j and e1_{j+1} made
orthogonal to n(u), and section matrix Q(u) = (1 − u) Q_j + u Q_{j+1} (Q = S / c², positive
definite, and equal to the exact sections of paper §IV-A at the vertices). The place of a point
p is a u where p lies in that plane: (p − c(u))·((1 − u) t_j + u t_{j+1}) = 0 is a quadratic in
u, solved in closed form, and F_i = (p − μ_i)·t_i changes sign across every segment that holds a
root. Of all such places (a point far from a curved directrix can lie in several planes) the
one with the nearest centre c(u) is used; behind the first end plane (F_0 < 0) or beyond the
last (F_{N−1} > 0) the end section's own plane is a candidate too, with the distance beyond it
as its ``shift``.

This is used instead of the closest point on the polyline because the latter sticks to a vertex
while p sweeps through the wedge on the outside of a bend (the position along Γ would stop, then
jump), and there the offset p − μ_i is in no section plane. With the swept plane the position
is continuous in p, the offset always lies in the section plane, and a projected point stays
in the same plane. (Farther from a bend than its radius of curvature a point lies in several
planes and the nearest one can switch; any projection onto a non-convex set jumps somewhere,
here only far outside the tube.)

The searches are compiled (:mod:`sct_sim.compiled`) and take one point as three
floats: a block of points is a loop over the same function, so one point and a block are placed
bit for bit alike by construction.
"""

from __future__ import annotations

import math

import numpy as np

from sct_sim.compiled import compiled

_DEGENERATE = 1e-20  # squared norm below which a blended unit vector has no direction

# Columns of SweptPlanes.planes, one row per section i: the unit tangent t_i, k_i = μ_i·t_i (so
# F_i = t_i·p − k_i) and the centre μ_i.
_TX, _TY, _TZ, _K, _CX, _CY, _CZ = range(7)
# Columns of SweptPlanes.segments, one row per segment j (μ_j to μ_{j+1}): d = μ_{j+1} − μ_j,
# m = t_{j+1} − t_j, d·t_j, d·m, e1_j and its change, Q_j's entries (qa, qb, qc) and their change.
_DX, _DY, _DZ, _MX, _MY, _MZ, _DT, _DM = range(8)
_EX, _EY, _EZ, _GX, _GY, _GZ = range(8, 14)
_QA, _QB, _QC, _RA, _RB, _RC = range(14, 20)


@compiled
def _side(planes: np.ndarray, i: int, x: float, y: float, z: float) -> float:
    """F_i = (p − μ_i)·t_i = t_i·p − k_i, term by term in one fixed order."""
    return x * planes[i, _TX] + y * planes[i, _TY] + z * planes[i, _TZ] - planes[i, _K]


@compiled
def _segment_root(a: float, b: float, c: float) -> float:
    """Root in [0, 1] of c + b u + a u², which changes sign between u = 0 and u = 1."""
    disc = b * b - 4.0 * a * c
    qq = -0.5 * (b + math.copysign(math.sqrt(disc) if disc > 0.0 else 0.0, b))
    if qq == 0.0:  # then c = 0 (a sign change with b = 0 and disc = 0 means a root at 0)
        return 0.0
    u = c / qq  # the smaller root in magnitude; stable form, exact also when a = 0
    if 0.0 <= u <= 1.0:
        return u
    if a != 0.0:
        # Rounding may push the true root a hair outside [0, 1]: take the nearer one.
        u2 = qq / a
        d2 = -u2 if u2 < 0.0 else (u2 - 1.0 if u2 > 1.0 else 0.0)
        if d2 < (-u if u < 0.0 else u - 1.0):
            u = u2
    return 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)


@compiled
def place(
    planes: np.ndarray, segments: np.ndarray, x: float, y: float, z: float
) -> tuple[int, float, float]:
    """(segment j, parameter u, end-plane shift) of the nearest place of p = (x, y, z): of the
    candidates of the module docstring the one with the nearest centre; of equally near ones
    the lowest segment, and an end only when strictly nearer than every segment's (the first
    candidate is taken even when its distance overflows, for a point beyond ~1e154)."""
    n = planes.shape[0]
    best_j, best_u, best_shift, best_d2 = -1, 0.0, 0.0, math.inf
    f_first = _side(planes, 0, x, y, z)
    f_prev = f_first
    for i in range(1, n):
        f = _side(planes, i, x, y, z)
        if (f >= 0.0) != (f_prev >= 0.0):  # F changes sign across segment j = i − 1
            j = i - 1
            qx, qy, qz = x - planes[j, _CX], y - planes[j, _CY], z - planes[j, _CZ]
            s = segments[j]
            b = qx * s[_MX] + qy * s[_MY] + qz * s[_MZ] - s[_DT]
            u = _segment_root(-s[_DM], b, f_prev)
            vx, vy, vz = qx - u * s[_DX], qy - u * s[_DY], qz - u * s[_DZ]
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2 or best_j < 0:
                best_j, best_u, best_shift, best_d2 = j, u, 0.0, d2
        f_prev = f
    if f_first < 0.0:  # behind the first end plane
        vx, vy, vz = x - planes[0, _CX], y - planes[0, _CY], z - planes[0, _CZ]
        d2 = vx * vx + vy * vy + vz * vz
        if d2 < best_d2 or best_j < 0:
            best_j, best_u, best_shift, best_d2 = 0, 0.0, f_first, d2
    if f_prev >= 0.0:  # on or beyond the last end plane
        vx, vy, vz = x - planes[n - 1, _CX], y - planes[n - 1, _CY], z - planes[n - 1, _CZ]
        d2 = vx * vx + vy * vy + vz * vz
        if d2 < best_d2 or best_j < 0:
            best_j, best_u, best_shift, best_d2 = n - 2, 1.0, f_prev, d2
    return best_j, best_u, best_shift


@compiled
def section(planes: np.ndarray, segments: np.ndarray, x: float, y: float, z: float) -> tuple:
    """Where p = (x, y, z) is relative to the tube, as a flat tuple:

    ``(j, u, shift, bx, by, bz, ex, ey, ez, fx, fy, fz, vx, vy, vz, y0, y1, qa, qb, qc)``:
    the segment j and parameter u of p's section plane; the distance ``shift`` beyond an end
    plane along its normal (0 between them); the base b, p clamped onto the section plane; the
    plane's in-plane frame e1, e2 = n × e1; the offset v = b − c(u); its coordinates y0, y1 in
    that frame; and the section's 2×2 matrix Q = [[qa, qb], [qb, qc]] (inside: yᵀQy ≤ 1).
    """
    j, u, shift = place(planes, segments, x, y, z)
    s = segments[j]
    nx = planes[j, _TX] + u * s[_MX]
    ny = planes[j, _TY] + u * s[_MY]
    nz = planes[j, _TZ] + u * s[_MZ]
    gx, gy, gz = s[_GX], s[_GY], s[_GZ]
    nn = nx * nx + ny * ny + nz * nz
    if nn < _DEGENERATE:  # tangents reversing across a stall: use the vertex frame
        nx, ny, nz, nn = planes[j, _TX], planes[j, _TY], planes[j, _TZ], 1.0
        gx, gy, gz = 0.0, 0.0, 0.0
    inv = 1.0 / math.sqrt(nn)
    nx, ny, nz = nx * inv, ny * inv, nz * inv
    if shift != 0.0:  # clamp onto the end plane
        bx, by, bz = x - shift * nx, y - shift * ny, z - shift * nz
    else:
        bx, by, bz = x, y, z
    ex, ey, ez = s[_EX] + u * gx, s[_EY] + u * gy, s[_EZ] + u * gz
    k = ex * nx + ey * ny + ez * nz
    ex, ey, ez = ex - k * nx, ey - k * ny, ez - k * nz
    ee = ex * ex + ey * ey + ez * ez
    if ee < _DEGENERATE:  # blended e1 along n (a sharp turn): any vector ⟂ n will do
        if abs(nx) < 0.9:
            ex, ey, ez = 0.0, -nz, ny
        else:
            ex, ey, ez = nz, 0.0, -nx
        ee = ex * ex + ey * ey + ez * ez
    inv = 1.0 / math.sqrt(ee)
    ex, ey, ez = ex * inv, ey * inv, ez * inv
    fx, fy, fz = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex  # e2 = n × e1
    vx = bx - planes[j, _CX] - u * s[_DX]
    vy = by - planes[j, _CY] - u * s[_DY]
    vz = bz - planes[j, _CZ] - u * s[_DZ]
    return (
        j, u, shift, bx, by, bz, ex, ey, ez, fx, fy, fz, vx, vy, vz,
        vx * ex + vy * ey + vz * ez, vx * fx + vy * fy + vz * fz,
        s[_QA] + u * s[_RA], s[_QB] + u * s[_RB], s[_QC] + u * s[_RC],
    )  # fmt: skip


@compiled
def places(planes: np.ndarray, segments: np.ndarray, p: np.ndarray) -> tuple:
    """:func:`section`'s (j, u, offset) for (K, 3) points: arrays (K,), (K,), (K, 3)."""
    k = p.shape[0]
    j_out = np.empty(k, dtype=np.int64)
    u_out = np.empty(k)
    offset = np.empty((k, 3))
    for r in range(k):
        x, y, z = p[r, 0], p[r, 1], p[r, 2]
        sec = section(planes, segments, x, y, z)
        j_out[r], u_out[r] = sec[0], sec[1]
        # p − c(u): the offset in the section plane plus the shift along the end tangent.
        offset[r, 0] = x + (sec[12] - sec[3])
        offset[r, 1] = y + (sec[13] - sec[4])
        offset[r, 2] = z + (sec[14] - sec[5])
    return j_out, u_out, offset


class SweptPlanes:
    """The swept section plane of a cylinder, with its per-section and per-segment constants
    packed into two float arrays for the compiled searches (writable, also after unpickling:
    numba compiles a second version of every function for read-only arrays).

    Args:
        centers: μ_i, (N, 3); tangents: unit t_i, (N, 3); frames: rows e1_i, e2_i, (N, 2, 3).
        q: section matrices scaled to the unit boundary, Q_i = S_i / c², (N, 2, 2).
    """

    def __init__(
        self, centers: np.ndarray, tangents: np.ndarray, frames: np.ndarray, q: np.ndarray
    ) -> None:
        c, t, e1 = centers, tangents, frames[:, 0]
        d, m, de = np.diff(c, axis=0), np.diff(t, axis=0), np.diff(e1, axis=0)
        qv = np.stack([q[:, 0, 0], q[:, 0, 1], q[:, 1, 1]], axis=1)
        # On segment j with q = p − μ_j the plane equation (q − u d)·(t_j + u m) = 0 reads
        # F_j + (q·m − d·t_j) u − (d·m) u² = 0.
        k = np.einsum("ij,ij->i", c, t)
        dt = np.einsum("ij,ij->i", d, t[:-1])
        dm = np.einsum("ij,ij->i", d, m)
        self.planes = np.ascontiguousarray(np.concatenate([t, k[:, None], c], axis=1))
        self.segments = np.ascontiguousarray(np.concatenate(
            [d, m, dt[:, None], dm[:, None], e1[:-1], de, qv[:-1], np.diff(qv, axis=0)], axis=1
        ))  # fmt: skip

    def __setstate__(self, state: dict) -> None:
        # Ray's object store hands arrays back read-only.
        self.__dict__.update({k: np.array(v) for k, v in state.items()})

    def section_of(self, x: float, y: float, z: float) -> tuple:
        """:func:`section` of one point."""
        return section(self.planes, self.segments, x, y, z)

    def places_of(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`places` of (K, 3) points."""
        return places(self.planes, self.segments, p)
