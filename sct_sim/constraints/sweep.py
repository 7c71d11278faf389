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

One point goes through plain Python floats (the control loop's hot path, where numpy overhead
on 3-vectors dominates), blocks through numpy; both decide by :meth:`plane_sides`: a block calls
it, one point reads the same signs off one matrix product wherever rounding cannot flip them
and recomputes the rest with plane_sides' own expression (:meth:`SweptPlanes._sides_one`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from sct_sim.errors import InvalidInputError

_DEGENERATE = 1e-20  # squared norm below which a blended unit vector has no direction
# Margin on F_i per unit of |x| + |y| + |z| + max|k| beyond which a matrix product's sign is
# plane_sides' sign: each errs by at most 4 roundings of such terms, together 8 · 2⁻⁵³ ≈ 8.9e-16;
# the margin is 4.5 times that.
_F_ROUNDING = 4e-15
_PRUNE_SLACK = 1.0 + 1e-9  # a skipped segment's bound beats the best by far more than rounding

Vec3 = tuple[float, float, float]


class Section(NamedTuple):
    """Where one point is relative to the tube (see :meth:`SweptPlanes.section_one`).

    ``segment``, ``u``: the directrix segment j and parameter u ∈ [0, 1] of the section
    plane; ``shift``: distance beyond an end plane along its tangent (0 between them);
    ``base``: the point clamped onto the section plane; ``e1``, ``e2``: the plane's in-plane
    frame; ``offset``: base − c(u); ``y0``, ``y1``: the offset in that frame; ``qa``, ``qb``,
    ``qc``: the section's 2×2 matrix Q = [[qa, qb], [qb, qc]] (inside: yᵀQy ≤ 1).
    """

    segment: int
    u: float
    shift: float
    base: Vec3
    e1: Vec3
    e2: Vec3
    offset: Vec3
    y0: float
    y1: float
    qa: float
    qb: float
    qc: float


_new_section = tuple.__new__  # builds a Section from a tuple without NamedTuple's keyword layer


def _side(x: Any, y: Any, z: Any, tx: Any, ty: Any, tz: Any, k: Any) -> Any:
    """F = (p − μ)·t = t·p − k, term by term in one fixed order: floats or arrays alike, so the
    one-point and block paths get F bit for bit alike (see :meth:`SweptPlanes.plane_sides`)."""
    return x * tx + y * ty + z * tz - k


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


