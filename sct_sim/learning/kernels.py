"""Stationary kernels on the scalar input s (docs/design.md §3.2).

All kernels are normalized so that k(s, s) = 1, which makes the KMP prior covariance
k** I_D of eq (2) the identity and lets far-from-data predictions fall back to α·I.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.errors import InvalidInputError

_SQRT3 = math.sqrt(3.0)
_SQRT5 = math.sqrt(5.0)


def _as_inputs(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        arr = arr[None]
    if arr.ndim != 1:
        raise InvalidInputError(f"kernel input {name}: expected a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"kernel input {name}: expected finite values, got NaN or inf")
    return arr


class Kernel(abc.ABC):
    """Base of the stationary kernels k(a, b) = f(|a − b| / l) with f(0) = 1.

    Subclasses are frozen dataclasses with a ``length_scale`` field (l > 0, in units of s).
    """

    length_scale: float

    def __post_init__(self) -> None:
        l = float(self.length_scale)
        if not (math.isfinite(l) and l > 0.0):
            raise InvalidInputError(f"length_scale: expected a finite value > 0, got {l!r}")
        object.__setattr__(self, "length_scale", l)

    @abc.abstractmethod
    def profile(self, r: np.ndarray) -> np.ndarray:
        """The kernel as a function of the scaled distance r = |a − b| / l ≥ 0."""

    def __call__(self, a: ArrayLike, b: ArrayLike | None = None) -> np.ndarray:
        """Gram matrix G[i, j] = k(a_i, b_j).

        Args:
            a: inputs, shape (n,) (a scalar is treated as shape (1,)).
            b: inputs, shape (m,); defaults to ``a``.

        Returns:
            Array of shape (n, m).
        """
        a = _as_inputs(a, "a")
        b = a if b is None else _as_inputs(b, "b")
        return self.gram(a, b)

    def gram(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Gram matrix of already validated 1-D float arrays (the hot path skips the checks)."""
        return self.profile(np.abs(a[:, None] - b[None, :]) * (1.0 / self.length_scale))


@dataclass(frozen=True)
class Matern(Kernel):
    """Matérn kernel with half-integer smoothness ν ∈ {1/2, 3/2, 5/2}.

    With r = |a − b| / l:

    * ν = 1/2: k = exp(−r)
    * ν = 3/2: k = (1 + √3 r) exp(−√3 r)
    * ν = 5/2: k = (1 + √5 r + 5r²/3) exp(−√5 r)  (the paper's choice, "p = 2", l = 0.2)

    Attributes:
        nu: smoothness ν, one of 0.5, 1.5, 2.5.
        length_scale: l > 0.
    """

    nu: float = 2.5
    length_scale: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.nu not in (0.5, 1.5, 2.5):
            raise InvalidInputError(f"Matern nu: expected one of 0.5, 1.5, 2.5, got {self.nu!r}")
        object.__setattr__(self, "nu", float(self.nu))

    def profile(self, r: np.ndarray) -> np.ndarray:
        if self.nu == 0.5:
            return np.exp(-r)
        if self.nu == 1.5:
            t = _SQRT3 * r
            return (1.0 + t) * np.exp(-t)
        t = _SQRT5 * r
        return (1.0 + t + t * t / 3.0) * np.exp(-t)


@dataclass(frozen=True)
class RBF(Kernel):
    """Squared-exponential kernel k = exp(−r² / 2), r = |a − b| / l.

    Attributes:
        length_scale: l > 0.
    """

    length_scale: float = 0.2

    def profile(self, r: np.ndarray) -> np.ndarray:
        return np.exp(-0.5 * r * r)
