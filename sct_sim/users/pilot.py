"""A simulated pilot: a person with a 3D joystick who wants to pick the object
(docs/design.md §5.3).

The pilot sees only what a person at the wheelchair sees: where the object stands and where the
gripper is (its position and the direction it points), and it knows where on the object to grab
(the scenario's nominal grasp height). It knows nothing of the Shared Control Template or its
constraint, so the same pilot drives the SCT runtime and the unconstrained baseline.

Its plan is what a careful person does:

1. *approach*: rise until the gripper is above the surface the object stands on, then head for a
   pre-grasp point ``standoff`` in front of the grasp point (along the gripper's horizontal
   pointing direction), at grasp height; go on once there, once the gripper is as close to the
   grasp point as the pre-grasp point is (a person does not back away from the object to reach
   a waypoint they only meant as a way in), or once the gripper goes no further;
2. *in*: move in to the grasp point; press the trigger once the gripper is judged around the
   object (within ``trigger_tol`` of the grasp point, or within ``settle_tol`` and going no
   further: a person cannot tell a constraint from the end of their own motion), or once the
   page says the gripper is at the grasp pose (:attr:`Observation.at_end`) and it is within
   ``notice_tol`` of where the person thinks the grasp point is;
3. *closing*: wait ``close_wait_s`` for the gripper to close;
4. *lift*: push up.

"Going no further" means the gripper moved less than ``settle_move`` in the last ``settle_s``.

Each decision is a proportional command ``(goal − tcp) / gain_distance`` (full deflection far
away, easing off near the goal), to which the person's imperfections are applied in order:
a constant bias, Gaussian noise, then the person's input profile (:func:`PilotParams.profile`,
the same code a real device's command goes through, :mod:`sct_sim.devices.profile`):
saturation (``|u_j| ≤ saturation``), and for EMG-like interfaces quantization to {−1, 0, 1}
per axis (``|u_j| < deadband`` gives 0). The person
also misjudges where the object is by a constant offset per trial (``perception_std`` per axis;
depth from a seat is never exact). Decisions are taken at ``rate_hz`` and held in between
(zero-order hold), and each takes effect only ``delay_s`` after the observation it was based
on (reaction delay). The trigger is a button press: an event delivered once, on the first
control tick its decision takes effect.

All randomness comes from one :class:`numpy.random.Generator` seeded in :meth:`Pilot.reset`,
so a pilot is deterministic given its seed.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from sct_sim.devices.profile import QUANTIZE_THRESHOLD, Profile, apply_profile
from sct_sim.errors import InvalidInputError, unknown_name

#: Float slack when comparing times that are sums of control periods.
_EPS = 1e-9
_POSITIVE = ("rate_hz", "gain_distance", "waypoint_tol", "trigger_tol", "clearance",
             "settle_tol", "notice_tol", "settle_s", "settle_move")  # fmt: skip


@dataclass(frozen=True)
class PilotParams:
    """How a simulated person commands the joystick.

    Attributes:
        rate_hz: Command updates per second; the command is held in between.
        delay_s: Reaction delay between an observation and the command based on it, s.
        noise_std: Standard deviation of the Gaussian noise added per axis and decision.
        bias: Norm of a constant offset of every command (a drift of the hand); its direction
            is drawn per seed.
        saturation: Largest deflection the person reaches on each axis, in (0, 1].
        quantize: Commands are reduced to {−1, 0, 1} per axis (EMG-like interfaces).
        deadband: With ``quantize``, components below this magnitude give 0.
        perception_std: Standard deviation per axis of the person's constant misjudgement of
            the object's position, m.
        gain_distance: Distance to the goal below which the person eases off full deflection, m.
        standoff: Distance of the pre-grasp point in front of the grasp point, m.
        waypoint_tol: The pre-grasp point counts as reached within this distance, m.
        trigger_tol: The gripper is judged around the object within this distance of the
            grasp point, m.
        settle_tol: ... or within this distance if the gripper goes no further, m.
        notice_tol: ... or within this distance if the page says the gripper is at the grasp
            pose: the person trusts the notice unless the gripper is plainly elsewhere, m.
        settle_s: Time without motion after which the gripper "goes no further", s.
        settle_move: Motion below which the gripper counts as not moving, m.
        clearance: Height above the object's base the gripper must reach before the person
            moves it horizontally at full speed, m.
        close_wait_s: Time the person waits after the trigger before pushing up, s.
        lift_command: Up command while lifting.
    """

    rate_hz: float = 10.0
    delay_s: float = 0.2
    noise_std: float = 0.05
    bias: float = 0.0
    saturation: float = 1.0
    quantize: bool = False
    deadband: float = QUANTIZE_THRESHOLD
    perception_std: float = 0.0
    gain_distance: float = 0.04
    standoff: float = 0.10
    waypoint_tol: float = 0.02
    trigger_tol: float = 0.01
    settle_tol: float = 0.03
    notice_tol: float = 0.05
    settle_s: float = 0.5
    settle_move: float = 0.003
    clearance: float = 0.03
    close_wait_s: float = 0.6
    lift_command: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name in ("quantize", "saturation", "lift_command"):
                continue
            value = getattr(self, f.name)
            positive = f.name in _POSITIVE
            if not (np.isfinite(value) and (value > 0 if positive else value >= 0)):
                raise InvalidInputError(
                    f"pilot {f.name} must be a finite number {'>' if positive else '>='} 0, "
                    f"got {value!r}"
                )
        if not 0 < self.saturation <= 1:
            raise InvalidInputError(f"pilot saturation must be in (0, 1], got {self.saturation!r}")
        if self.quantize and self.deadband > self.saturation:
            raise InvalidInputError(
                f"pilot deadband {self.deadband!r} is above its saturation {self.saturation!r}: "
                "every quantized command would be zero"
            )
        if not -1 <= self.lift_command <= 1:
            raise InvalidInputError(
                f"pilot lift_command must be in [-1, 1], got {self.lift_command!r}"
            )

    def profile(self) -> Profile:
        """The person's interface as an input profile: no dead zone, linear, their saturation
        and (EMG-like) quantization."""
        return Profile(name="pilot", dead_zone=0.0, saturation=self.saturation,
                       quantize=self.quantize, quantize_threshold=self.deadband)


#: Named users. ``expert``: quick, precise, steady. ``novice``: slower to react, noisy, with a
#: drift, a weaker push, eases off early and judges positions less precisely. ``low-bandwidth``:
#: an EMG-like interface — three commands per axis (−1, 0, +1) updated twice a second, late.
PRESETS: dict[str, PilotParams] = {
    "expert": PilotParams(
        rate_hz=10.0,
        delay_s=0.15,
        noise_std=0.05,
        bias=0.02,
        perception_std=0.005,
        trigger_tol=0.010,
    ),
    "novice": PilotParams(
        rate_hz=10.0,
        delay_s=0.35,
        noise_std=0.25,
        bias=0.10,
        saturation=0.9,
        perception_std=0.012,
        gain_distance=0.06,
        trigger_tol=0.015,
        waypoint_tol=0.025,
    ),
    "low-bandwidth": PilotParams(
        rate_hz=2.0,
        delay_s=0.30,
        noise_std=0.10,
        bias=0.05,
        quantize=True,
        deadband=0.5,
        perception_std=0.010,
        gain_distance=0.05,
        trigger_tol=0.02,
        waypoint_tol=0.03,
    ),
}


def get_preset(name: str) -> PilotParams:
    """Look a pilot preset up by name.

    Raises:
        InvalidInputError: Unknown name; the message lists the valid ones.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise unknown_name("user preset", name, PRESETS) from None


