"""Kernelized Movement Primitive with soft null-space actions and via-points.

Implements the paper's eqs (1), (2), (3), (5), (6), (7) (docs/design.md §3.3–§3.8). Notation: N
reference points s_n ∈ [0, 1] with means μn ∈ R^D and covariances Σn; K = [k(s_i, s_j) I_D] (ND×ND),
Σ = blockdiag(Σ1 … ΣN), k* = [k(s*, s_1) I_D … k(s*, s_N) I_D] (D×ND).

Every kernel block is a scalar times I_D (k* = k*_s ⊗ I_D), so queries never build the ND-wide
kernel rows: with Ψμ reshaped to (N, D), the mean (1) is the (Q, N) @ (N, D) product
k*_s Ψμ. K + λΣ is symmetric positive definite (K is PSD, Σ is PD), so it is Cholesky-factorized
once in :meth:`KMP.fit`; nothing is inverted, ever. Where the demonstrations agree Σn is tiny
and K + λΣ is ill-conditioned (10⁷–10⁹); an explicit Ψ carries round-off of that order times
its entries, which the projector's difference k̂* − k*ΨK̂ (a result ~10⁻⁶ of either term) does
not survive. Solves with the factor against smooth right-hand sides do: every Ψ product here
is a Cholesky solve.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import cho_factor, cho_solve

from sct_sim.errors import InvalidInputError, NotFittedError
from sct_sim.learning.kernels import Kernel, Matern
from sct_sim.learning.nullspace import NullSpaceAction

_SYM_RTOL = 1e-8


def check_inputs(s: ArrayLike, name: str) -> np.ndarray:
    """Validate inputs s ∈ [0, 1]: a 1-D finite array (a scalar becomes shape (1,))."""
    arr = np.atleast_1d(np.asarray(s, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise InvalidInputError(f"{name}: expected a non-empty 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name}: expected finite values, got NaN or inf")
    if arr.min() < 0.0 or arr.max() > 1.0:
        raise InvalidInputError(
            f"{name}: expected values in [0, 1], got range [{arr.min():.6g}, {arr.max():.6g}]"
        )
    return arr


def check_reference(
    s: ArrayLike, mu: ArrayLike, sigma: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate a reference distribution {s_n, μn, Σn}: shapes (N,), (N, D), (N, D, D).

    Raises:
        InvalidInputError: on a shape mismatch, NaN/inf, s outside [0, 1], or a Σn that is not
            symmetric (relative tolerance 1e-8) or not positive definite; the message names n.
    """
    s = check_inputs(s, "s")
    mu = np.asarray(mu, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    n = s.shape[0]
    if mu.ndim != 2 or mu.shape[0] != n or mu.shape[1] == 0:
        raise InvalidInputError(f"mu: expected shape ({n}, D), got shape {mu.shape}")
    d = mu.shape[1]
    if sigma.shape != (n, d, d):
        raise InvalidInputError(f"sigma: expected shape ({n}, {d}, {d}), got shape {sigma.shape}")
    if not np.all(np.isfinite(mu)):
        raise InvalidInputError("mu: expected finite values, got NaN or inf")
    if not np.all(np.isfinite(sigma)):
        raise InvalidInputError("sigma: expected finite values, got NaN or inf")
    asym = np.abs(sigma - sigma.transpose(0, 2, 1)).max(axis=(1, 2))
    scale = np.maximum(np.abs(sigma).max(axis=(1, 2)), np.finfo(float).tiny)
    bad = np.flatnonzero(asym > _SYM_RTOL * scale)
    if bad.size:
        raise InvalidInputError(
            f"sigma[{bad[0]}]: expected a symmetric matrix, got asymmetry {asym[bad[0]]:.3g}"
        )
    try:
        np.linalg.cholesky(sigma)
    except np.linalg.LinAlgError:
        lowest = np.linalg.eigvalsh(sigma)[:, 0]
        i = int(np.argmin(lowest))
        raise InvalidInputError(
            f"sigma[{i}]: expected a positive definite matrix, got smallest eigenvalue "
            f"{lowest[i]:.3g}"
        ) from None
    return s, mu, sigma


@dataclass
class _Query:
    """Cached per-query quantities (see :meth:`KMP._query`)."""

    s_ext: np.ndarray  # [s_1 … s_N, s*_1 … s*_Q]
    kq: np.ndarray  # k*_s, (Q, N)
    mean: np.ndarray  # eq (1), (Q, D)
    kq_psi: np.ndarray | None = None  # k*_s Ψ_aa per axis, (D, Q, N), for decorrelated actions
    cov: np.ndarray | None = None  # eq (2), (Q, D, D)


def _check_positive(value: float, name: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidInputError(f"{name}: expected a finite value > 0, got {value!r}")
    return v


class KMP:
    """Kernelized Movement Primitive (paper §III-B) with soft null-space actions (§IV-B–D).

    Hyper-parameters default to the paper's: Matérn ν = 5/2 with l = 0.2, λ1 = λ2 = 0.25,
    α = 0.75 (and N = 100 reference points, chosen by the caller).

    Args:
        kernel: a :class:`~sct_sim.learning.kernels.Kernel`.
        lambda1: λ1 > 0, regularization of the mean (1) and of the projector (3).
        lambda2: λ2 > 0, regularization of the covariance (2).
        alpha: α > 0, covariance scale (2).

    Attributes (after :meth:`fit`):
        s_: reference inputs, (N,).
        mu_: reference means μn, (N, D).
        sigma_: reference covariances Σn, (N, D, D).
        psi_mu_: Ψμ = (K + λ1Σ)⁻¹ μ reshaped to (N, D).
    """

    def __init__(
        self,
        kernel: Kernel = Matern(nu=2.5, length_scale=0.2),  # noqa: B008 (frozen, immutable)
        lambda1: float = 0.25,
        lambda2: float = 0.25,
        alpha: float = 0.75,
    ) -> None:
        self.kernel = kernel
        self.lambda1 = lambda1
        self.lambda2 = lambda2
        self.alpha = alpha

    def __repr__(self) -> str:
        return (
            f"KMP(kernel={self.kernel!r}, lambda1={self.lambda1!r}, "
            f"lambda2={self.lambda2!r}, alpha={self.alpha!r})"
        )

    # ------------------------------------------------------------------ fitting

    def fit(self, s: ArrayLike, mu: ArrayLike, sigma: ArrayLike) -> KMP:
        """Fit on a reference distribution {s_n, μn, Σn}: one Cholesky of K + λΣ per λ.

        Args:
            s: reference inputs s_n ∈ [0, 1], shape (N,).
            mu: means μn, shape (N, D).
            sigma: covariances Σn, symmetric positive definite, shape (N, D, D).

        Returns:
            self.

        Raises:
            InvalidInputError: bad hyper-parameters or reference distribution.
        """
        if not isinstance(self.kernel, Kernel):
            raise InvalidInputError(f"kernel: expected a Kernel, got {type(self.kernel).__name__}")
        lam1 = _check_positive(self.lambda1, "lambda1")
        lam2 = _check_positive(self.lambda2, "lambda2")
        _check_positive(self.alpha, "alpha")
        s, mu, sigma = check_reference(s, mu, sigma)
        n, d = mu.shape
        k_big = np.kron(self.kernel(s), np.eye(d))
        chol1 = cho_factor(self._regularized(k_big, sigma, lam1), lower=True, check_finite=False)
        self._chol1 = chol1
        self._chol2 = (
            chol1
            if lam2 == lam1
            else cho_factor(self._regularized(k_big, sigma, lam2), lower=True, check_finite=False)
        )
        self._query_cache: _Query | None = None  # the last query, see _query
        self.s_, self.mu_, self.sigma_ = s, mu, sigma
        self.psi_mu_ = cho_solve(chol1, mu.ravel(), check_finite=False).reshape(n, d)
        return self

    def with_means(self, mu: ArrayLike) -> KMP:
        """A new KMP fitted on this one's inputs s_n and covariances Σn with other means μn.

        K + λΣ does not depend on μ, so its Cholesky factors are shared, and so are the last
        query's kernel rows k*_s, covariance (2) and k*_s Ψ_aa: only Ψμ (one solve) and the
        query's mean (1) are computed again. Bit for bit what ``fit(s_, mu, sigma_)`` gives
        (the same operations on the same operands), at a small share of its O(N³D³) cost: a
        task-parameterised state refits this way each time the runtime situates it
        (:meth:`sct_sim.sct.SctState.situate`). This KMP is left unchanged.

        Raises:
            InvalidInputError: ``mu`` is not (N, D) and finite.
        """
        self._check_fitted()
        mu = np.asarray(mu, dtype=float)
        if mu.shape != self.mu_.shape or not np.all(np.isfinite(mu)):
            raise InvalidInputError(
                f"mu: expected finite values of shape {self.mu_.shape}, got shape {mu.shape}"
            )
        new = KMP(self.kernel, self.lambda1, self.lambda2, self.alpha)
        new._chol1, new._chol2 = self._chol1, self._chol2
        new.s_, new.mu_, new.sigma_ = self.s_, mu, self.sigma_
        new.psi_mu_ = cho_solve(self._chol1, mu.ravel(), check_finite=False).reshape(mu.shape)
        new._query_cache = None
        q = self._query_cache
        if q is not None:  # the same grid, its μ-free parts shared (all read-only)
            mean = q.kq @ new.psi_mu_
            mean.flags.writeable = False
            new._query_cache = _Query(q.s_ext, q.kq, mean, q.kq_psi, q.cov)
        return new

    @staticmethod
    def _regularized(k_big: np.ndarray, sigma: np.ndarray, lam: float) -> np.ndarray:
        """K + λ·blockdiag(Σn), adding Σn onto the diagonal blocks in place of a block_diag."""
        n, d, _ = sigma.shape
        a = k_big.reshape(n, d, n, d).copy()
        idx = np.arange(n)
        a[idx, :, idx, :] += lam * sigma  # advanced indices first: a[n, :, n, :] is (N, D, D)
        return a.reshape(n * d, n * d)

    def _check_fitted(self) -> None:
        if not hasattr(self, "psi_mu_"):
            raise NotFittedError("KMP: expected fit(s, mu, sigma) before this call, got unfitted")

    @property
    def n_dims_(self) -> int:
        """Output dimension D."""
        self._check_fitted()
        return self.mu_.shape[1]

    # ------------------------------------------------------------------ prediction

    def predict(
        self,
        s_star: ArrayLike,
        actions: Sequence[NullSpaceAction] = (),
        decorrelate: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Mean (1)/(3)/(5)–(7) and covariance (2) at the query inputs.

        Args:
            s_star: query inputs s* ∈ [0, 1], shape (Q,).
            actions: null-space actions; their effects add (eq 6/7). They never change the
                covariance.
            decorrelate: use the decorrelated action (5)/(7) (default) or the plain (3)/(6).

        Returns:
            mean (Q, D) and covariance (Q, D, D), with
            D[ξ(s*)] = α (k** − k* (K + λ2Σ)⁻¹ k*ᵀ).
        """
        mean = self.predict_mean(s_star, actions, decorrelate)
        query = self._query(s_star)
        if query.cov is None:  # actions never change it: kept with the query grid
            kq = query.kq  # (Q, N)
            n, d = self.mu_.shape
            q = kq.shape[0]
            # (K + λ2Σ)⁻¹ k*ᵀ for all queries in one solve; k*ᵀ = kq.T ⊗ I_D is (ND, QD).
            x = cho_solve(self._chol2, np.kron(kq.T, np.eye(d)), check_finite=False)
            kxk = np.einsum("qi,iaqb->qab", kq, x.reshape(n, d, q, d))
            k_ss = self.kernel.profile(np.zeros(1))[0]
            cov = self.alpha * (k_ss * np.eye(d) - kxk)
            cov = 0.5 * (cov + cov.transpose(0, 2, 1))
            cov.flags.writeable = False
            query.cov = cov
        return mean, query.cov.copy()

    def predict_mean(
        self,
        s_star: ArrayLike,
        actions: Sequence[NullSpaceAction] = (),
        decorrelate: bool = True,
    ) -> np.ndarray:
        """Mean only: eq (1) plus the null-space actions, eq (3)/(6) or (5)/(7).

        Every projector is linear in ξ̂ and built from the fixed Ψ, so the P actions collapse
        into one N×D right-hand side r = Σ_i K̂_i ξ̂_i:

            plain (6):         Σ_i P(s*, ŝ_i) ξ̂_i = Σ_i k(s*, ŝ_i) ξ̂_i − k* Ψ r,
            decorrelated (7):  the same with Ψ replaced by its per-axis diagonal blocks
                               Ψ_ij[a, a], which is diag(P(s*, ŝ_i)) ⊙ ξ̂_i summed over i.

        Ψ_aa r_a is the axis-a part of Ψ applied to r_a placed on axis a: one Cholesky solve
        with D right-hand sides, O(N²D²). Repeated queries on one grid (the correction-mode
        tick, the cylinder rebuild) instead keep k*_s Ψ_aa, built once per grid by one solve
        against the kernel rows, and cost one batched mat-vec, O(QND). Either way the cost
        grows only as O((Q + N) P D) with the number of actions P.

        Args:
            s_star: query inputs s* ∈ [0, 1], shape (Q,).
            actions: null-space actions (D-dimensional ξ̂ each).
            decorrelate: decorrelated (5)/(7) if True, plain (3)/(6) otherwise.

        Returns:
            mean, shape (Q, D).
        """
        self._check_fitted()
        q = self._query(s_star)
        if len(actions) == 0:
            return q.mean.copy()
        s_hat, xi_hat = self._stack_actions(actions)
        n, d = self.mu_.shape
        k_hat = self.kernel.gram(q.s_ext, s_hat)  # rows k(s_n, ŝ_i) for n < N, then k(s*, ŝ_i)
        khat_xi = k_hat[:n] @ xi_hat  # r = Σ_i K̂_i ξ̂_i as (N, D)
        if decorrelate and q.kq_psi is None and q.kq.shape[0] <= n:
            q.kq_psi = self._kq_psi(q.kq)
        if decorrelate and q.kq_psi is not None:
            # (k*_s Ψ_aa) r[:, a]: one batched mat-vec per axis.
            leak = np.matmul(q.kq_psi, khat_xi.T[:, :, None])[:, :, 0].T
        elif decorrelate:
            axes = np.arange(d)
            rhs = np.zeros((n, d, d))  # column a: r[:, a] on axis a, zero on the others
            rhs[:, axes, axes] = khat_xi
            x = cho_solve(self._chol1, rhs.reshape(n * d, d), check_finite=False)
            leak = q.kq @ x.reshape(n, d, d)[:, axes, axes]  # column a: k*_s Ψ_aa r[:, a]
        else:
            w = cho_solve(self._chol1, khat_xi.ravel(), check_finite=False).reshape(n, d)
            leak = q.kq @ w
        return q.mean + k_hat[n:] @ xi_hat - leak

    def _query(self, s_star: ArrayLike) -> _Query:
        """Kernel rows and base mean (1) for s*, reusing the last query's if s* is equal.

        Correction mode and the cylinder rebuild query the same N inputs on every tick, so the
        Q×N kernel evaluation, the base mean and (once asked for) the covariance are kept for
        the last s* (a one-entry cache; results are identical with or without it).
        """
        arr = np.asarray(s_star, dtype=float)
        q = self._query_cache
        n = self.s_.shape[0]
        if q is not None and arr.shape == (q.kq.shape[0],) and np.array_equal(arr, q.s_ext[n:]):
            return q
        s_q = check_inputs(arr, "s_star")
        kq = self.kernel.gram(s_q, self.s_)
        q = _Query(np.concatenate([self.s_, s_q]), kq, kq @ self.psi_mu_)
        for a in (q.s_ext, q.kq, q.mean):
            a.flags.writeable = False
        self._query_cache = q
        return q

    def projector(self, s_star: ArrayLike, s_hat: ArrayLike) -> np.ndarray:
        """Soft null-space projector P(s*, ŝ) = k̂* − k* Ψ K̂ of eq (3).

        Ψ K̂ for all ŝ at once is one Cholesky solve with an ND × (P·D) right-hand side.

        Args:
            s_star: query inputs, shape (Q,).
            s_hat: action inputs, a scalar or shape (P,).

        Returns:
            (Q, D, D) for a scalar ``s_hat``, else (Q, P, D, D). The decorrelated action (5)
            uses only the diagonal of each D×D block.
        """
        self._check_fitted()
        scalar = np.ndim(s_hat) == 0
        s_star = check_inputs(s_star, "s_star")
        s_hat = check_inputs(s_hat, "s_hat")
        n, d = self.mu_.shape
        p = s_hat.shape[0]
        khat = self.kernel(self.s_, s_hat)  # (N, P)
        x = cho_solve(self._chol1, np.kron(khat, np.eye(d)), check_finite=False)
        kq = self.kernel(s_star, self.s_)
        # k* (Ψ K̂) as one matrix product (BLAS): an einsum over the same indices ran as one
        # unoptimised loop, 0.3 s for the N query inputs and a push's P = 81 actions.
        kpk = (kq @ x.reshape(n, d * p * d)).reshape(-1, d, p, d).transpose(0, 2, 1, 3)
        proj = self.kernel(s_star, s_hat)[:, :, None, None] * np.eye(d) - kpk
        return proj[:, 0] if scalar else proj

    def _kq_psi(self, kq: np.ndarray) -> np.ndarray:
        """k*_s Ψ_aa for every axis a, (D, Q, N): the axis-a parts of Ψ (k*_s ⊗ I_D)ᵀ.

        One solve against the kernel rows, O(N²D²·QD). Never from an explicit Ψ: its entries
        are ~1/(λΣn) where Σn is small, and their round-off does not cancel (see the module
        docstring).
        """
        n, d = self.mu_.shape
        q = kq.shape[0]
        x = cho_solve(self._chol1, np.kron(kq.T, np.eye(d)), check_finite=False)
        axes = np.arange(d)
        # x[j, a, q, b] = (Ψ (k*_s ⊗ I))[(j, a), (q, b)]; Ψ is symmetric.
        return np.ascontiguousarray(x.reshape(n, d, q, d)[:, axes, :, axes].transpose(0, 2, 1))

    def _stack_actions(self, actions: Sequence[NullSpaceAction]) -> tuple[np.ndarray, np.ndarray]:
        d = self.mu_.shape[1]
        if not all(isinstance(a, NullSpaceAction) for a in actions):
            bad = next(a for a in actions if not isinstance(a, NullSpaceAction))
            raise InvalidInputError(
                f"actions: expected NullSpaceAction items, got {type(bad).__name__}"
            )
        s_hat = np.array([a.s_hat for a in actions])
        try:
            xi_hat = np.array([a.xi_hat for a in actions])
        except ValueError:  # ragged: the dimensions differ between actions
            xi_hat = np.empty((0,))
        if xi_hat.shape != (len(actions), d):
            shapes = sorted({a.xi_hat.shape for a in actions})
            raise InvalidInputError(f"actions: expected xi_hat of shape ({d},), got {shapes}")
        return s_hat, xi_hat

    # ------------------------------------------------------------------ via-points

    def with_via_point(
        self,
        s_bar: ArrayLike,
        mu_bar: ArrayLike,
        sigma_bar: ArrayLike,
        mode: Literal["add", "replace"] = "add",
    ) -> KMP:
        """A new KMP refitted with via-point(s) {s̄, μ̄, Σ̄} (paper §III-B-1); O(N³).

        ``mode="add"`` appends the via-points to the reference distribution (N + V points);
        ``mode="replace"`` overwrites the reference point nearest to each s̄ (N stays). A small
        Σ̄ makes the mean pass through μ̄ and also shrinks the covariance there, which is why the
        null-space actions are preferred. This KMP is left unchanged.

        Args:
            s_bar: via inputs, a scalar or shape (V,), in [0, 1].
            mu_bar: via means, shape (D,) or (V, D).
            sigma_bar: via covariances, shape (D, D) or (V, D, D).
            mode: "add" or "replace".

        Returns:
            A new fitted KMP with the same hyper-parameters.
        """
        self._check_fitted()
        if mode not in ("add", "replace"):
            raise InvalidInputError(f"mode: expected 'add' or 'replace', got {mode!r}")
        d = self.mu_.shape[1]
        s_bar = check_inputs(s_bar, "s_bar")
        v = s_bar.shape[0]
        mu_bar = np.asarray(mu_bar, dtype=float)
        sigma_bar = np.asarray(sigma_bar, dtype=float)
        if mu_bar.ndim == 1:
            mu_bar = mu_bar[None]
        if sigma_bar.ndim == 2:
            sigma_bar = sigma_bar[None]
        if mu_bar.shape != (v, d):
            raise InvalidInputError(f"mu_bar: expected shape ({v}, {d}), got shape {mu_bar.shape}")
        if sigma_bar.shape != (v, d, d):
            raise InvalidInputError(
                f"sigma_bar: expected shape ({v}, {d}, {d}), got shape {sigma_bar.shape}"
            )
        if mode == "add":
            s = np.concatenate([self.s_, s_bar])
            mu = np.concatenate([self.mu_, mu_bar])
            sigma = np.concatenate([self.sigma_, sigma_bar])
        else:
            nearest = np.argmin(np.abs(self.s_[None, :] - s_bar[:, None]), axis=1)
            if np.unique(nearest).size != v:
                raise InvalidInputError(
                    "s_bar: expected via-points with distinct nearest reference points, "
                    "got two replacing the same one"
                )
            s, mu, sigma = self.s_.copy(), self.mu_.copy(), self.sigma_.copy()
            s[nearest], mu[nearest], sigma[nearest] = s_bar, mu_bar, sigma_bar
        clone = type(self)(
            kernel=self.kernel, lambda1=self.lambda1, lambda2=self.lambda2, alpha=self.alpha
        )
        return clone.fit(s, mu, sigma)
