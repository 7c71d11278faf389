"""Generalized cylinder active constraint derived from a KMP (paper §IV-A,
docs/design.md §3.9, §3.10).

The cylinder is the tube of central cuts of the KMP's covariance ellipsoids along its mean,
the directrix Γ (:mod:`~sct_sim.constraints.sections`). A point's place along Γ is the swept
section plane that holds it (:mod:`~sct_sim.constraints.sweep`); containment and projection
work in that plane (:mod:`~sct_sim.constraints.projection`); the orientation is slerped at the
place (:mod:`~sct_sim.constraints.orientation`); :mod:`~sct_sim.constraints.mesh` draws it.

Coordinates: all points are in the frame of the means (the SCT's object frame); use
:meth:`GeneralizedCylinder.transformed` to express the constraint in another frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.compiled import as_float_array
from sct_sim.constraints import projection
from sct_sim.constraints.mesh import tube_mesh
from sct_sim.constraints.orientation import orientation_at
from sct_sim.constraints.sections import Predictor, cut_sections
from sct_sim.constraints.sweep import SweptPlanes
from sct_sim.errors import InvalidInputError, check_int

if TYPE_CHECKING:
    import trimesh

__all__ = ["GeneralizedCylinder", "Predictor"]


_F64 = np.dtype(np.float64)
#: Largest coordinate a query takes, m: far beyond any reach, and every square the searches form
#: from such points stays far from overflow (at 1e155 m they overflowed to inf).
MAX_COORDINATE_M = 1e6
_RANGE = f"expected finite coordinates within ±{MAX_COORDINATE_M:g} m"


def _as_points(p: ArrayLike, name: str = "p") -> np.ndarray:
    if type(p) is np.ndarray and p.dtype is _F64 and p.shape == (3,):
        return p  # hot path: the range is checked on the floats in _floats
    try:
        arr = np.asarray(p, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected numbers, got {exc}") from None
    if not (arr.shape == (3,) or (arr.ndim == 2 and arr.shape[1] == 3)):
        raise InvalidInputError(f"{name}: expected shape (3,) or (K, 3), got shape {arr.shape}")
    within = np.abs(arr) <= MAX_COORDINATE_M  # False also for NaN
    if not within.all():
        raise InvalidInputError(f"{name}: {_RANGE}, got {arr[~within][0]}")
    return arr


def _floats(p: np.ndarray) -> tuple[float, float, float]:
    """One point's coordinates as floats, for the compiled one-point queries."""
    x, y, z = p.tolist()
    r = MAX_COORDINATE_M
    if not (-r <= x <= r and -r <= y <= r and -r <= z <= r):  # also NaN
        raise InvalidInputError(f"p: {_RANGE}, got {p.tolist()}")
    return x, y, z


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
        self._planes = SweptPlanes(centers, tangents, frames, sections / n_std**2)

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
        cut = cut_sections(means, covs)
        return cls(cut.means, cut.tangents, cut.frames, cut.sections, n_std,
                   covariances=cut.covariances)  # fmt: skip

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

    # ------------------------------------------------------------------ queries

    def project(self, p: ArrayLike) -> np.ndarray:
        """Make a target admissible: the nearest point of the cylinder in its section plane.

        Inside points (as :meth:`contains` judges them at its default tolerance, so a
        boundary point is not moved by rounding) are returned unchanged; outside points
        between the end planes keep their place along the directrix and move in the section
        plane to the exact closest boundary point; points beyond an end plane are clamped onto
        it first. Far outside a bend, where that boundary point has its own place elsewhere,
        it is projected again from there (:mod:`~sct_sim.constraints.projection`), so the
        result always passes :meth:`contains`.

        Args:
            p: one point (3,) or points (K, 3), in the cylinder's frame.

        Returns:
            Array of the same shape.
        """
        arr = _as_points(p)
        planes, segments = self._planes.planes, self._planes.segments
        if arr.ndim == 1:
            return np.array(projection.project_one(planes, segments, self.length, *_floats(arr)))
        return projection.project_batch(planes, segments, self.length, as_float_array(arr))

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
        planes, segments, tol = self._planes.planes, self._planes.segments, float(tol)
        if arr.ndim == 1:
            return bool(projection.contains_one(planes, segments, self.length, *_floats(arr), tol))
        return projection.contains_batch(planes, segments, self.length, as_float_array(arr), tol)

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
            x, y, z = _floats(arr)
            sec = self._planes.section_of(x, y, z)
            j, u, (bx, by, bz), (vx, vy, vz) = sec[0], sec[1], sec[3:6], sec[12:15]
            offset = np.array((x + (vx - bx), y + (vy - by), z + (vz - bz)))  # p − c(u)
            return (j + u) / n1, int(math.floor(j + u + 0.5)), offset
        jb, ub, offset = self._planes.places_of(as_float_array(arr))
        return (jb + ub) / n1, np.floor(jb + ub + 0.5).astype(int), offset

    def orientation_at(self, s: ArrayLike, quaternions: ArrayLike) -> np.ndarray:
        """Slerp an orientation table (one quaternion per directrix point) at inputs s.

        Args:
            s: position(s) along the directrix in [0, 1] (as returned by :meth:`closest`).
            quaternions: (N, 4), scalar-last (x, y, z, w) as in scipy's Rotation; need not be
                normalized, signs may differ between neighbours (the shorter arc is used).

        Returns:
            Unit quaternion(s) (4,) or (K, 4), scalar-last.
        """
        return orientation_at(s, quaternions, len(self.centers))

    def orientation(self, p: ArrayLike, quaternions: ArrayLike) -> np.ndarray:
        """Orientation at the place of p along the directrix (:meth:`closest` then slerp).

        Args:
            p: (3,) or (K, 3).
            quaternions: (N, 4) scalar-last table, see :meth:`orientation_at`.
        """
        arr = _as_points(p)
        if arr.ndim == 1:  # the tick's path: only the place s = (j + u) / (N − 1) is needed
            sec = self._planes.section_of(*_floats(arr))
            return self.orientation_at((sec[0] + sec[1]) / (len(self.centers) - 1), quaternions)
        return self.orientation_at(self.closest(arr)[0], quaternions)

    def to_trimesh(self, n_around: int = 32) -> trimesh.Trimesh:
        """Watertight triangle mesh of the cylinder: one ring per section plus two end caps
        (:func:`~sct_sim.constraints.mesh.tube_mesh`).

        Args:
            n_around: vertices per ring, ≥ 3.
        """
        return tube_mesh(self.centers, self.frames, self.sections, self.n_std, n_around)