@dataclass(frozen=True)
class Observation:
    """What the person sees at one instant.

    Attributes:
        time: Simulation time, s.
        object_pos: Centre of the object's base (3,), world frame.
        tcp_pos: Gripper (TCP) position (3,), world frame.
        tcp_quat: Gripper orientation (w, x, y, z); its z axis is the pointing direction.
        at_end: The page's notice that the gripper has reached the end of its constraint
            ("at the grasp pose: press Grasp", :attr:`~sct_sim.sct.runtime.Runtime.at_end`);
            never shown without an SCT.
    """

    time: float
    object_pos: np.ndarray
    tcp_pos: np.ndarray
    tcp_quat: np.ndarray
    at_end: bool = False


def observe(sim: Any, at_end: bool = False) -> Observation:
    """The person's view of a simulation: object pose and gripper pose, and whether the page
    says the gripper is at the end of its constraint (``at_end``, from the runtime)."""
    tcp_pos, tcp_quat = sim.tcp_pose()
    return Observation(sim.time, sim.object_pose()[0], tcp_pos, tcp_quat, bool(at_end))


def _pointing_direction(quat: np.ndarray) -> np.ndarray:
    """Horizontal unit vector of the gripper's z axis (world +x if the gripper points down)."""
    w, x, y, z = quat
    # Third column of the rotation matrix, its x and y components.
    d = np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 0.0])
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-6 else np.array([1.0, 0.0, 0.0])


