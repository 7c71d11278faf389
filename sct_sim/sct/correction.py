"""Correction mode: the user bends a state's constraint with the joystick (paper §IV-B–D).

While correcting, the arm holds still and the 3D command is split against the directrix
tangent t at the modulation input ŝ:

* u∥ = (u·t) t slides ŝ along the directrix (the red sphere at μ(ŝ) in the viewer);
* u⊥ = u − u∥ accumulates the modulation ξ̂ = g ∫ u⊥ dt of eq (4), applied at ŝ;
* if ‖u∥‖ > ‖u⊥‖ the user mainly means to slide, so u⊥ is treated as zero (§V-B).

Each push (ξ̂ accumulated at one ŝ) becomes P null-space actions spread around ŝ with
exponential decay (eqs 6/7, :func:`~sct_sim.learning.spread_actions`), decorrelated (eq 5)
unless the state says otherwise. The preview cylinder is rebuilt from the state's committed
corrections plus these actions on every change; the covariance is never modified.

Gain. The soft null-space projector P(ŝ, ŝ) scales ξ̂ by the local data variance relative to
the kernel's unit variance, which for positions in metres is of order 1e-5 (and some 50 times
smaller near the grasp, where the demonstrations agree). Eq (4) is therefore multiplied by

    g / (p_max^(1−γ) · p(ŝ_i)^γ)

for every action i, with p(s) = tr P(s, s) / D and p_max its largest value over the state's
inputs. With γ = 0 the
paper's uncertainty-aware scaling is kept unchanged: where the demonstrations vary most one
command-second moves the mean by g metres, elsewhere proportionally less. γ = 1 removes the
scaling (every place moves g metres per command-second). The paper (§VI-B) proposes such a
hyper-parameter as an outlook; the default γ = 0.5 keeps stiff places stiffer, but by the
square root of the ratio, so raising the grasp takes tens of seconds rather than minutes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.errors import InvalidInputError
from sct_sim.learning import NullSpaceAction, spread_actions
from sct_sim.sct.template import SctState

#: Half-width, in reference spacings, of the chord that defines the directrix direction at ŝ.
TANGENT_WINDOW = 3


@dataclass(frozen=True)
class CorrectionSettings:
    """Parameters of correction mode.

    Attributes:
        gain: g, metres per command-second at the least constrained place (eq 4's gain).
        stiffness_compensation: γ ∈ [0, 1], see the module docstring (0: the paper's scaling).
        s_speed: Speed of ŝ along the directrix at full tangential command, 1/s.
        n_actions: P, actions per push (eqs 6/7); 1 reproduces eq (3)/(5).
        decay: Exponential decay of the action magnitudes per step away from ŝ.
        spacing: Distance between neighbouring actions in s; None: the reference spacing
            1/(N − 1), the paper's "neighbouring reference inputs". Where the demonstrations
            agree, one action bends only a point or two, so wider gaps would leave ripples.
    """

    gain: float = 0.05
    stiffness_compensation: float = 0.5
    s_speed: float = 0.25
    n_actions: int = 15
    decay: float = 0.15
    spacing: float | None = None

    def __post_init__(self) -> None:
        for name in ("gain", "s_speed", "decay"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidInputError(f"correction {name} must be finite and >= 0, got {v!r}")
        if self.spacing is not None and not (math.isfinite(self.spacing) and self.spacing > 0):
            raise InvalidInputError(f"correction spacing must be > 0, got {self.spacing!r}")
        if not 0.0 <= self.stiffness_compensation <= 1.0:
            raise InvalidInputError(
                f"stiffness_compensation must be in [0, 1], got {self.stiffness_compensation!r}"
            )
        if self.n_actions < 1:
            raise InvalidInputError(f"correction n_actions must be >= 1, got {self.n_actions}")


@dataclass
class _Push:
    s_hat: float
    xi: np.ndarray  # accumulated g·∫u⊥dt scaled by the stiffness compensation, object frame
    settings: CorrectionSettings  # P, decay and spacing in force when the push was made


def projector_softness(state: SctState) -> np.ndarray:
    """p(s) = tr P(s, s) / D at the state's inputs: how far a unit action at s moves the mean."""
    s = state.inputs
    p = state.fitted_kmp.projector(s, s)  # (Q, Q, D, D)
    idx = np.arange(len(s))
    return np.trace(p[idx, idx], axis1=1, axis2=2) / p.shape[-1]


class CorrectionSession:
    """One visit to correction mode on one state.

    Args:
        state: The state whose constraint is bent.
        s_hat: Starting modulation input ŝ ∈ [0, 1] (usually where the target is).
        settings: Gains and action spreading. The attribute may be replaced during the session
            (e.g. by a script that uses wider pushes for long stretches); each push keeps the
            settings it was made with.
    """

    def __init__(self, state: SctState, s_hat: float, settings: CorrectionSettings) -> None:
        self.state = state
        self.settings = settings
        self.s_hat = float(np.clip(s_hat, 0.0, 1.0))
        self.n_commands = 0
        self.duration = 0.0
        self._pushes: list[_Push] = []
        self._softness = projector_softness(state)
        self.preview: GeneralizedCylinder = state.constraint
        self._start = state.constraint

    # ------------------------------------------------------------------ inputs
    def tangent(self) -> np.ndarray:
        """Unit directrix direction at ŝ (object frame = world axes).

        Taken on the directrix as it was when the session started, as the chord over
        ±``TANGENT_WINDOW`` reference spacings: the user's sense of "along" and "across" must
        not turn under their hand while they push (a push that bends a stiff, narrow place
        would otherwise tilt the local direction until the push counts as sliding).
        """
        c = self._start.centers
        n = len(c)
        i = self.s_hat * (n - 1)
        lo = max(int(np.floor(i - TANGENT_WINDOW)), 0)
        hi = min(int(np.ceil(i + TANGENT_WINDOW)), n - 1)
        v = c[hi] - c[lo]
        norm = np.linalg.norm(v)
        return v / norm if norm > 0 else self._start.tangents[int(round(i))]

    def split(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u∥, u⊥) against the tangent at ŝ, with the nullify rule applied to u⊥."""
        t = self.tangent()
        u_par = float(u @ t) * t
        u_perp = u - u_par
        if np.linalg.norm(u_par) > np.linalg.norm(u_perp):
            u_perp = np.zeros(3)
        return u_par, u_perp

    def tick(self, u: np.ndarray, dt: float) -> bool:
        """Apply one command for ``dt`` seconds; True if the preview changed."""
        self.duration += dt
        if not np.any(u):
            return False
        self.n_commands += 1
        # u∥ selects ŝ while u⊥ bends at it, at the same time (paper §IV-B).
        u_par, u_perp = self.split(u)
        step = self.settings.s_speed * dt * float(u_par @ self.tangent())
        changed = bool(np.any(u_perp))
        if changed:
            xi = self.xi_per_command_second() * dt * u_perp
            last = self._pushes[-1] if self._pushes else None
            # Pushes within half a reference spacing of the last one merge into it: ŝ finer
            # than the reference grid cannot be told apart, and merging keeps P·pushes small.
            near = 0.5 / (self.state.n_points - 1)
            if (
                last is not None
                and abs(last.s_hat - self.s_hat) < near
                and last.settings == self.settings
            ):
                last.xi = last.xi + xi
            else:
                self._pushes.append(_Push(self.s_hat, xi, self.settings))
            self.preview = self.state.rebuild(extra=self.actions)
        self.s_hat = float(np.clip(self.s_hat + step, 0.0, 1.0))
        return changed

    def xi_per_command_second(self) -> float:
        """g / p_max: the factor of eq (4) before the per-action stiffness compensation."""
        return self.settings.gain / float(self._softness.max())

    def _compensation(self, s_hat: np.ndarray, gamma: float) -> np.ndarray:
        """(p_max / p(ŝ_i))^γ for actions at ŝ_i."""
        p_here = np.maximum(np.interp(s_hat, self.state.inputs, self._softness), 1e-300)
        return (float(self._softness.max()) / p_here) ** gamma

    # ------------------------------------------------------------------ results
    @property
    def actions(self) -> tuple[NullSpaceAction, ...]:
        """The null-space actions of this session (P per push)."""
        out: list[NullSpaceAction] = []
        for push in self._pushes:
            st = push.settings
            spacing = st.spacing or 1.0 / (self.state.n_points - 1)
            spread = spread_actions(push.s_hat, push.xi, st.n_actions, st.decay, spacing)
            scale = self._compensation(
                np.array([a.s_hat for a in spread]), st.stiffness_compensation
            )
            out.extend(
                NullSpaceAction(a.s_hat, k * a.xi_hat) for a, k in zip(spread, scale, strict=True)
            )
        return tuple(out)

    def point(self) -> np.ndarray:
        """μ(ŝ) on the preview directrix, object frame (where the red sphere is drawn)."""
        c = self.preview.centers
        x = self.s_hat * (len(c) - 1)
        j = min(int(x), len(c) - 2)
        w = x - j
        return (1.0 - w) * c[j] + w * c[j + 1]


def deformation_pct(state: SctState, constraint: GeneralizedCylinder | None = None) -> float:
    """Deformed directrix length / original length − 1, in percent (paper Table I)."""
    original = state.original_length
    c = state.constraint if constraint is None else constraint
    return 100.0 * (c.length / original - 1.0)
