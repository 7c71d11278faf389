"""Reference trajectory distribution {s_n, μn, Σn} by GMM + GMR (paper §III-B, §V-A).

A Gaussian mixture is fitted on the joint samples (s, ξ) of the aligned demos; Gaussian mixture
regression then gives, at N equally spaced inputs s_n, the conditional mean μn and the
moment-matched mixture covariance Σn:

    h_k(s) ∝ π_k N(s; m_k,s, S_k,ss),
    m_k(s) = m_k,ξ + S_k,ξs (s − m_k,s) / S_k,ss,     C_k = S_k,ξξ − S_k,ξs S_k,sξ / S_k,ss,
    μ(s) = Σ_k h_k m_k(s),    Σ(s) = Σ_k h_k (C_k + m_k mₖᵀ) − μ μᵀ + floor · I.

Two regularisers enter Σn, both named parameters: ``reg_covar`` (added by scikit-learn to the
diagonal of every component's joint covariance while fitting, so that a component on nearly
collinear samples stays invertible) and ``cov_floor`` (added to every Σn, so that Σn stays
positive definite where the demos coincide; the KMP solves (K + λΣ) with it). Both are in
units of ξ² (m²). The defaults, ``REG_COVAR`` and ``COV_FLOOR`` = 1e-8 m² ((0.1 mm)², in
:mod:`~sct_sim.learning.regularisers`), sit below what demonstrations by a person agree to
anywhere on a path (the shipped ones: a sd of 0.07–0.27 mm at the grasp), so Σn is the data's;
scikit-learn's own 1e-6 ((1 mm)²) would set the reference sd at the grasp instead of the
demonstrations. Smaller still leaves Σn to the mixture's blending of its components and makes
K + λΣ worse conditioned for no visible gain.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import logsumexp

from sct_sim.errors import InvalidInputError, check_int
from sct_sim.learning.regularisers import COV_FLOOR, REG_COVAR


def reference_distribution(
    s: ArrayLike,
    xi: ArrayLike,
    n_points: int = 100,
    n_components: int = 2,
    cov_floor: float = COV_FLOOR,
    random_state: int = 0,
    reg_covar: float = REG_COVAR,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fit a GMM on joint (s, ξ) samples and condition it at N equally spaced inputs.

    Typical use: ``reference_distribution(aligned.s, aligned.positions)`` with the output of
    :func:`~sct_sim.learning.dtw.align_demos`.

    Args:
        s: inputs, any shape broadcastable to ``xi.shape[:-1]`` (e.g. (M,) against (H, M, D)).
            Finite; need not lie in [0, 1].
        xi: outputs, shape (..., D).
        n_points: N ≥ 1; the returned inputs are s_n = n / (N − 1) (or [0.0] for N = 1).
        n_components: number of GMM components (full covariances), ≤ number of samples.
        cov_floor: ≥ 0, added to the diagonal of every Σn (units of ξ²).
        random_state: seed of the GMM initialization, so the result is reproducible.
        reg_covar: > 0, the GMM fit's diagonal regulariser (units of ξ² and of s²; see the
            module docstring).

    Returns:
        s_n (N,), μn (N, D), Σn (N, D, D).
    """
    xi = np.asarray(xi, dtype=float)
    if xi.ndim < 2 or xi.shape[-1] == 0:
        raise InvalidInputError(f"xi: expected shape (..., D) with D >= 1, got shape {xi.shape}")
    try:
        s = np.broadcast_to(np.asarray(s, dtype=float), xi.shape[:-1])
    except ValueError:
        raise InvalidInputError(
            f"s: expected a shape broadcastable to {xi.shape[:-1]}, got shape {np.shape(s)}"
        ) from None
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(xi))):
        raise InvalidInputError("s, xi: expected finite values, got NaN or inf")
    d = xi.shape[-1]
    data = np.column_stack([s.reshape(-1), xi.reshape(-1, d)])
    check_int("n_points", n_points, 1)
    check_int("n_components", n_components, 1)
    if n_components > data.shape[0]:
        raise InvalidInputError(
            f"n_components: expected at most the {data.shape[0]} samples, got {n_components}"
        )
    if not (math.isfinite(cov_floor) and cov_floor >= 0.0):
        raise InvalidInputError(f"cov_floor: expected a finite value >= 0, got {cov_floor!r}")
    if not (math.isfinite(reg_covar) and reg_covar > 0.0):
        raise InvalidInputError(f"reg_covar: expected a finite value > 0, got {reg_covar!r}")

    # Imported here: scikit-learn takes 2 s to import, and only learning fits a mixture (every
    # other command reaches this module through the SCT package).
    from sklearn.mixture import GaussianMixture

    gmm = GaussianMixture(
        n_components=n_components,
        covariance_type="full",
        random_state=random_state,
        reg_covar=reg_covar,
    ).fit(data)
    s_n = np.linspace(0.0, 1.0, n_points)
    mu, sigma = gmr(gmm.weights_, gmm.means_, gmm.covariances_, s_n)
    sigma += cov_floor * np.eye(d)
    return s_n, mu, sigma


