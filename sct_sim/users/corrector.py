"""A simulated corrector: a person who adapts the SCT in correction mode (paper §V-B, §V-D).

Like a person looking at the page, the corrector sees the table (its top height and near edge,
read from the simulation), the object (where it stands, read from the simulation) and the live
bent constraint (the directrix line drawn inside the tube); it knows where it wants to grab the
object (the scenario's grasp height). Nothing depends on a scenario's name, so it works at any
placement. It spots two kinds of problem:

* *table*: the path rises through or under the table instead of in front of its near edge
  (by ``back_margin``), or runs over the table lower than ``clearance`` above its top. The fix is
  the smaller of two: lift that part clear of the top (+z), or, where the path rises (the
  person remembers which part rises), move the rise back toward the user (−x);
* *grasp*: the path does not come up to the grasp height (the gripper would close on the
  thermos' foot). The person wants the last ``grasp_level`` metres (horizontally) before the
  grasp at grasp height, within ``grasp_tol``, and the stretch before them rising to it no
  steeper than ``ramp_slope`` (a pilot pushing toward the object climbs a ramp; a step
  stops them). Every point below that profile is a problem; the fix is a push up.

It works the joystick in *strokes*, as a person does (paper Fig. 4): a stroke holds one
deflection for at least :data:`MIN_STROKE_S`, at most :data:`MAX_STROKES_PER_S` strokes start per
second, and between strokes the stick is released for the person's ``reaction_s`` while they look
at the result. A stroke either slides the red sphere (ŝ) to the worst problem or, once there,
pushes across the path (the fix direction without its part along the path, which would only
slide the sphere) for as long as the person judges the problem needs: the amount seen
divided by the speed at which their pushes have moved the path so far (first guess: the gain),
a little short of it (``aim``).
Durations are whole multiples of the person's timing resolution ``1/rate_hz``; deflections
carry ``noise_std`` Gaussian noise per axis (drawn per stroke: a hand holds its error), and
EMG-like interfaces (``quantize``) give only {−1, 0, 1} per axis. The person leaves when no
problem is left.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from tqdm import tqdm

from sct_sim.constraints import Constraint
from sct_sim.devices.profile import Profile, apply_profile
from sct_sim.errors import InvalidInputError
from sct_sim.sct.correction import CorrectionSession, CorrectionSettings
from sct_sim.sct.interfaces import SimulationView
from sct_sim.users.corrector_presets import CorrectorParams

if TYPE_CHECKING:
    from sct_sim.sim import Simulation
    from sct_sim.users.registry import SimulatedCorrector

_EPS = 1e-9
#: Correction-mode settings the simulated corrector uses: 0.1 m per command-second at the
#: softest place, the default spread (ŝ ± 2l) and stiffness compensation.
CORRECTION_SETTINGS = CorrectionSettings(gain=0.1)
#: Shortest stroke a person makes, s.
MIN_STROKE_S = 0.3
#: Most strokes a person starts per second.
MAX_STROKES_PER_S = 2.0
#: Half-width, in directrix points, of the chord by which the person judges where the path
#: rises (steeper than it runs forward). Wider than the correction mode's tangent window
#: (:data:`sct_sim.sct.correction.TANGENT_WINDOW`, 3): it is a glance at the shape, which must
#: not flip at a small wiggle where the rise bends into the level run.
RISE_CHORD_POINTS = 5
#: Where the path runs level over the table, it counts as over the table from this far in
#: front of the near edge, m: the tube around the mean line is about this wide there.
LEVEL_EDGE_MARGIN_M = 0.02


class CorrectableRuntime(Protocol):
    """What the corrector needs of a runtime (:class:`sct_sim.sct.Runtime` has it): the
    correction mode's entry and exit, its session, the live constraint and the clock."""

    sim: SimulationView
    correction: CorrectionSession | None
    constraint: Constraint | None
    frame_origin: np.ndarray

    @property
    def deformation_pct(self) -> float: ...

    def enter_correction(self) -> None: ...

    def leave_correction(self, commit: bool = True) -> dict[str, Any] | None: ...

    def tick(self, u: Any, trigger: bool = False) -> None: ...


@dataclass(frozen=True)
class TableView:
    """What the person sees of the table: its top slab (heights of its top and underside) and
    where its near edge is."""

    top_z: float
    bottom_z: float
    near_edge_x: float

    @classmethod
    def from_sim(cls, sim: Simulation) -> TableView:
        """Read the table top box (geom ``table_top``) of a simulation's model."""
        model = sim.model
        geom = model.geom("table_top")
        pos, size = np.asarray(geom.pos), np.asarray(geom.size)
        return cls(
            top_z=float(pos[2] + size[2]),
            bottom_z=float(pos[2] - size[2]),
            near_edge_x=float(pos[0] - size[0]),
        )


@dataclass(frozen=True)
class Problem:
    """The worst problem the person sees: where (s), how much (m), and the fix direction."""

    kind: str
    s: float
    amount: float
    direction: np.ndarray


