"""Generalized cylinder active constraint derived from a KMP (paper §IV-A,
docs/design.md §3.9, §3.10).

The directrix Γ is the KMP expectation (1) at N equally spaced inputs s*_i; at every point μ*_i
the covariance (2) defines the ellipsoid {x : (x − μ)ᵀ Σ⁻¹ (x − μ) ≤ c²}, c = n_std, and the
cross-section ρ_i is its *central* cut by the plane through μ*_i perpendicular to the tangent
t_i. With an orthonormal basis B = [e1 e2] of that plane (here a rotation-minimizing frame),

    ρ_i = {μ*_i + B y : yᵀ S_i y ≤ c²},   S_i = Bᵀ Σ⁻¹ B  (2×2),

with semi-axes c / √eig(S_i). (Bᵀ Σ B is the ellipsoid's shadow on the plane, a larger ellipse,
and is not used.)

Place along the directrix. Between two sections the cylinder is swept by a plane through
c(u) = μ_j + u (μ_{j+1} − μ_j) with normal n(u) ∝ (1 − u) t_j + u t_{j+1}, frame e1(u) ∝ the
blend of e1_j and e1_{j+1} made orthogonal to n(u), and section matrix S(u) = (1 − u) S_j +
u S_{j+1} (positive definite, and equal to the exact sections at the vertices). The place of a
point p is a u where p lies in that plane: (p − c(u))·((1 − u) t_j + u t_{j+1}) = 0 is a
quadratic in u, solved in closed form, and F_i = (p − μ_i)·t_i changes sign across every
segment that holds a root. Of all such places (a point far from a curved directrix can lie in
several planes) the one with the nearest centre c(u) is used.

This is used instead of the closest point on the polyline because the latter sticks to a vertex
while p sweeps through the wedge on the outside of a bend (the position along Γ would stop, then
jump), and there the offset p − μ_i is in no section plane. With the swept plane the position
is continuous in p, the offset always lies in the section plane, and a projected point stays
in the same plane. (Farther from a bend than its radius of curvature a point lies in several
planes and the nearest one can switch; any projection onto a non-convex set jumps somewhere,
here only far outside the tube.) There the boundary point found in one plane can have its own
place in another plane, with a nearer centre, where it is outside the section; it is then
projected again from that place until its own place holds it (one or two steps), so every
result passes :meth:`GeneralizedCylinder.contains` and projecting it again changes nothing:
the map is idempotent.

Projection (``project``). Inside points are unchanged. Outside ones keep their place along Γ
(their component along n(u) is untouched) and only their in-plane offset moves to the exact
closest point of the section ellipse. Behind the first end plane (F_0 < 0) or beyond the last
(F_{N−1} > 0) the point is first clamped onto that end plane, then into its end section, so the
target can never be driven past the ends of the constraint (e.g. through the object).

Coordinates: all points are in the frame of the means (the SCT's object frame); use
:meth:`GeneralizedCylinder.transformed` to express the constraint in another frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.constraints.ellipse import closest_on_ellipse, closest_on_ellipses
from sct_sim.constraints.frames import polyline_tangents, rotation_minimizing_frames
from sct_sim.errors import InvalidInputError, check_int

if TYPE_CHECKING:
    import trimesh

_SYM_RTOL = 1e-8
_DEGENERATE = 1e-20  # squared norm below which a blended unit vector has no direction
_BATCH = 4096  # rows per block in batched queries: bounds the (K, N) temporaries
_REPROJECT = 8  # re-projections of a result whose own place judges it outside (_project_one)
_PULL_STEPS = 40  # bisection steps of the last resort towards the directrix (2⁻⁴⁰ of the radius)
_CONSISTENT_TOL = 1e-9  # the result must pass contains() at its default tolerance

Vec3 = tuple[float, float, float]


class Predictor(Protocol):
    """What a cylinder needs of a KMP: the mean (1) and covariance (2) at query inputs, with
    null-space actions (eqs 3, 5–7) that it passes through unread."""

    def predict(
        self, s_star: ArrayLike, actions: Sequence[Any] = (), decorrelate: bool = True
    ) -> tuple[np.ndarray, np.ndarray]: ...


class _Section(NamedTuple):
    """Where one point is relative to the tube (see :meth:`GeneralizedCylinder._section_one`).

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