class Pilot:
    """A simulated person driving the pick with a 3D joystick and a trigger button.

    Call :meth:`reset` at the start of a trial, then once per control tick with the current
    :class:`Observation`; the call returns the joystick command and whether the button is
    pressed on that tick.

    Args:
        grasp_height: Height above the object's base where the person wants to grab, m.
        params: The person's characteristics (see :data:`PRESETS`).
        seed: Seed of the first :meth:`reset`.

    Attributes:
        phase: ``"approach"``, ``"in"``, ``"closing"`` or ``"lift"``.
        trigger_time: Observation time of the decision to press the trigger (None before).
    """

    PHASES: tuple[str, ...] = ("approach", "in", "closing", "lift")

    def __init__(
        self, grasp_height: float, params: PilotParams | None = None, seed: int | Sequence[int] = 0
    ) -> None:
        if not np.isfinite(grasp_height):
            raise InvalidInputError(f"grasp_height must be finite, got {grasp_height!r}")
        self.grasp_height = float(grasp_height)
        self.params = params if params is not None else PilotParams()
        self.profile = self.params.profile()
        self.reset(seed)

    @classmethod
    def from_preset(cls, name: str, grasp_height: float, seed: int = 0, **overrides) -> Pilot:
        """A pilot with a named preset's parameters, optionally with some of them changed."""
        return cls(grasp_height, replace(get_preset(name), **overrides), seed)

    def reset(self, seed: int | Sequence[int]) -> None:
        """Forget everything and start a new trial; the same seed gives the same behaviour.

        Args:
            seed: Anything :func:`numpy.random.default_rng` takes (an int or ints).
        """
        self.rng = np.random.default_rng(seed)
        direction = self.rng.normal(size=3)
        self.bias_vector = self.params.bias * direction / np.linalg.norm(direction)
        self.perception_offset = self.params.perception_std * self.rng.normal(size=3)
        self.phase = "approach"
        self.trigger_time: float | None = None
        self._next_decision = -np.inf
        self._pending: deque[tuple[float, np.ndarray, bool, bool]] = deque()
        self._command = np.zeros(3)
        self._recent: deque[tuple[float, np.ndarray]] = deque()
        #: Set by a decision that presses a second button (a mode switch), delivered like
        #: the trigger: once, after the reaction delay, as :attr:`switch_pressed`.
        self._switch_decided = False
        self.switch_pressed = False

    # ------------------------------------------------------------------ the person
    def __call__(self, obs: Observation) -> tuple[np.ndarray, bool]:
        """The joystick command (3,) in [−1, 1] and the button state for this tick."""
        p = self.params
        t = float(obs.time)
        if t >= self._next_decision - _EPS:
            self._switch_decided = False
            u, press = self._decide(obs)
            self._pending.append((t + p.delay_s, u, press, self._switch_decided))
            period = 1.0 / p.rate_hz
            if not np.isfinite(self._next_decision):
                self._next_decision = t
            while self._next_decision <= t + _EPS:
                self._next_decision += period
        pressed = self.switch_pressed = False
        while self._pending and self._pending[0][0] <= t + _EPS:
            _, self._command, press, switch = self._pending.popleft()
            pressed = pressed or press
            self.switch_pressed = self.switch_pressed or switch
        return self._command.copy(), pressed

    def _decide(self, obs: Observation) -> tuple[np.ndarray, bool]:
        """One decision from one observation: the command and whether to press the trigger."""
        p = self.params
        t = float(obs.time)
        tcp = np.asarray(obs.tcp_pos, dtype=float)
        base = np.asarray(obs.object_pos, dtype=float) + self.perception_offset
        grasp = base + np.array([0.0, 0.0, self.grasp_height])
        pregrasp = grasp - p.standoff * _pointing_direction(np.asarray(obs.tcp_quat, dtype=float))
        stalled = self._stalled(t, tcp)
        if self.phase == "approach" and (
            np.linalg.norm(pregrasp - tcp) < p.waypoint_tol
            or np.linalg.norm(grasp - tcp) < p.standoff
            or stalled
        ):
            # Reached the pre-grasp point, or already as close to the object, or the gripper
            # goes no further that way: go in.
            self._enter("in")
        elif self.phase == "in":
            dist = np.linalg.norm(grasp - tcp)
            # Around the object, or close and the gripper goes no further ("I am there"; the
            # person cannot tell a constraint from the end of their own motion), or the page
            # says it is at the grasp pose. Where the demonstrations agree the tube is
            # millimetres wide at its end, so the gripper cannot go where a misjudged object
            # would put it, and a noisy hand keeps it from ever standing still.
            if (dist < p.trigger_tol or (stalled and dist < p.settle_tol)
                    or (obs.at_end and dist < p.notice_tol)):
                self._enter("closing")
                self.trigger_time = t
                return np.zeros(3), True
        elif self.phase == "closing":
            if self.trigger_time is not None and t - self.trigger_time < p.close_wait_s - _EPS:
                return np.zeros(3), False
            self._enter("lift")
        if self.phase == "lift":
            raw = np.array([0.0, 0.0, p.lift_command])
        else:
            goal = pregrasp if self.phase == "approach" else grasp
            raw = (goal - tcp) / p.gain_distance
            # Below the surface the object stands on, moving toward it would hit that surface's
            # edge: a person rises first and goes forward as the gripper clears it.
            raw[:2] *= np.clip((tcp[2] - base[2]) / p.clearance, 0.0, 1.0)
        return self._imperfect(raw), False

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self._recent.clear()

    def _stalled(self, t: float, tcp: np.ndarray) -> bool:
        """The gripper has moved less than ``settle_move`` over the last ``settle_s`` of the
        current phase."""
        p = self.params
        self._recent.append((t, tcp))
        while len(self._recent) > 1 and self._recent[1][0] <= t - p.settle_s + _EPS:
            self._recent.popleft()
        t0, tcp0 = self._recent[0]
        return bool(t - t0 >= p.settle_s - _EPS and np.linalg.norm(tcp - tcp0) < p.settle_move)

    def _imperfect(self, raw: np.ndarray) -> np.ndarray:
        """Bias and noise on an intended command, then the person's profile (saturation and
        EMG-like quantization)."""
        u = raw + self.bias_vector + self.params.noise_std * self.rng.normal(size=3)
        return apply_profile(self.profile, u)[0]
