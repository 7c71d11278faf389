"""Soft null-space actions on a KMP (paper eqs 3, 5, 6, 7; docs/design.md §3.4–§3.7).

An action is a desired modulation ξ̂ ∈ R^D of the KMP mean at input ŝ. The KMP applies it
through the soft null-space projector P(s*, ŝ) (see :meth:`sct_sim.learning.KMP.projector`);
this module only describes actions and spreads one command over several inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.errors import InvalidInputError, check_int


@dataclass(frozen=True)
class NullSpaceAction:
    """One modulation ξ̂ applied at input ŝ (eq 3).

    Attributes:
        s_hat: input ŝ ∈ [0, 1] where the modulation is applied.
        xi_hat: modulation ξ̂, shape (D,), finite. Stored as a read-only float copy.
    """

    s_hat: float
    xi_hat: np.ndarray

    def __post_init__(self) -> None:
        s = float(self.s_hat)
        if not (math.isfinite(s) and 0.0 <= s <= 1.0):
            raise InvalidInputError(f"NullSpaceAction s_hat: expected a value in [0, 1], got {s!r}")
        xi = np.array(self.xi_hat, dtype=float)
        if xi.ndim != 1 or xi.size == 0:
            raise InvalidInputError(
                f"NullSpaceAction xi_hat: expected shape (D,), got shape {xi.shape}"
            )
        if not np.all(np.isfinite(xi)):
            raise InvalidInputError("NullSpaceAction xi_hat: expected finite values, got NaN/inf")
        xi.flags.writeable = False
        object.__setattr__(self, "s_hat", s)
        object.__setattr__(self, "xi_hat", xi)

    @classmethod
    def _trusted(cls, s_hat: float, xi_hat: np.ndarray) -> NullSpaceAction:
        """Build from values that are valid by construction (read-only xi_hat), unchecked."""
        action = object.__new__(cls)
        object.__setattr__(action, "s_hat", s_hat)
        object.__setattr__(action, "xi_hat", xi_hat)
        return action


def spread_actions(
    s_hat: float, xi_hat: ArrayLike, n_actions: int, decay: float, spacing: float
) -> tuple[NullSpaceAction, ...]:
    """Spread one command ξ̂ over P actions centred on ŝ (paper §IV-D, eqs 6 and 7).

    With centre index c = (P − 1)/2, action i = 0 … P−1 is

        ŝ_i = clip(ŝ + (i − c)·spacing, 0, 1),   ξ̂_i = exp(−decay·|i − c|) · ξ̂.

    For odd P the centre action sits at ŝ with the full ξ̂; for even P the two middle actions
    sit half a spacing either side of ŝ with exp(−decay/2)·ξ̂ each. Inputs that would fall
    outside [0, 1] are clipped onto the end, so near an end several actions land on s = 0 (or 1)
    and their effects add there: none of the user's command is dropped. Following the paper's
    footnote 2 the actions are independent (no K⁻¹ coupling between them); their effects add.

    Args:
        s_hat: centre ŝ ∈ [0, 1].
        xi_hat: command ξ̂, shape (D,).
        n_actions: P ≥ 1.
        decay: exponential decay rate per action step, ≥ 0 (0 gives P equal actions).
        spacing: distance between neighbouring ŝ_i in units of s, > 0; the reference spacing
            1/(N − 1) puts the actions on neighbouring reference inputs.

    Returns:
        P actions, ordered by increasing ŝ_i.
    """
    check_int("n_actions", n_actions, 1)
    decay, spacing = float(decay), float(spacing)
    if not (math.isfinite(decay) and decay >= 0.0):
        raise InvalidInputError(f"decay: expected a finite value >= 0, got {decay!r}")
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise InvalidInputError(f"spacing: expected a finite value > 0, got {spacing!r}")
    centre = NullSpaceAction(s_hat, np.asarray(xi_hat))  # validates ŝ and ξ̂ once
    if n_actions == 1:
        return (centre,)
    offsets = np.arange(n_actions) - 0.5 * (n_actions - 1)
    s_i = np.clip(centre.s_hat + offsets * spacing, 0.0, 1.0).tolist()
    xi_i = np.exp(-decay * np.abs(offsets))[:, None] * centre.xi_hat
    xi_i.flags.writeable = False
    # Every ŝ_i is clipped into [0, 1] and every ξ̂_i is a finite multiple of the validated ξ̂,
    # so the P actions need no second validation (this is on the correction-mode hot path).
    return tuple(NullSpaceAction._trusted(s, xi) for s, xi in zip(s_i, xi_i, strict=True))