def _as_points(p: ArrayLike, name: str = "p") -> np.ndarray:
    if isinstance(p, np.ndarray) and p.shape == (3,) and p.dtype == np.float64:
        return p  # hot path: finiteness is checked on the floats in _section_one
    arr = np.asarray(p, dtype=float)
    if not (arr.shape == (3,) or (arr.ndim == 2 and arr.shape[1] == 3)):
        raise InvalidInputError(f"{name}: expected shape (3,) or (K, 3), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InvalidInputError(f"{name}: expected finite values, got NaN or inf")
    return arr


def _segment_root(a: float, b: float, c: float) -> float:
    """Root in [0, 1] of c + b u + a u², which changes sign between u = 0 and u = 1."""
    disc = b * b - 4.0 * a * c
    qq = -0.5 * (b + math.copysign(math.sqrt(disc) if disc > 0.0 else 0.0, b))
    if qq == 0.0:  # then c = 0 (a sign change with b = 0 and disc = 0 means a root at 0)
        return 0.0
    u = c / qq  # the smaller root in magnitude; stable form, exact also when a = 0
    if a != 0.0:
        u2 = qq / a
        # Rounding may push the true root a hair outside [0, 1]: take the nearer one.
        if max(-u2, u2 - 1.0, 0.0) < max(-u, u - 1.0, 0.0):
            u = u2
    return min(max(u, 0.0), 1.0)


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


def _slerp(a: list[float], b: list[float], w: float) -> list[float]:
    """Slerp of two (unnormalized) quaternions along the shorter arc, plain floats."""
    na = math.sqrt(sum(v * v for v in a))
    nb = math.sqrt(sum(v * v for v in b))
    if not (na > 0.0 and nb > 0.0):
        raise InvalidInputError("quaternions: expected non-zero quaternions, got a zero row")
    dot = sum(u * v for u, v in zip(a, b, strict=True)) / (na * nb)
    sign = 1.0 if dot >= 0.0 else -1.0  # q and −q are the same rotation
    angle = math.acos(min(abs(dot), 1.0))
    sin = math.sin(angle)
    if sin < 1e-9:  # nearly equal: the linear blend is exact to rounding
        w0, w1 = 1.0 - w, w
    else:
        w0, w1 = math.sin((1.0 - w) * angle) / sin, math.sin(w * angle) / sin
    w0, w1 = w0 / na, sign * w1 / nb
    q = [w0 * u + w1 * v for u, v in zip(a, b, strict=True)]
    k = 1.0 / math.sqrt(sum(v * v for v in q))
    return [v * k for v in q]


class GeneralizedCylinder:
    """A generalized cylinder around a directrix with elliptic cross-sections (paper §IV-A).

    Build it with :meth:`from_kmp` or :meth:`from_distribution`; the constructor takes the
    already-computed geometry (used by :meth:`transformed`).

    Args:
        centers: directrix points μ*_i, (N, 3), N ≥ 2.
        tangents: unit tangents t_i, (N, 3).
        frames: rows e1_i, e2_i of a rotation-minimizing frame with e2 = t × e1, (N, 2, 3).
        sections: section matrices S_i = Bᵀ Σ⁻¹ B in frame coordinates, (N, 2, 2).
        n_std: c, the number of standard deviations; the section boundary is yᵀ S y = c².
        covariances: the Σ_i the sections were cut from, (N, 3, 3), kept so that a new mean
            (correction mode) can be rebuilt with :meth:`from_distribution`; optional.

    Attributes:
        centers, tangents, frames, sections, n_std, covariances: as above.
        inputs: the input s of each section, ``linspace(0, 1, N)``.
        semi_axes: (N, 2), c / √eig(S_i), major first.
        axes: (N, 2, 3), unit world directions of the semi-axes (sign arbitrary).
        length: arc length of the directrix polyline.
    """

    def __init__(
        self,
        centers: ArrayLike,
        tangents: ArrayLike,
        frames: ArrayLike,
        sections: ArrayLike,
        n_std: float = 5.0,
        covariances: ArrayLike | None = None,
    ) -> None:
        centers = np.array(centers, dtype=float)
        n = centers.shape[0] if centers.ndim == 2 else 0
        if centers.ndim != 2 or centers.shape[1] != 3 or n < 2:
            raise InvalidInputError(
                f"centers: expected shape (N, 3) with N >= 2, got shape {centers.shape}"
            )
        arrays = {
            "tangents": (np.array(tangents, dtype=float), (n, 3)),
            "frames": (np.array(frames, dtype=float), (n, 2, 3)),
            "sections": (np.array(sections, dtype=float), (n, 2, 2)),
        }
        for name, (arr, shape) in arrays.items():
            if arr.shape != shape:
                raise InvalidInputError(f"{name}: expected shape {shape}, got shape {arr.shape}")
        tangents, frames, sections = (a for a, _ in arrays.values())
        if not all(np.isfinite(a).all() for a in (centers, tangents, frames, sections)):
            raise InvalidInputError("cylinder geometry: expected finite values, got NaN or inf")
        n_std = float(n_std)
        if not (math.isfinite(n_std) and n_std > 0.0):
            raise InvalidInputError(f"n_std: expected a finite value > 0, got {n_std}")
        det = sections[:, 0, 0] * sections[:, 1, 1] - sections[:, 0, 1] * sections[:, 1, 0]
        if not ((sections[:, 0, 0] > 0.0) & (det > 0.0)).all():
            raise InvalidInputError("sections: expected positive definite 2x2 matrices")
        self.centers, self.tangents = centers, tangents
        self.frames, self.sections = frames, sections
        self.n_std = n_std
        self.covariances = None if covariances is None else np.array(covariances, dtype=float)
        self.inputs = np.linspace(0.0, 1.0, n)
        self.length = float(np.linalg.norm(np.diff(centers, axis=0), axis=1).sum())
        lam, vec = np.linalg.eigh(sections)  # ascending: the smallest λ is the major axis
        self.semi_axes = n_std / np.sqrt(lam)
        self.axes = np.einsum("nkc,nkd->ncd", vec, frames)
        self._precompute()
        self._last: tuple[list[float] | None, Any] = (None, None)  # see _section_one

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_distribution(
        cls, means: ArrayLike, covs: ArrayLike, n_std: float = 5.0
    ) -> GeneralizedCylinder:
        """Cylinder from means μ*_i (the directrix) and covariances Σ*_i at equal input steps.

        Args:
            means: (N, 3), N ≥ 2, not all equal.
            covs: (N, 3, 3), symmetric (relative tolerance 1e-8) positive definite.
            n_std: c > 0; the paper uses 5.

        Raises:
            InvalidInputError: wrong shapes, NaN/inf, a covariance that is not symmetric
                positive definite (the message names its index), or a zero-length directrix.
        """
        means = np.asarray(means, dtype=float)
        covs = np.asarray(covs, dtype=float)
        if means.ndim != 2 or means.shape[1] != 3 or means.shape[0] < 2:
            raise InvalidInputError(
                f"means: expected shape (N, 3) with N >= 2, got shape {means.shape}"
            )
        n = means.shape[0]
        if covs.shape != (n, 3, 3):
            raise InvalidInputError(f"covs: expected shape ({n}, 3, 3), got shape {covs.shape}")
        if not (np.isfinite(means).all() and np.isfinite(covs).all()):
            raise InvalidInputError("means/covs: expected finite values, got NaN or inf")
        asym = np.abs(covs - covs.transpose(0, 2, 1)).max(axis=(1, 2))
        bad = np.flatnonzero(asym > _SYM_RTOL * np.abs(covs).max(axis=(1, 2)))
        if bad.size:
            raise InvalidInputError(f"covs[{bad[0]}]: expected a symmetric matrix, got asymmetric")
        covs = np.asarray(0.5 * (covs + covs.transpose(0, 2, 1)))
        try:
            chol = np.linalg.cholesky(covs)
        except np.linalg.LinAlgError:
            first = int(np.argmax(np.linalg.eigvalsh(covs)[:, 0] <= 0.0))
            raise InvalidInputError(
                f"covs[{first}]: expected a positive definite matrix, got smallest eigenvalue "
                f"{np.linalg.eigvalsh(covs[first])[0]:.3g}"
            ) from None
        tangents, repeated = polyline_tangents(means)
        frames = rotation_minimizing_frames(means, tangents, repeated)
        # S = Bᵀ Σ⁻¹ B = (L⁻¹ Bᵀ)ᵀ (L⁻¹ Bᵀ) with Σ = L Lᵀ: symmetric by construction, no inverse.
        w = np.linalg.solve(chol, frames.transpose(0, 2, 1))
        sections = w.transpose(0, 2, 1) @ w
        return cls(means, tangents, frames, sections, n_std, covariances=covs)

    @classmethod
    def from_kmp(
        cls,
        kmp: Predictor,
        n_points: int = 100,
        n_std: float = 5.0,
        actions: Sequence[Any] = (),
        decorrelate: bool = True,
    ) -> GeneralizedCylinder:
        """Cylinder from a fitted (optionally modulated) KMP queried at N equal steps in [0, 1].

        The directrix is the mean (1) (with the actions, eqs 3/5–7) and the sections come from
        the covariance (2), as in paper §IV-A. In correction mode the covariance does not change
        (actions only move the mean), so a rebuild can skip it: keep ``covariances`` and call
        ``from_distribution(kmp.predict_mean(s, actions), cylinder.covariances)``.

        Args:
            kmp: a fitted :class:`sct_sim.learning.KMP` (anything with its ``predict``,
                :class:`Predictor`).
            n_points: N ≥ 2 query points (paper: 100).
            n_std: c > 0 (paper: 5).
            actions: null-space actions passed to ``kmp.predict`` (eqs 3, 5–7).
            decorrelate: decorrelated actions (5)/(7) (default) or plain (3)/(6).
        """
        n_points = check_int("n_points", n_points, 2)
        mean, cov = kmp.predict(
            np.linspace(0.0, 1.0, n_points), actions=actions, decorrelate=decorrelate
        )
        return cls.from_distribution(mean, cov, n_std)

    def transformed(self, rotation: ArrayLike, translation: ArrayLike) -> GeneralizedCylinder:
        """The same cylinder moved rigidly: x ↦ R x + t (e.g. object frame → world frame).

        Section matrices are frame coordinates and do not change; centres, tangents and frames
        are mapped directly (nothing is recomputed), so the result is the exact image.

        Args:
            rotation: R, a proper rotation matrix (3, 3) (orthonormal to 1e-9, det +1).
            translation: t, (3,).
        """
        r = np.asarray(rotation, dtype=float)
        t = np.asarray(translation, dtype=float)
        if r.shape != (3, 3) or t.shape != (3,):
            raise InvalidInputError(
                f"transformed: expected rotation (3, 3) and translation (3,), got {r.shape} "
                f"and {t.shape}"
            )
        if not (np.isfinite(r).all() and np.isfinite(t).all()):
            raise InvalidInputError("transformed: expected finite values, got NaN or inf")
        if not (np.allclose(r.T @ r, np.eye(3), atol=1e-9) and np.linalg.det(r) > 0.0):
            raise InvalidInputError("rotation: expected a proper rotation matrix (RᵀR = I, det +1)")
        covs = None if self.covariances is None else r @ self.covariances @ r.T
        return GeneralizedCylinder(
            self.centers @ r.T + t,
            self.tangents @ r.T,
            self.frames @ r.T,
            self.sections,
            self.n_std,
            covariances=covs,
        )

    def __repr__(self) -> str:
        return (
            f"GeneralizedCylinder(n_points={len(self.centers)}, n_std={self.n_std}, "
            f"length={self.length:.4g})"
        )

    def _precompute(self) -> None:
        """Per-segment constants of the place search and the section interpolation."""
        c, t, e1 = self.centers, self.tangents, self.frames[:, 0]
        q = self.sections / self.n_std**2  # inside ⟺ yᵀ Q y ≤ 1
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
        self._dt = np.einsum("ij,ij->i", d, t[:-1])
        self._dm = np.einsum("ij,ij->i", d, m)
        # Plain-float rows for the one-point path, where numpy overhead on 3-vectors dominates.
        self._rows = np.concatenate(
            [c[:-1], d, m, self._dt[:, None], self._dm[:, None], t[:-1], e1[:-1], de, qv[:-1], dq],
            axis=1,
        ).tolist()
        self._ends = (c[0].tolist(), c[-1].tolist())

    def _plane_sides(self, x: Any, y: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
        """F_i = (p − μ_i)·t_i and F_i ≥ 0 (on or beyond plane i), for one point (floats) or
        a block ((K, 1) columns): the one decision both paths place a point by.

        Computed element by element in one fixed order, so one point and any block get F bit
        for bit alike. A matrix product rounds F differently for one row and for a block; on
        an end plane whose cap crosses the plane before it (a bent or stopping end) the sign
        of F then changed which places the point has, and contains() disagreed.
        """
        f = x * self._tx + y * self._ty + z * self._tz - self._k
        return f, f >= 0.0

    # ------------------------------------------------------------------ one point (hot path)

    def _place_one(self, p: np.ndarray, x: float, y: float, z: float) -> tuple[int, float, float]:
        """(segment j, parameter u, end-plane shift) of the nearest place of one point."""
        f, pos = self._plane_sides(x, y, z)
        best, best_d2 = (0, 0.0, 0.0), math.inf
        rows = self._rows
        for j in np.flatnonzero(pos[:-1] != pos[1:]).tolist():
            cx, cy, cz, dx, dy, dz, mx, my, mz, dt, dm = rows[j][:11]
            qx, qy, qz = x - cx, y - cy, z - cz
            u = _segment_root(-dm, qx * mx + qy * my + qz * mz - dt, float(f[j]))
            vx, vy, vz = qx - u * dx, qy - u * dy, qz - u * dz
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2:
                best, best_d2 = (j, u, 0.0), d2
        if not pos[0]:  # behind the first end plane
            cx, cy, cz = self._ends[0]
            vx, vy, vz = x - cx, y - cy, z - cz
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2:
                best, best_d2 = (0, 0.0, float(f[0])), d2
        if pos[-1]:  # on or beyond the last end plane
            cx, cy, cz = self._ends[1]
            vx, vy, vz = x - cx, y - cy, z - cz
            d2 = vx * vx + vy * vy + vz * vz
            if d2 < best_d2:
                best = (len(rows) - 1, 1.0, float(f[-1]))
        return best

    def _section_one(self, p: np.ndarray) -> _Section:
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
        j, u, shift = self._place_one(p, x, y, z)
        (cx, cy, cz, dx, dy, dz, mx, my, mz, _, _, tx, ty, tz,
         ex, ey, ez, gx, gy, gz, qa, qb, qc, ra, rb, rc) = self._rows[j]  # fmt: skip
        nx, ny, nz = tx + u * mx, ty + u * my, tz + u * mz
        nn = nx * nx + ny * ny + nz * nz
        if nn < _DEGENERATE:  # tangents reversing across a stall: use the vertex frame
            nx, ny, nz, nn, gx, gy, gz = tx, ty, tz, 1.0, 0.0, 0.0, 0.0
        inv = 1.0 / math.sqrt(nn)
        nx, ny, nz = nx * inv, ny * inv, nz * inv
        bx, by, bz = x - shift * nx, y - shift * ny, z - shift * nz  # clamp onto the end plane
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
        y0 = vx * ex + vy * ey + vz * ez
        y1 = vx * fx + vy * fy + vz * fz
        qa, qb, qc = qa + u * ra, qb + u * rb, qc + u * rc
        sec = _Section(j, u, shift, (bx, by, bz), (ex, ey, ez), (fx, fy, fz), (vx, vy, vz),
                       y0, y1, qa, qb, qc)  # fmt: skip
        self._last = (key, sec)
        return sec

    def _project_step(self, p: np.ndarray) -> tuple[np.ndarray, bool]:
        """One projection in the section plane at p's place; True if p was inside (then
        the result is p)."""
        sec = self._section_one(p)
        base, e, f, y0, y1 = sec.base, sec.e1, sec.e2, sec.y0, sec.y1
        r2 = sec.qa * y0 * y0 + 2.0 * sec.qb * y0 * y1 + sec.qc * y1 * y1
        # What contains() accepts stays where it is: a boundary or end-plane point moved by
        # rounding (1e-17) can get another place, where a bend puts it millimetres outside.
        if r2 <= (1.0 + _CONSISTENT_TOL) ** 2 and abs(sec.shift) <= _CONSISTENT_TOL * self.length:
            return p.copy(), True
        if r2 <= 1.0:
            return np.array(base), False
        z0, z1 = closest_on_ellipse(sec.qa, sec.qb, sec.qc, y0, y1)
        # p + B (y' − y): only the in-plane offset moves, the component along n is kept.
        dy0, dy1 = z0 - y0, z1 - y1
        return np.array(
            [base[0] + dy0 * e[0] + dy1 * f[0], base[1] + dy0 * e[1] + dy1 * f[1],
             base[2] + dy0 * e[2] + dy1 * f[2]]
        ), False  # fmt: skip

    def _contains_one(self, p: np.ndarray, tol: float) -> bool:
        sec = self._section_one(p)
        y0, y1 = sec.y0, sec.y1
        r2 = sec.qa * y0 * y0 + 2.0 * sec.qb * y0 * y1 + sec.qc * y1 * y1
        return abs(sec.shift) <= tol * self.length and r2 <= (1.0 + tol) ** 2

    def _project_one(self, p: np.ndarray) -> np.ndarray:
        q, inside = self._project_step(p)
        if inside:
            return q
        # A point farther out than the local radius of curvature lies in several section
        # planes. Its boundary point in the plane of its own place can have a place with a
        # nearer centre, where it is outside the section (contains() judges it there): then
        # project again from that place. This settles within one or two steps (at most two
        # of 75 000 random points around the shipped tubes); should it not, the point is
        # pulled in along its section plane towards the directrix, which is always inside.
        for _ in range(_REPROJECT):
            if self._contains_one(q, _CONSISTENT_TOL):
                return q
            q = self._project_step(q)[0]
        if self._contains_one(q, _CONSISTENT_TOL):
            return q
        return self._pull_in(q)

    def _pull_in(self, p: np.ndarray) -> np.ndarray:
        """The admissible point nearest p on the segment from its directrix point c(u) to it
        (bisection; c(u) is inside), for a point projection did not settle."""
        sec = self._section_one(p)
        base = np.array(sec.base)
        centre = base - np.array(sec.offset)
        lo, hi = 0.0, 1.0
        for _ in range(_PULL_STEPS):
            mid = 0.5 * (lo + hi)
            if self._contains_one(centre + mid * (base - centre), _CONSISTENT_TOL):
                lo = mid
            else:
                hi = mid
        return centre + lo * (base - centre)

    # ------------------------------------------------------------------ batches

    def _section_batch(self, p: np.ndarray) -> tuple[np.ndarray, ...]:
        """Vectorized :meth:`_section_one` for (K, 3) points (K ≤ a block)."""
        n_seg = len(self._d)
        f, pos = self._plane_sides(p[:, :1], p[:, 1:2], p[:, 2:])
        kk, jj = np.nonzero(pos[:, :-1] != pos[:, 1:])
        # Dot products term by term in _place_one's order: near an end plane a segment's root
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
        w = np.concatenate([v, p[ks] - self._c[0], p[ke] - self.centers[-1]])
        d2_all = w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2]
        order = np.lexsort((d2_all, k_all))
        ksorted = k_all[order]
        first = order[np.concatenate([[True], ksorted[1:] != ksorted[:-1]])]  # one per point
        j, u, shift = j_all[first], u_all[first], s_all[first]
        nrm = self._t[j] + u[:, None] * self._m[j]
        e = self._e[j] + u[:, None] * self._de[j]
        bad = np.einsum("ij,ij->i", nrm, nrm) < _DEGENERATE  # see _section_one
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

    def _blocks(self, p: np.ndarray):
        for start in range(0, len(p), _BATCH):
            yield self._section_batch(p[start : start + _BATCH])

    @staticmethod
    def _r2(yy: np.ndarray, qv: np.ndarray) -> np.ndarray:
        y0, y1 = yy[:, 0], yy[:, 1]
        return qv[:, 0] * y0 * y0 + 2.0 * qv[:, 1] * y0 * y1 + qv[:, 2] * y1 * y1

    def _project_batch(self, p: np.ndarray) -> np.ndarray:
        out, moved = [], []
        for start in range(0, len(p), _BATCH):
            rows = p[start : start + _BATCH]
            _, _, shift, base, e, e2, _, yy, qv = self._section_batch(rows)
            r2 = self._r2(yy, qv)
            outside = r2 > 1.0
            target = yy.copy()
            if outside.any():
                q2 = np.stack([qv[outside, :2], qv[outside, 1:]], axis=1)
                target[outside] = closest_on_ellipses(q2, yy[outside])
            dy = target - yy
            block = base + dy[:, :1] * e + dy[:, 1:] * e2
            kept = (r2 <= (1.0 + _CONSISTENT_TOL) ** 2) & (
                np.abs(shift) <= _CONSISTENT_TOL * self.length
            )  # as in _project_step: what contains() accepts stays
            block[kept] = rows[kept]
            out.append(block)
            moved.append(~kept)
        res, changed = np.concatenate(out), np.flatnonzero(np.concatenate(moved))
        if changed.size:  # a result judged outside at its own place: see _project_one
            bad = changed[~self.contains(res[changed], tol=_CONSISTENT_TOL)]
            for k in bad.tolist():
                res[k] = self._project_one(p[k])
        return res

    # ------------------------------------------------------------------ public queries

    def project(self, p: ArrayLike) -> np.ndarray:
        """Make a target admissible: the nearest point of the cylinder in its section plane.

        Inside points (as :meth:`contains` judges them at its default tolerance, so a
        boundary point is not moved by rounding) are returned unchanged; outside points
        between the end planes keep their place along the directrix and move in the section
        plane to the exact closest boundary point; points beyond an end plane are clamped onto
        it first. Far outside a bend, where
        that boundary point has its own place elsewhere, it is projected again from there
        (module docstring), so the result always passes :meth:`contains`.

        Args:
            p: one point (3,) or points (K, 3), in the cylinder's frame.

        Returns:
            Array of the same shape.
        """
        arr = _as_points(p)
        return self._project_one(arr) if arr.ndim == 1 else self._project_batch(arr)

    def contains(self, p: ArrayLike, tol: float = 1e-9) -> bool | np.ndarray:
        """Whether points lie in the cylinder (between its end planes, inside the section).

        Args:
            p: (3,) or (K, 3).
            tol: slack for points on the boundary (as returned by :meth:`project`): the
                normalized section radius √(yᵀQy) may exceed 1 by ``tol`` and the distance
                behind an end plane may be ``tol · length``.

        Returns:
            bool for one point, (K,) bool array for many.
        """
        arr = _as_points(p)
        slack = tol * self.length
        if arr.ndim == 1:
            sec = self._section_one(arr)
            y0, y1 = sec.y0, sec.y1
            r2 = sec.qa * y0 * y0 + 2.0 * sec.qb * y0 * y1 + sec.qc * y1 * y1
            return bool(abs(sec.shift) <= slack and r2 <= (1.0 + tol) ** 2)
        return np.concatenate([
            (np.abs(b[2]) <= slack) & (self._r2(b[7], b[8]) <= (1.0 + tol) ** 2)
            for b in self._blocks(arr)
        ])

    def closest(self, p: ArrayLike) -> tuple[Any, Any, np.ndarray]:
        """Place of points along the directrix.

        Args:
            p: (3,) or (K, 3).

        Returns:
            (s, index, offset): s ∈ [0, 1] the continuous position along the directrix in the
            input coordinate (s = (j + u) / (N − 1) on segment j at parameter u, so it is the
            KMP input s* there); index the nearest section, round(s (N − 1)); offset the 3-D
            world vector p − c(s) from the directrix point — it lies in the section plane
            between the end planes and also holds the distance along the end tangent beyond
            them. Floats/int/(3,) for one point, arrays (K,), (K,), (K, 3) for many.
        """
        arr = _as_points(p)
        n1 = len(self.centers) - 1
        if arr.ndim == 1:
            sec = self._section_one(arr)
            offset = arr + np.subtract(sec.offset, sec.base)  # p − c(u), c(u) = base − offset
            j, u = sec.segment, sec.u
            return (j + u) / n1, int(math.floor(j + u + 0.5)), offset
        ss, idx, offs = [], [], []
        for start in range(0, len(arr), _BATCH):
            block = arr[start : start + _BATCH]
            jb, ub, _, base, _, _, v, _, _ = self._section_batch(block)
            ss.append((jb + ub) / n1)
            idx.append(np.floor(jb + ub + 0.5).astype(int))
            offs.append(block - (base - v))
        return np.concatenate(ss), np.concatenate(idx), np.concatenate(offs)

    def orientation_at(self, s: ArrayLike, quaternions: ArrayLike) -> np.ndarray:
        """Slerp an orientation table (one quaternion per directrix point) at inputs s.

        Args:
            s: position(s) along the directrix in [0, 1] (as returned by :meth:`closest`).
            quaternions: (N, 4), scalar-last (x, y, z, w) as in scipy's Rotation; need not be
                normalized, signs may differ between neighbours (the shorter arc is used).

        Returns:
            Unit quaternion(s) (4,) or (K, 4), scalar-last.
        """
        quat = np.asarray(quaternions, dtype=float)
        n = len(self.centers)
        if quat.shape != (n, 4) or not np.isfinite(quat).all():
            raise InvalidInputError(
                f"quaternions: expected finite shape ({n}, 4), got shape {quat.shape}"
            )
        if isinstance(s, (float, int)):  # one query: plain floats (the control loop's path)
            if not 0.0 <= s <= 1.0:  # also rejects NaN
                raise InvalidInputError(f"s: expected a value in [0, 1], got {s!r}")
            x = s * (n - 1)
            j = min(int(x), n - 2)
            return np.array(_slerp(quat[j].tolist(), quat[j + 1].tolist(), x - j))
        s_arr = np.asarray(s, dtype=float)
        if not (np.isfinite(s_arr).all() and ((s_arr >= 0.0) & (s_arr <= 1.0)).all()):
            raise InvalidInputError("s: expected finite values in [0, 1]")
        x = np.atleast_1d(s_arr) * (n - 1)
        j = np.minimum(x.astype(int), n - 2)
        w = (x - j).tolist()
        rows = zip(quat[j].tolist(), quat[j + 1].tolist(), w, strict=True)
        out = np.array([_slerp(a, b, t) for a, b, t in rows])
        return out[0] if s_arr.ndim == 0 else out

    def orientation(self, p: ArrayLike, quaternions: ArrayLike) -> np.ndarray:
        """Orientation at the place of p along the directrix (:meth:`closest` then slerp).

        Args:
            p: (3,) or (K, 3).
            quaternions: (N, 4) scalar-last table, see :meth:`orientation_at`.
        """
        return self.orientation_at(self.closest(p)[0], quaternions)

    # ------------------------------------------------------------------ display

    def to_trimesh(self, n_around: int = 32) -> trimesh.Trimesh:
        """Watertight triangle mesh of the cylinder: one ring per section plus two end caps.

        Ring vertex k of section i is μ_i + r(φ_k)(cos φ_k e1_i + sin φ_k e2_i) with r chosen so
        that it lies exactly on the section ellipse; using the rotation-minimizing frame angle
        (not the principal axes, whose order can swap) keeps the tube from twisting.

        Args:
            n_around: vertices per ring, ≥ 3.
        """
        import trimesh  # only for display: keeps importing the control-loop code light

        n, m = len(self.centers), check_int("n_around", n_around, 3)
        phi = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
        w = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (M, 2) frame directions
        radius = self.n_std / np.sqrt(np.einsum("ma,nab,mb->nm", w, self.sections, w))
        rings = self.centers[:, None] + radius[..., None] * (w @ self.frames)
        vertices = np.concatenate([rings.reshape(-1, 3), self.centers[[0, -1]]])
        i = np.arange(n - 1)[:, None] * m
        k = np.arange(m)[None, :]
        a, b = i + k, i + (k + 1) % m
        c, d = a + m, b + m
        side = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
        start, end = n * m, n * m + 1
        kk = np.arange(m)
        cap0 = np.stack([np.full(m, start), (kk + 1) % m, kk], -1)
        cap1 = np.stack([np.full(m, end), (n - 1) * m + kk, (n - 1) * m + (kk + 1) % m], -1)
        faces = np.concatenate([side, cap0, cap1])
        return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
