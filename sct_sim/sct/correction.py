"""Correction mode: the user bends a state's constraint with the joystick (paper §IV-B–D).

While correcting, the arm holds still and the 3D command is split against the directrix
tangent t at the modulation input ŝ:

* u∥ = (u·t) t slides ŝ along the directrix (the red sphere at μ(ŝ) in the viewer);
* u⊥ = u − u∥ accumulates the command c = ∫ u⊥ dt of eq (4), applied at ŝ;
* if ‖u∥‖ > ‖u⊥‖ the user mainly means to slide, so u⊥ is treated as zero (§V-B).

Each push (c accumulated at one ŝ) bends at the directrix point nearest ŝ
(:func:`nearest_input`) and becomes P null-space actions, one per directrix point within ± r of
it (or, for an explicit ``n_actions``, spaced by :func:`~sct_sim.learning.spread_actions`),
with the decay profile below (eqs 6/7), decorrelated (eq 5) unless the state says otherwise.
The covariance is never modified.

Stroke gain and shape (the one place where the command is scaled; :func:`stroke_shape`). The
decorrelated action moves axis a of the mean at s* by Σ_i P_aa(s*, ŝ_i) ξ̂_ia (eqs 5/7): the
projector's diagonal is the local data variance of that axis relative to the kernel's unit
variance, of order 1e-5 for positions in metres and up to 60 times smaller, per axis, where the
demonstrations agree. With p_a(s) = P_aa(s, s) and p_a,max its largest value over the state's
inputs, a push with command c (command-seconds per axis) makes the actions

    ξ̂_ia = c_a · v_ia · g (p_a(ŝ)/p_a,max)^(1−γ) / E_a,      E_a = Σ_i P_aa(ŝ, ŝ_i) v_ia,

so the mean at ŝ moves by exactly g (p_a(ŝ)/p_a,max)^(1−γ) metres per command-second on every
axis a, for any P and spread (also near the ends): the softest place of each axis moves g.
γ = 0 keeps the paper's uncertainty-aware scaling of the speed (a stroke at a stiff place moves
proportionally less); γ = 1 removes it (every place moves g). The paper (§VI-B) proposes such a
hyper-parameter as an outlook. The profile v_i ≥ 0 is chosen (non-negative least squares) so
that the push's *effect* on the directrix, Σ_i P_aa(s*, ŝ_i) v_ia, decays exponentially from ŝ
(the paper's "magnitude decaying exponentially from the center", §IV-D, applied to what the
user sees rather than to ξ̂_i itself). Where the projector is narrow this is
v_i ∝ e^(−decay·|ŝ_i − ŝ|/r) / P_aa(ŝ_i, ŝ_i): each action compensated for its own stiffness,
so that the stretch bends by the decay profile instead of kinking where the stiffness changes.
Where the projector is wide (the start, where the demonstrations differ) neighbouring actions
overlap, and the solve accounts for it: scaling each action alone moved the end of the path less
than its neighbours, and a push there left a hook. Eqs (3)–(7) themselves are untouched.

Reach. Where the demonstrations agree the projector P(s*, ŝ) reaches only one or two reference
spacings (the KMP nearly interpolates μn there), much less than the kernel's length scale l.
A person means "this part of the path", so one push is spread over ŝ ± r with r = 2l by
default (:data:`REACH_PER_LENGTH_SCALE`), one action per reference input in that window, with
the effect decaying by ``decay`` e-folds from ŝ to ŝ ± r (3 by default: a push fades out to
5 % at the ends of its window instead of stopping there with a step that kinks the path).

No folds. A bend is accepted only if no stretch of the bent directrix at least
:data:`FOLD_SCALE_M` long (on the learned path) turns more than :data:`MAX_TURN_DEG` from the
learned direction of that stretch (:class:`~sct_sim.sct.folds.FoldCheck`, where the rule and
its exception at the path's end live): a push (tick) that would fold the path back against the
way the pilot travels is refused, and the preview stays at the last accepted bend (the
constraint resists, like a wall).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from sct_sim.constraints import Constraint
from sct_sim.errors import InvalidInputError
from sct_sim.learning import KMP, NullSpaceAction, spread_actions
from sct_sim.sct.folds import FOLD_SCALE_M, FoldCheck
from sct_sim.sct.template import SctState

#: Half-width, in reference spacings, of the chord that defines the directrix direction at ŝ.
TANGENT_WINDOW = 3
#: Default reach r of one push, as a multiple of the kernel length scale l (r = 2l: with the
#: default 3 e-folds a push bends about ±2l/3 of the path to more than a third of its centre,
#: a Matérn l = 0.2 kernel's neighbourhood. With r = l a push raised a bump 2 cm wide, and
#: raising a 15 cm stretch took a row of bumps whose ripples added a fifth to its length).
REACH_PER_LENGTH_SCALE = 2.0
#: Weight of the penalty on differences of neighbouring (stiffness-compensated) action
#: magnitudes in a push's profile fit (:func:`_profile_actions`), relative to the fit of the
#: profile itself (values of order 1).
PROFILE_SMOOTHING = 0.3


@dataclass(frozen=True)
class CorrectionSettings:
    """Parameters of correction mode.

    Attributes:
        gain: g, metres per command-second at the least constrained place of each axis.
        stiffness_compensation: γ ∈ [0, 1], see the module docstring (0: the paper's scaling).
        s_speed: Speed of ŝ along the directrix at full tangential command, 1/s.
        reach: r, half-width in s of the actions of one push; None: REACH_PER_LENGTH_SCALE
            times the kernel length scale.
        n_actions: P, actions per push (eqs 6/7); 1 reproduces eq (3)/(5); None: one action
            per reference input within ŝ ± r (fewer leave ripples where the projector is
            narrow).
        decay: e-folds of the push's effect from ŝ to ŝ ± r (eq 6/7's exponential decay).
    """

    gain: float = 0.05
    stiffness_compensation: float = 0.5
    s_speed: float = 0.25
    reach: float | None = None
    n_actions: int | None = None
    decay: float = 3.0

    def __post_init__(self) -> None:
        for name in ("gain", "s_speed", "decay"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidInputError(f"correction {name} must be finite and >= 0, got {v!r}")
        if self.reach is not None and not (math.isfinite(self.reach) and self.reach > 0):
            raise InvalidInputError(f"correction reach must be > 0, got {self.reach!r}")
        if not 0.0 <= self.stiffness_compensation <= 1.0:
            raise InvalidInputError(
                f"stiffness_compensation must be in [0, 1], got {self.stiffness_compensation!r}"
            )
        if self.n_actions is not None and self.n_actions < 1:
            raise InvalidInputError(f"correction n_actions must be >= 1, got {self.n_actions}")

    def spread_for(self, state: SctState) -> tuple[int, float, float]:
        """(P, spacing, decay per action step) of one push on ``state``."""
        reach = self.reach
        if reach is None:
            reach = REACH_PER_LENGTH_SCALE * float(state.kmp.kernel.length_scale)
        n = self.n_actions
        if n is None:
            n = 2 * max(int(round(reach * (state.n_points - 1))), 0) + 1
        if n == 1:
            return 1, 1.0, 0.0
        spacing = 2.0 * reach / (n - 1)
        return n, spacing, self.decay * spacing / reach


def projector_softness(state: SctState) -> np.ndarray:
    """p_a(s) = P_aa(s, s) at the state's inputs, (Q, D): how far a unit action on axis a at s
    moves the mean there (eq 5)."""
    s = state.inputs
    p = state.fitted_kmp.projector(s, s)  # (Q, Q, D, D)
    idx = np.arange(len(s))
    return np.diagonal(p[idx, idx], axis1=1, axis2=2).copy()


def nearest_input(state: SctState, s: float) -> float:
    """The directrix point's input nearest s (of ``state.inputs``, which for a learned SCT are
    the KMP's reference inputs): where a push at s bends the directrix.

    Where Σn is small the projector is narrower than the inputs' spacing, so an action between
    two inputs moves neither as meant; and ŝ finer than the drawn directrix points cannot be
    told apart by the person anyway.
    """
    return float(state.inputs[int(round(float(np.clip(s, 0.0, 1.0)) * (state.n_points - 1)))])


def stroke_shape(
    state: SctState, s_hat: float, settings: CorrectionSettings, p_max: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The actions of one push per unit command: inputs ŝ_i (P,) and ξ̂_i per command-second
    (P, D), so that the mean at ŝ moves g (p_a(ŝ)/p_a,max)^(1−γ) per command-second on axis a
    and its neighbours by the decay profile (module docstring, "Stroke gain"). ``p_max`` is
    p_a,max, (D,)."""
    n, spacing, step_decay = settings.spread_for(state)
    d = state.mu.shape[1]
    kmp, gamma = state.fitted_kmp, settings.stiffness_compensation
    s_hat = nearest_input(state, s_hat)
    p_here = np.diagonal(kmp.projector(np.array([s_hat]), s_hat)[0])  # (D,)
    want = settings.gain * (np.maximum(p_here, 0.0) / p_max) ** (1.0 - gamma)
    if n == 1:  # eq (3)/(5) with one action at ŝ
        s_i = np.array([s_hat])
        v = np.ones((1, d))
    else:
        if settings.n_actions is None:  # one action per reference input within ŝ ± r
            steps = np.arange(state.n_points) - round(s_hat * (state.n_points - 1))
            half = (n - 1) // 2
            s_i = state.inputs[np.abs(steps) <= half]
            reach = half / (state.n_points - 1)
        else:
            spread = spread_actions(s_hat, np.ones(d), n, step_decay, spacing)
            # Actions clipped onto an end merge into one there (the stretch ends at the end).
            s_i = np.unique([a.s_hat for a in spread])
            reach = 0.5 * (n - 1) * spacing
        v = _profile_actions(kmp, state.inputs, s_hat, s_i, reach, settings.decay)
    effect = np.einsum("pd,pd->d", np.diagonal(kmp.projector(np.array([s_hat]), s_i)[0],
                                                 axis1=1, axis2=2), v)  # E_a at ŝ per unit v
    # An axis whose spread would not move ŝ (cannot happen with a non-negative profile, but
    # guard it) is left unbent rather than bent the wrong way.
    scale = np.where(effect > 0.0, want / np.where(effect > 0.0, effect, 1.0), 0.0)
    return s_i, v * scale