class Corrector:
    """A person correcting an SCT state through the runtime's correction mode.

    Args:
        table: The table as the person sees it.
        object_pos: The object's base position (world).
        grasp_height: Where the person wants to grab, above the object's base, m.
        params: Skill parameters (see :data:`~sct_sim.users.corrector_presets.CORRECTOR_PRESETS`).
        seed: Seed of the noise.

    Attributes:
        done: True once the person looked and saw no problem left.
    """

    def __init__(
        self,
        table: TableView,
        object_pos: np.ndarray,
        grasp_height: float,
        params: CorrectorParams | None = None,
        seed: int = 0,
    ) -> None:
        self.table = table
        self.object_pos = np.asarray(object_pos, dtype=float)
        self.grasp_height = float(grasp_height)
        self.params = params or CorrectorParams()
        #: The interface: linear, and EMG-like steps with ``quantize`` (:mod:`sct_sim.devices`).
        self.profile = Profile(name="corrector", dead_zone=0.0, quantize=self.params.quantize)
        self.rng = np.random.default_rng(seed)
        self.done = False
        self._held = np.zeros(3)
        self._stroke_end = -np.inf
        self._next_start = -np.inf
        self._push: tuple[Problem, float, float] | None = None  # problem, amount, duration
        self._speed: float | None = None  # m per push-second seen so far
        self._rises = np.zeros(0, dtype=bool)  # see remember()

    # ------------------------------------------------------------------ seeing
    def remember(self, centers: np.ndarray) -> None:
        """Note which parts of the path rise before any bending (see problems)."""
        n = len(centers)
        idx = np.arange(n)
        k = RISE_CHORD_POINTS
        chord = centers[np.minimum(idx + k, n - 1)] - centers[np.maximum(idx - k, 0)]
        self._rises = np.abs(chord[:, 2]) > np.abs(chord[:, 0])

    def problems(self, centers: np.ndarray) -> list[Problem]:
        """Every section of the directrix ``centers`` (world, (N, 3)) with a problem."""
        out = []
        p = self.params
        if len(self._rises) != len(centers):
            self.remember(centers)
        c = centers
        inputs = np.linspace(0.0, 1.0, len(c))
        # The person watches the path (the mean line): where it rises it must do so in front
        # of the edge, by ``back_margin`` (the tube's width); where it runs over the table it
        # must stay ``clearance`` above the top.
        low = c[:, 2] < self.table.top_z + p.clearance
        edge = self.table.near_edge_x - np.where(self._rises, p.back_margin, LEVEL_EDGE_MARGIN_M)
        bad = low & (c[:, 0] > edge)
        back, up = np.array([-1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
        for i in np.flatnonzero(bad):
            # The smaller of the two fixes: lift this part clear of the top, or (where the
            # path rises) move the rise back in front of the edge.
            lift = self.table.top_z + p.clearance - c[i, 2]
            if self._rises[i] and c[i, 0] - edge[i] < lift:
                out.append(Problem("table", float(inputs[i]), float(c[i, 0] - edge[i]), back))
            else:
                out.append(Problem("table", float(inputs[i]), float(lift), up))
        # Where the gripper will close is where the path ends: its height there should be the
        # grasp height, reached grasp_level before it and climbed to no steeper than ramp_slope.
        ahead = np.linalg.norm(c[:, :2] - c[-1, :2], axis=1)
        want = (self.object_pos[2] + self.grasp_height - p.grasp_tol
                - p.ramp_slope * np.maximum(ahead - p.grasp_level, 0.0))
        for i in np.flatnonzero(c[:, 2] < want):
            out.append(Problem("grasp", float(inputs[i]), float(want[i] - c[i, 2]), up))
        return out

    def worst_problem(self, centers: np.ndarray) -> Problem | None:
        """The largest problem in view (ties: the first along the path), None if none."""
        found = self.problems(centers)
        return max(found, key=lambda pr: (pr.amount, -pr.s)) if found else None

    # ------------------------------------------------------------------ acting
    def satisfied(self, runtime: CorrectableRuntime) -> bool:
        """No problem left in the live constraint."""
        return self.worst_problem(_directrix(runtime)) is None

    def command(self, runtime: CorrectableRuntime) -> np.ndarray:
        """The joystick command for this tick: a held stroke, or the stick released."""
        _session(runtime)
        now = runtime.sim.time
        if now + _EPS < self._stroke_end:
            return self._held
        if np.any(self._held):  # a stroke just ended: release the stick and look
            self._held = np.zeros(3)
            self._next_start = max(self._next_start, now + self.params.reaction_s)
            return self._held
        if now + _EPS < self._next_start:
            return self._held
        u, duration = self._decide(runtime)
        if duration > 0:
            self._held = u
            self._stroke_end = now + duration
            self._next_start = now + max(1.0 / MAX_STROKES_PER_S, duration)
        return self._held

    def _quantum(self, seconds: float) -> float:
        """A stroke duration as the person can time it: ≥ MIN_STROKE_S, in 1/rate_hz steps."""
        q = 1.0 / self.params.rate_hz
        steps = max(round(seconds / q), int(np.ceil(MIN_STROKE_S / q - _EPS)))
        return min(steps * q, max(self.params.max_stroke_s, MIN_STROKE_S))

    def _decide(self, runtime: CorrectableRuntime) -> tuple[np.ndarray, float]:
        """The next stroke (deflection, duration), or (0, 0) if none is needed."""
        p = self.params
        session = _session(runtime)
        centers = _directrix(runtime)
        goal = self.worst_problem(centers)
        if self._push is not None:  # learn how fast a push moved the path
            last, amount, duration = self._push
            now_amount = max(
                (pr.amount for pr in self.problems(centers)
                 if pr.kind == last.kind and abs(pr.s - last.s) < 1e-6), default=0.0
            )
            moved = amount - now_amount
            if moved > 0:
                speed = moved / duration
                self._speed = speed if self._speed is None else 0.5 * (self._speed + speed)
            self._push = None
        if goal is None:
            self.done = True
            return np.zeros(3), 0.0
        settings = session.settings
        ds = goal.s - session.s_hat
        tangent = session.tangent()
        if p.quantize:
            # Full steps only: slide with the one axis closest to the path (a diagonal step
            # would move the sphere faster than a person's timing can stop it).
            k = int(np.argmax(np.abs(tangent)))
            along = np.zeros(3)
            along[k] = np.sign(tangent[k])
        else:
            along = tangent
        s_rate = settings.s_speed * float(along @ tangent)  # ŝ per second at full deflection
        # Finer than one stroke of the person's timing can place the sphere, they do not aim.
        s_tol = max(p.s_tol, 0.5 * s_rate * self._quantum(0.0))
        if abs(ds) > s_tol:
            # Slide: full deflection for long ways, a partial one for short ones (so that the
            # shortest stroke does not overshoot), unless the interface has only full steps.
            duration = self._quantum(abs(ds) / s_rate)
            level = 1.0 if p.quantize else min(1.0, abs(ds) / (s_rate * duration))
            u = np.sign(ds) * level * along
        else:
            # Push across the path toward the fix: the part of a push along the path would
            # slide the sphere instead (and, by the nullify rule, win over the bend).
            across = goal.direction - float(goal.direction @ tangent) * tangent
            across /= max(float(np.linalg.norm(across)), _EPS)
            speed = self._speed or settings.gain * p.push * float(across @ goal.direction)
            duration = self._quantum(p.aim * goal.amount / max(speed, _EPS))
            u = p.push * across
            self._push = (goal, goal.amount, duration)
        u = u + self.rng.normal(0.0, p.noise_std, 3)
        return apply_profile(self.profile, u)[0], duration


def _session(runtime: CorrectableRuntime) -> CorrectionSession:
    """The open correction session; the corrector works only in correction mode."""
    if runtime.correction is None:
        raise InvalidInputError("the corrector needs the runtime in correction mode")
    return runtime.correction


def _directrix(runtime: CorrectableRuntime) -> np.ndarray:
    """The live directrix as drawn on the page (world frame), without building the tube."""
    if runtime.correction is None:
        if runtime.constraint is None:
            raise InvalidInputError("the corrector needs a state with a learned constraint")
        return runtime.constraint.centers
    return runtime.correction.mean + runtime.frame_origin


def run_correction(
    runtime: CorrectableRuntime,
    corrector: SimulatedCorrector,
    max_time_s: float = 300.0,
    progress: bool = False,
) -> dict[str, Any]:
    """Enter correction mode, let the corrector work until satisfied (or out of time), commit.

    With ``progress`` a bar (on stderr) shows the simulated seconds spent and the strokes so far.

    Returns:
        ``{"satisfied", "modulation_time_s", "mode_time_s", "n_commands", "n_strokes",
        "n_refused", "n_actions", "deformation_pct"}`` (see :class:`Runtime.leave_correction`).
    """
    runtime.enter_correction()
    start = runtime.sim.time
    satisfied = corrector.satisfied(runtime)
    bar = tqdm(total=round(max_time_s), unit="sim s", disable=not progress,
               desc="correcting", leave=False)
    while not satisfied and runtime.sim.time - start < max_time_s:
        runtime.tick(corrector.command(runtime))
        satisfied = corrector.done
        if progress and (elapsed := int(runtime.sim.time - start)) > bar.n:
            bar.set_postfix(strokes=_session(runtime).n_strokes, refresh=False)
            bar.update(elapsed - bar.n)
    bar.close()
    session = _session(runtime)
    record = runtime.leave_correction(commit=True) or {
        "modulation_time_s": session.modulation_time,
        "mode_time_s": session.duration,
        "n_commands": session.n_commands,
        "n_strokes": session.n_strokes,
        "n_refused": session.n_refused,
        "n_actions": 0,
        "deformation_pct": runtime.deformation_pct,
    }
    return {"satisfied": satisfied, **{k: v for k, v in record.items() if k != "state"}}