def gmr(
    weights: np.ndarray, means: np.ndarray, covariances: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian mixture regression of ξ on the first coordinate s (formulas in the module doc).

    Args:
        weights: π_k, (K,).
        means: joint means [m_s, m_ξ], (K, 1 + D).
        covariances: joint covariances, (K, 1 + D, 1 + D).
        s: query inputs, (N,).

    Returns:
        Conditional mean (N, D) and moment-matched covariance (N, D, D).
    """
    m_s, m_x = means[:, 0], means[:, 1:]  # (K,), (K, D)
    s_ss = covariances[:, 0, 0]  # (K,)
    s_xs = covariances[:, 1:, 0]  # (K, D)
    gain = s_xs / s_ss[:, None]  # (K, D)
    c_k = covariances[:, 1:, 1:] - gain[:, :, None] * s_xs[:, None, :]  # (K, D, D)
    diff = s[:, None] - m_s[None, :]  # (N, K)
    log_h = np.log(weights) - 0.5 * (np.log(2.0 * np.pi * s_ss) + diff**2 / s_ss)
    h = np.exp(log_h - logsumexp(log_h, axis=1, keepdims=True))  # responsibilities (N, K)
    m_k = m_x[None] + diff[:, :, None] * gain[None]  # (N, K, D)
    mu = np.einsum("nk,nkd->nd", h, m_k)
    second = np.einsum("nk,kab->nab", h, c_k) + np.einsum("nk,nka,nkb->nab", h, m_k, m_k)
    sigma = second - mu[:, :, None] * mu[:, None, :]
    return mu, 0.5 * (sigma + sigma.transpose(0, 2, 1))


def sample_reference(
    positions: ArrayLike, cov_floor: float = COV_FLOOR
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The aligned demonstrations' own mean and covariance at each of their N inputs.

    An alternative to the GMM/GMR reference where the demonstrations' spread changes faster
    along s than linear-Gaussian components can follow: demonstrations from several placements,
    expressed in one task frame, spread by tens of centimetres until they meet at one point
    (docs/design.md §3.12). Σn is the unbiased sample covariance over the H demonstrations plus
    ``cov_floor``·I.

    Args:
        positions: (H, N, D) aligned demonstrations, H ≥ 2, at s_n = n / (N − 1).
        cov_floor: ≥ 0, added to the diagonal of every Σn (units of ξ²).

    Returns:
        s_n (N,), μn (N, D), Σn (N, D, D).
    """
    x = np.asarray(positions, dtype=float)
    if x.ndim != 3 or x.shape[0] < 2 or x.shape[1] < 2 or x.shape[2] == 0:
        raise InvalidInputError(
            f"positions: expected shape (H >= 2, N >= 2, D >= 1), got shape {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise InvalidInputError("positions: expected finite values, got NaN or inf")
    if not (math.isfinite(cov_floor) and cov_floor >= 0.0):
        raise InvalidInputError(f"cov_floor: expected a finite value >= 0, got {cov_floor!r}")
    mu = x.mean(axis=0)
    dev = x - mu
    sigma = np.einsum("hni,hnj->nij", dev, dev) / (x.shape[0] - 1)
    sigma += cov_floor * np.eye(x.shape[2])
    return np.linspace(0.0, 1.0, x.shape[1]), mu, sigma
