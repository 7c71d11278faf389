"""The cross-sections of a generalized cylinder cut from a distribution (paper §IV-A,
docs/design.md §3.9).

The directrix Γ is the KMP expectation (1) at N equally spaced inputs s*_i; at every point μ*_i
the covariance (2) defines the ellipsoid {x : (x − μ)ᵀ Σ⁻¹ (x − μ) ≤ c²}, c = n_std, and the
cross-section ρ_i is its *central* cut by the plane through μ*_i perpendicular to the tangent
t_i. With an orthonormal basis B = [e1 e2] of that plane (here a rotation-minimizing frame),

    ρ_i = {μ*_i + B y : yᵀ S_i y ≤ c²},   S_i = Bᵀ Σ⁻¹ B  (2×2),

with semi-axes c / √eig(S_i). (Bᵀ Σ B is the ellipsoid's shadow on the plane, a larger ellipse,
and is not used.)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.constraints.frames import polyline_tangents, rotation_minimizing_frames
from sct_sim.errors import InvalidInputError

_SYM_RTOL = 1e-8


class Predictor(Protocol):
    """What a cylinder needs of a KMP: the mean (1) and covariance (2) at query inputs, with
    null-space actions (eqs 3, 5–7) that it passes through unread."""

    def predict(
        self, s_star: ArrayLike, actions: Sequence[Any] = (), decorrelate: bool = True
    ) -> tuple[np.ndarray, np.ndarray]: ...


class CutSections(NamedTuple):
    """The geometry of a cylinder cut from means and covariances (see :func:`cut_sections`)."""

    means: np.ndarray  # μ*_i, (N, 3)
    tangents: np.ndarray  # t_i, (N, 3)
    frames: np.ndarray  # rows e1_i, e2_i, (N, 2, 3)
    sections: np.ndarray  # S_i = Bᵀ Σ⁻¹ B, (N, 2, 2)
    covariances: np.ndarray  # Σ_i, symmetrized, (N, 3, 3)


def cut_sections(means: ArrayLike, covs: ArrayLike) -> CutSections:
    """Tangents, rotation-minimizing frames and central-cut section matrices S_i = Bᵀ Σ_i⁻¹ B.

    Args:
        means: (N, 3), N ≥ 2, not all equal.
        covs: (N, 3, 3), symmetric (relative tolerance 1e-8) positive definite.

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
    return CutSections(means, tangents, frames, w.transpose(0, 2, 1) @ w, covs)