def _segment_roots(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Vectorized :func:`_segment_root`."""
    sq = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
    qq = -0.5 * (b + np.copysign(sq, b))
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = np.where(qq != 0.0, c / qq, 0.0)
        u2 = np.where(a != 0.0, qq / a, np.inf)
    d1 = np.maximum(np.maximum(-u1, u1 - 1.0), 0.0)
    d2 = np.maximum(np.maximum(-u2, u2 - 1.0), 0.0)
    return np.clip(np.where(d2 < d1, u2, u1), 0.0, 1.0)


class SweptPlanes:
    """The swept section plane of a cylinder, with its per-segment constants precomputed.

    Args:
        centers: μ_i, (N, 3); tangents: unit t_i, (N, 3); frames: rows e1_i, e2_i, (N, 2, 3).
        q: section matrices scaled to the unit boundary, Q_i = S_i / c², (N, 2, 2).
    """

    def __init__(
        self, centers: np.ndarray, tangents: np.ndarray, frames: np.ndarray, q: np.ndarray
    ) -> None:
        c, t, e1 = centers, tangents, frames[:, 0]
        d = np.diff(c, axis=0)
        m = np.diff(t, axis=0)
        de = np.diff(e1, axis=0)
        qv = np.stack([q[:, 0, 0], q[:, 0, 1], q[:, 1, 1]], axis=1)
        dq = np.diff(qv, axis=0)
        # F_i = (p − μ_i)·t_i = t_i·p − k_i. On segment j with q = p − μ_j the plane equation
        # (q − u d)·(t_j + u m) = 0 reads F_j + (q·m − d·t_j) u − (d·m) u² = 0.
        self._t = np.ascontiguousarray(t)
        self._tx, self._ty, self._tz = (np.ascontiguousarray(t[:, a]) for a in range(3))
        self._k = np.einsum("ij,ij->i", c, t)
        self._c, self._d, self._m, self._e, self._de, self._q, self._dq = c, d, m, e1, de, qv, dq
        self._end = c[-1]
        self._dt = np.einsum("ij,ij->i", d, t[:-1])
        self._dm = np.einsum("ij,ij->i", d, m)
        # Plain-float rows for the one-point path, where numpy overhead on 3-vectors dominates:
        # what the place search needs of segment j, and what its section frame needs.
        self._place_rows = [tuple(r) for r in np.concatenate(
            [c[:-1], d, m, self._dt[:, None], self._dm[:, None], t[:-1], self._k[:-1, None]], axis=1
        ).tolist()]  # fmt: skip
        self._frame_rows = [tuple(r) for r in np.concatenate(
            [c[:-1], d, t[:-1], m, e1[:-1], de, qv[:-1], dq], axis=1
        ).tolist()]  # fmt: skip
        self._ends = (c[0].tolist(), c[-1].tolist())
        self._last_plane = (*t[-1].tolist(), float(self._k[-1]))
        self._reach = 10.0 * (1.0 + float(np.abs(c).sum(axis=1).max()))  # bounds |x|+|y|+|z|
        margin = _F_ROUNDING * (self._reach + float(np.abs(self._k).max()))
        # t_i·p ≥ k_i + margin (F_i surely ≥ 0) in the first N entries, t_i·p ≥ k_i − margin
        # (F_i not surely < 0) in the last N, from one matrix product.
        self._t2 = np.ascontiguousarray(np.concatenate([t, t]))
        self._k2 = np.concatenate([self._k + margin, self._k - margin])
        self._n = len(c)
        self._lengths = np.linalg.norm(d, axis=1).tolist()
        self._last: tuple[list[float] | None, Any] = (None, None)  # see section_one

    def plane_sides(self, x: Any, y: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
        """F_i = (p − μ_i)·t_i and F_i ≥ 0 (on or beyond plane i), for one point (floats) or
        a block ((K, 1) columns): the one decision both paths place a point by.

        Computed element by element in one fixed order, so one point and any block get F bit
        for bit alike. A matrix product rounds F differently for one row and for a block; on
        an end plane whose cap crosses the plane before it (a bent or stopping end) the sign
        of F then changed which places the point has, and contains() disagreed.
        """
        f = _side(x, y, z, self._tx, self._ty, self._tz, self._k)
        return f, f >= 0.0

    # ------------------------------------------------------------------ one point (hot path)

    def _sides_one(self, p: np.ndarray, x: float, y: float, z: float) -> bytes:
        """The signs F_i ≥ 0 of :meth:`plane_sides` for one point, one byte (0 or 1) each.

        One matrix product gives every t_i·p to within a few roundings of terms no larger than
        |x| + |y| + |z| (|t_i| = 1), and plane_sides is as close to the exact F_i; so where
        t_i·p clears k_i by ``_F_ROUNDING`` (reach + max|k|) the sign is certain. The rare F_i
        closer to 0 (a point on a plane, such as the end caps projection clamps onto) are
        recomputed as plane_sides does, so the decision stays bit for bit that of a block.
        """
        if abs(x) + abs(y) + abs(z) > self._reach:
            return self.plane_sides(x, y, z)[1].tobytes()
        n = self._n
        both = (self._t2.dot(p) >= self._k2).tobytes()
        sure = both[:n]
        if sure == both[n:]:
            return sure
        sides = bytearray(sure)
        tx, ty, tz, k = self._tx, self._ty, self._tz, self._k
        for i in range(n):
            if both[i] != both[n + i]:
                f = _side(x, y, z, float(tx[i]), float(ty[i]), float(tz[i]), float(k[i]))
                sides[i] = f >= 0.0
        return bytes(sides)

    def place_one(self, p: np.ndarray, x: float, y: float, z: float) -> tuple[int, float, float]:
        """(segment j, parameter u, end-plane shift) of the nearest place of one point p =
        (x, y, z): the candidates of the module docstring, nearest centre first, ties to the
        lowest segment and then the ends, as :meth:`section_batch` breaks them."""
        sides = self._sides_one(p, x, y, z)
        first_behind = sides.find(0)
        if first_behind < 0 or sides.find(1, first_behind) < 0:
            # On or beyond planes 0 … m − 1 and behind the rest: one candidate only.
            if first_behind < 0:
                tx, ty, tz, k = self._last_plane
                return self._n - 2, 1.0, _side(x, y, z, tx, ty, tz, k)
            if first_behind == 0:
                tx, ty, tz, k = self._place_rows[0][11:]
                return 0, 0.0, _side(x, y, z, tx, ty, tz, k)
            j = first_behind - 1
            cx, cy, cz, _, _, _, mx, my, mz, dt, dm, tx, ty, tz, k = self._place_rows[j]
            qx, qy, qz = x - cx, y - cy, z - cz
            f = _side(x, y, z, tx, ty, tz, k)  # F_j exactly as plane_sides has it
            return j, _segment_root(-dm, qx * mx + qy * my + qz * mz - dt, f), 0.0
        segments = []
        for edge in (b"\x01\x00", b"\x00\x01"):  # F changes sign across segment j
            j = sides.find(edge)
            while j >= 0:
                segments.append(j)
                j = sides.find(edge, j + 1)
        rows, lengths = self._place_rows, self._lengths
        # Nearest start first: a centre on segment j is no nearer than |p − μ_j| − |d_j|, so
        # a segment that cannot come within the best distance found is skipped (its d2 would
        # be larger, never equal, so the choice — ties to the lowest segment — is unchanged).
        order = []
        for j in segments:
            cx, cy, cz = rows[j][:3]
            qx, qy, qz = x - cx, y - cy, z - cz
            order.append((qx * qx + qy * qy + qz * qz, j))
        order.sort()
        best, best_d2, best_j, best_r = (0, 0.0, 0.0), math.inf, -1, math.inf
        for e2, j in order:
            reach = best_r + lengths[j]
            if e2 > reach * reach * _PRUNE_SLACK:
                continue
            cx, cy, cz, dx, dy, dz, mx, my, mz, dt, dm, tx, ty, tz, k = rows[j]
            f = _side(x, y, z, tx, ty, tz, k)
            qx, qy, qz = x - cx, y - cy, z - cz
            u = _segment_root(-dm, qx * mx + qy * my + qz * mz - dt, f)
            vx, vy, vz = qx - u * dx, qy - u * dy, qz - u * dz
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2 or (d2 == best_d2 and j < best_j):
                best, best_d2, best_j, best_r = (j, u, 0.0), d2, j, math.sqrt(d2)
        if sides[0] == 0:  # behind the first end plane
            cx, cy, cz = self._ends[0]
            vx, vy, vz = x - cx, y - cy, z - cz
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2:
                tx, ty, tz, k = rows[0][11:]
                best, best_d2 = (0, 0.0, _side(x, y, z, tx, ty, tz, k)), d2
        if sides[-1] == 1:  # on or beyond the last end plane
            cx, cy, cz = self._ends[1]
            vx, vy, vz = x - cx, y - cy, z - cz
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2:
                tx, ty, tz, k = self._last_plane
                best = (len(rows) - 1, 1.0, _side(x, y, z, tx, ty, tz, k))
        return best

    def section_one(self, p: np.ndarray) -> Section:
        """Place, base point on the section plane, in-plane frame and coordinates, Q entries.

        The last answer is kept: a control tick asks about one point several times (project,
        then the orientation, the progress and the end test at the projected target), and
        the geometry never changes after construction.
        """
        key = p.tolist()
        last = self._last
        if last[0] == key:
            return last[1]
        x, y, z = key
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise InvalidInputError("p: expected finite values, got NaN or inf")
        j, u, shift = self.place_one(p, x, y, z)
        (cx, cy, cz, dx, dy, dz, tx, ty, tz, mx, my, mz,
         ex, ey, ez, gx, gy, gz, qa, qb, qc, ra, rb, rc) = self._frame_rows[j]  # fmt: skip
        nx, ny, nz = tx + u * mx, ty + u * my, tz + u * mz
        nn = nx * nx + ny * ny + nz * nz
        if nn < _DEGENERATE:  # tangents reversing across a stall: use the vertex frame
            nx, ny, nz, nn, gx, gy, gz = tx, ty, tz, 1.0, 0.0, 0.0, 0.0
        inv = 1.0 / math.sqrt(nn)
        nx, ny, nz = nx * inv, ny * inv, nz * inv
        if shift:  # clamp onto the end plane
            bx, by, bz = x - shift * nx, y - shift * ny, z - shift * nz
        else:
            bx, by, bz = x, y, z
        ex, ey, ez = ex + u * gx, ey + u * gy, ez + u * gz
        k = ex * nx + ey * ny + ez * nz
        ex, ey, ez = ex - k * nx, ey - k * ny, ez - k * nz
        ee = ex * ex + ey * ey + ez * ez
        if ee < _DEGENERATE:  # blended e1 along n (a sharp turn): any vector ⟂ n will do
            ex, ey, ez = (0.0, -nz, ny) if abs(nx) < 0.9 else (nz, 0.0, -nx)
            ee = ex * ex + ey * ey + ez * ez
        inv = 1.0 / math.sqrt(ee)
        ex, ey, ez = ex * inv, ey * inv, ez * inv
        fx, fy, fz = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex  # e2 = n × e1
        vx, vy, vz = bx - cx - u * dx, by - cy - u * dy, bz - cz - u * dz
        sec = _new_section(Section, (
            j, u, shift, (bx, by, bz), (ex, ey, ez), (fx, fy, fz), (vx, vy, vz),
            vx * ex + vy * ey + vz * ez, vx * fx + vy * fy + vz * fz,
            qa + u * ra, qb + u * rb, qc + u * rc,
        ))  # fmt: skip
        self._last = (key, sec)
        return sec

    # ------------------------------------------------------------------ blocks

    def section_batch(self, p: np.ndarray) -> tuple[np.ndarray, ...]:
        """Vectorized :meth:`section_one` for (K, 3) points (K ≤ a block): (j, u, shift, base,
        e1, e2, offset, y (K, 2), Q entries (K, 3))."""
        n_seg = len(self._d)
        f, pos = self.plane_sides(p[:, :1], p[:, 1:2], p[:, 2:])
        kk, jj = np.nonzero(pos[:, :-1] != pos[:, 1:])
        # Dot products term by term in place_one's order: near an end plane a segment's root
        # and the end clamp are candidates at almost the same distance, and both paths must
        # break that tie alike (a matrix product or einsum rounds differently).
        q = p[kk] - self._c[jj]
        m = self._m[jj]
        b = q[:, 0] * m[:, 0] + q[:, 1] * m[:, 1] + q[:, 2] * m[:, 2] - self._dt[jj]
        uu = _segment_roots(-self._dm[jj], b, f[kk, jj])
        v = q - uu[:, None] * self._d[jj]
        ks, ke = np.flatnonzero(~pos[:, 0]), np.flatnonzero(pos[:, -1])
        k_all = np.concatenate([kk, ks, ke])
        j_all = np.concatenate([jj, np.zeros(len(ks), int), np.full(len(ke), n_seg - 1)])
        u_all = np.concatenate([uu, np.zeros(len(ks)), np.ones(len(ke))])
        s_all = np.concatenate([np.zeros(len(kk)), f[ks, 0], f[ke, -1]])
        w = np.concatenate([v, p[ks] - self._c[0], p[ke] - self._end])
        d2_all = w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2]
        order = np.lexsort((d2_all, k_all))
        ksorted = k_all[order]
        first = order[np.concatenate([[True], ksorted[1:] != ksorted[:-1]])]  # one per point
        j, u, shift = j_all[first], u_all[first], s_all[first]
        nrm = self._t[j] + u[:, None] * self._m[j]
        e = self._e[j] + u[:, None] * self._de[j]
        bad = np.einsum("ij,ij->i", nrm, nrm) < _DEGENERATE  # see section_one
        nrm[bad], e[bad] = self._t[j[bad]], self._e[j[bad]]
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        base = p - shift[:, None] * nrm
        e -= np.einsum("ij,ij->i", e, nrm)[:, None] * nrm
        bad = np.einsum("ij,ij->i", e, e) < _DEGENERATE
        if bad.any():
            nb = nrm[bad]
            alt = np.where(
                (np.abs(nb[:, 0]) < 0.9)[:, None],
                np.stack([np.zeros(len(nb)), -nb[:, 2], nb[:, 1]], 1),
                np.stack([nb[:, 2], np.zeros(len(nb)), -nb[:, 0]], 1),
            )
            e[bad] = alt
        e /= np.linalg.norm(e, axis=1, keepdims=True)
        e2 = np.cross(nrm, e)
        v = base - self._c[j] - u[:, None] * self._d[j]
        yy = np.stack([np.einsum("ij,ij->i", v, e), np.einsum("ij,ij->i", v, e2)], axis=1)
        qv = self._q[j] + u[:, None] * self._dq[j]
        return j, u, shift, base, e, e2, v, yy, qv