def _profile_actions(kmp: KMP, inputs: np.ndarray, s_hat: float, s_i: np.ndarray, reach: float,
                     decay: float) -> np.ndarray:
    """Non-negative action magnitudes v_i (P, D) whose decorrelated effect on the directrix
    (eq 5/7, Σ_i P_aa(s*, ŝ_i) v_ia) follows the decay profile exp(−decay |s* − ŝ| / r) at the
    reference inputs s* within ŝ ± r, and fades to zero just beyond it.

    Least squares with v ≥ 0 (scipy's NNLS, per axis) in the stiffness-compensated unknowns
    u_i = v_i P_aa(ŝ_i, ŝ_i), with a small penalty (:data:`PROFILE_SMOOTHING`) on the
    differences of neighbouring u_i: where the projector is wide the plain solve is free to
    alternate large and zero actions, which the projector smooths out but which make a push's
    actions needlessly large. Where the projector is narrow the result is
    u_i ≈ profile(ŝ_i); where it is wide (near an end, where the demonstrations differ) the
    solve accounts for the actions' overlap, so the end of the path moves like its neighbours.
    """
    spacing = 1.0 / (len(inputs) - 1)
    near = np.abs(inputs - s_hat) <= reach + 3.0 * spacing
    s_star = inputs[near]
    target = np.exp(-decay * np.abs(s_star - s_hat) / reach)
    target[np.abs(s_star - s_hat) > reach] = 0.0
    proj = np.diagonal(kmp.projector(s_star, s_i), axis1=2, axis2=3)  # (J, P, D)
    own = np.diagonal(kmp.projector(s_i, s_i)[np.arange(len(s_i)), np.arange(len(s_i))],
                      axis1=1, axis2=2)  # (P, D): P_aa(ŝ_i, ŝ_i)
    own = np.maximum(own, 1e-300)
    diff = PROFILE_SMOOTHING * np.diff(np.eye(len(s_i)), axis=0)
    rhs = np.concatenate([target, np.zeros(len(diff))])
    u = [nnls(np.vstack([proj[:, :, a] / own[:, a], diff]), rhs)[0] for a in range(own.shape[1])]
    return np.stack(u, axis=1) / own


@dataclass
class _Push:
    s_hat: float  # the reference input it bends at (nearest_input)
    s_i: np.ndarray  # inputs of its P actions
    shape: np.ndarray  # ξ̂_i per command-second, (P, D), see stroke_shape
    command: np.ndarray  # c = ∫u⊥dt, command-seconds per axis, object frame
    settings: CorrectionSettings  # in force when the push was made
    response: np.ndarray | None  # decorrelated effect on the directrix per command-second

    def actions(self) -> list[NullSpaceAction]:
        xi = self.shape * self.command
        xi.flags.writeable = False
        return [NullSpaceAction._trusted(float(s), x) for s, x in zip(self.s_i, xi, strict=True)]


class CorrectionSession:
    """One visit to correction mode on one state.

    Args:
        state: The state whose constraint is bent.
        s_hat: Starting modulation input ŝ ∈ [0, 1] (usually where the target is).
        settings: Gains and action spreading. The attribute may be replaced during the session;
            each push keeps the spread it was made with.

    Attributes:
        n_commands: Ticks with a non-zero command.
        n_strokes: Strokes: runs of consecutive ticks with a non-zero command (a slide or a
            push; the stick released in between).
        duration: Time in correction mode, s.
        modulation_time: Time spent modulating: the ticks with a non-zero command (sliding ŝ
            or bending), s. Time with the stick released (looking, thinking) is not counted.
        n_refused: Ticks whose bend was refused because it would fold the directrix.
    """

    def __init__(self, state: SctState, s_hat: float, settings: CorrectionSettings) -> None:
        self.state = state
        self.settings = settings
        self.s_hat = float(np.clip(s_hat, 0.0, 1.0))
        self.n_commands = 0
        self.n_strokes = 0
        self.n_refused = 0
        self.duration = 0.0
        self.modulation_time = 0.0
        self._pressed = False
        self._pushes: list[_Push] = []
        self._p_max = projector_softness(state).max(axis=0)
        self._start = state.constraint
        self._mean = state.constraint.centers.copy()
        learned = state.fitted_kmp.predict_mean(state.inputs)
        self._fold_check = FoldCheck(learned)
        self._folded = self._fold_check.folds(self._mean)  # folds it started with
        self._preview: Constraint | None = state.constraint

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
        # Where the path moves slowly (its start) a few spacings are a millimetre of jitter:
        # widen the chord to FOLD_SCALE_M, the scale a person sees the path's direction at.
        while np.linalg.norm(c[hi] - c[lo]) < FOLD_SCALE_M and (lo > 0 or hi < n - 1):
            lo, hi = max(lo - 1, 0), min(hi + 1, n - 1)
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
            self._pressed = False
            return False
        self.n_commands += 1
        self.modulation_time += dt
        if not self._pressed:
            self.n_strokes += 1
            self._pressed = True
        # u∥ selects ŝ while u⊥ bends at it, at the same time (paper §IV-B).
        u_par, u_perp = self.split(u)
        step = self.settings.s_speed * dt * float(u_par @ self.tangent())
        changed = bool(np.any(u_perp)) and self._bend(dt * u_perp)
        self.s_hat = float(np.clip(self.s_hat + step, 0.0, 1.0))
        return changed

    def _bend(self, command: np.ndarray) -> bool:
        """Add ``command`` (command-seconds) at ŝ unless the bent directrix would fold."""
        last = self._pushes[-1] if self._pushes else None
        # A push at the reference input of the last one merges into it (see nearest_input);
        # merging keeps P·pushes small.
        at = nearest_input(self.state, self.s_hat)
        merge = last is not None and last.s_hat == at and last.settings == self.settings
        if merge and last is not None:  # (merge implies it; said again for the type checker)
            last.command = last.command + command
        else:
            s_i, shape = stroke_shape(self.state, self.s_hat, self.settings, self._p_max)
            response = None
            if self.state.decorrelate:
                # Eq (5) is linear in ξ̂: the push's effect on the directrix per command-second,
                # Σ_i diag P(s*, ŝ_i) ⊙ ξ̂_i, once per push instead of a solve per tick.
                proj = self.state.fitted_kmp.projector(self.state.inputs, s_i)
                response = np.einsum("qpd,pd->qd", np.diagonal(proj, axis1=2, axis2=3), shape)
            last = _Push(at, s_i, shape, command, self.settings, response)
            self._pushes.append(last)
        if last.response is not None:
            mean = self._mean + last.response * command
        else:  # plain eq (3) couples the axes: recompute
            mean = self.state.fitted_kmp.predict_mean(
                self.state.inputs, (*self.state.actions, *self.actions), decorrelate=False
            )
        if np.any(self._fold_check.folds(mean) & ~self._folded):
            if merge:
                last.command = last.command - command
            else:
                self._pushes.pop()
            self.n_refused += 1
            return False
        self._mean = mean
        self._preview = None  # rebuilt when someone looks (the page, a simulated person)
        return True

    # ------------------------------------------------------------------ results
    @property
    def actions(self) -> tuple[NullSpaceAction, ...]:
        """The null-space actions of this session (P per push)."""
        return tuple(a for push in self._pushes for a in push.actions())

    @property
    def preview(self) -> Constraint:
        """The bent constraint (object frame): the committed corrections plus this session's."""
        if self._preview is None:
            self._preview = self.state.rebuild(extra=self.actions)
        return self._preview

    @property
    def mean(self) -> np.ndarray:
        """The bent directrix (object frame), (N, D), without building the cylinder (equal to
        the preview's centers up to the round-off of a different solve, < 1e-7 of the bend)."""
        return self._mean

    @property
    def length(self) -> float:
        """Length of the bent directrix polyline, m."""
        return float(np.linalg.norm(np.diff(self._mean, axis=0), axis=1).sum())

    def point(self) -> np.ndarray:
        """μ(ŝ) on the bent directrix, object frame (where the red sphere is drawn)."""
        c = self._mean
        x = self.s_hat * (len(c) - 1)
        j = min(int(x), len(c) - 2)
        w = x - j
        return (1.0 - w) * c[j] + w * c[j + 1]


def deformation_pct(state: SctState, constraint: Constraint | None = None) -> float:
    """Deformed directrix length / original length − 1, in percent (paper Table I)."""
    original = state.original_length
    c = state.constraint if constraint is None else constraint
    return 100.0 * (c.length / original - 1.0)
