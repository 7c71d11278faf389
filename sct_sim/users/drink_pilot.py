"""A simulated person who drinks: reach, grasp, lift, carry the cup to their mouth, tilt it,
take a sip, bring it back (docs/design.md §5.4).

The person is the pick's :class:`~sct_sim.users.pilot.Pilot` (same rates, reaction delay,
noise, drift, saturation, quantization and misjudgement, same approach and grasp) who goes on
after the grasp. They know where their own mouth is (to within ``mouth_std``), see the cup's
rim and feel its tilt, and read the page's status line (:attr:`DrinkObservation.state`), which
names the SCT's state and so tells them when the stick tilts the cup.

With the SCT the person follows the page's arrow to the grasp and presses *Grasp* when the page
says the gripper is there (the pick's rule), then pushes up (*lift*), then along the arrow
(*carry*: the way to the mouth the arm can go, which curves out in front of the person), pulls
the stick back to tip the cup once the page says *tilt* (the hand-coded state's mapping:
``tilt_command``), holds it for ``sip_s``, pushes it back upright, then along the arrow away
from the face and presses *Next* once the page says the path ends
(:attr:`DrinkObservation.at_end`).

Without an SCT (``mode_switching=True``) they drive the usual assistive-arm interface
(:class:`~sct_sim.sct.DirectTeleop` with its mode button): the stick translates the gripper or,
after a press of the mode button, rotates it about its own centre. Every switch costs the
person ``switch_s`` (finding the button, pressing it, checking the mode took): the stick is
released meanwhile. To drink they go the way they have learned their arm can go
(``route``): to each stop in translation, switch, turn the cup toward its final yaw there,
switch; then bring the rim to the mouth, switch, tip it (the cup turns about the gripper, so
the rim moves and they bring it back in translation, two more switches), sip, tip it back,
switch, and move it away to the last stop.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.sim.scripted_drink import MOUTH_YAW_DEG
from sct_sim.users.pilot import Observation, Pilot, PilotParams, get_preset

_EPS = 1e-9


@dataclass(frozen=True)
class DrinkObservation(Observation):
    """What the drinking person sees at one instant, besides the pick's view.

    Attributes:
        object_quat: The cup's orientation (w, x, y, z).
        mouth_pos: Where the mouth is (3,).
        rim_pos: The point of the cup's rim nearest the mouth (3,).
        tilt_deg: The cup's tilt from upright, degrees.
        state: The SCT state the page names, None without an SCT.
        arrow: The page's arrow: the way the constraint goes on from the target (unit), None
            where it ends or without an SCT.
    """

    object_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    mouth_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rim_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tilt_deg: float = 0.0
    state: str | None = None
    arrow: np.ndarray | None = None


def observe_drink(sim, at_end: bool = False, state: str | None = None,
                  arrow: np.ndarray | None = None) -> DrinkObservation:
    """The drinking person's view of a simulation with a ``mouth`` site, and of the page
    (``at_end``, ``state`` and ``arrow`` from the runtime)."""
    tcp_pos, tcp_quat = sim.tcp_pose()
    obj_pos, obj_quat = sim.object_pose()
    mouth = sim.site_pos("mouth")
    return DrinkObservation(sim.time, obj_pos, tcp_pos, tcp_quat, bool(at_end), obj_quat,
                            mouth, sim.rim_point(mouth), sim.tilt_deg(), state, arrow)


@dataclass(frozen=True)
class DrinkParams:
    """What the drinking person does after the grasp.

    Attributes:
        lift: Height to lift the cup before carrying it, m.
        mouth_std: Standard deviation per axis of the person's misjudgement of their mouth, m.
        at_mouth_tol: The rim counts as at the mouth within this (what the person aims at), m.
        tilt_goal_deg: Tilt the person tips the cup to, degrees.
        sip_s: Time the person holds the tilt, s.
        upright_tol_deg: The cup counts as upright again below this, degrees.
        return_tol: The return goal counts as reached within this, m.
        tilt_command: The stick deflection that tips the cup in the SCT's tilt state.
        switch_s: Time one mode switch costs (without an SCT), s.
        tilt_step_deg: Without an SCT, the person tips the cup this much at a time, re-aiming
            the rim between steps, degrees.
        step_tol_deg: A tilt step counts as done within this of its angle, degrees.
        lip_gap: Where the person brings the rim: this far in front of the lips, m.
        route: Without an SCT, the stops on the way to the mouth, each (TCP offset from the
            mouth, m; the gripper's yaw to turn to there, degrees counter-clockwise from +x,
            unwrapped): the person has learned which way their arm can go (the demonstrations'
            via points, :mod:`sct_sim.sim.scripted_drink`), and turns the cup at each stop;
            the last one is also where they bring it back to.
        angle_gain_rad: Orientation error below which the person eases off full rotation, rad.
        angle_tol_rad: The cup's orientation counts as presented within this, rad.
    """

    lift: float = 0.07
    mouth_std: float = 0.004
    at_mouth_tol: float = 0.015
    tilt_goal_deg: float = 38.0
    sip_s: float = 1.5
    upright_tol_deg: float = 3.0
    return_tol: float = 0.03
    tilt_command: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    switch_s: float = 0.8
    tilt_step_deg: float = 12.0
    step_tol_deg: float = 2.0
    lip_gap: float = 0.008
    route: tuple[tuple[tuple[float, float, float], float], ...] = (
        ((0.755, -0.38, 0.085), 52.0),  # up at the person's front right
        ((0.50, 0.13, -0.03), 140.0),  # in front of the face
        ((0.18, 0.0, -0.045), 180.0 + MOUTH_YAW_DEG),  # close in front of the mouth
    )
    angle_gain_rad: float = 0.3
    angle_tol_rad: float = 0.08

    def __post_init__(self) -> None:
        for name in ("lift", "mouth_std", "at_mouth_tol", "tilt_goal_deg", "sip_s",
                     "upright_tol_deg", "return_tol", "switch_s", "angle_gain_rad",
                     "tilt_step_deg", "step_tol_deg", "lip_gap",
                     "angle_tol_rad"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InvalidInputError(f"drink {name} must be a finite number >= 0, got {v!r}")


#: How long a mode switch takes each preset, s: an expert knows the button, a novice looks
#: for it and checks the mode, an EMG user needs a dedicated co-contraction (about 1.5 s).
DRINK_PRESETS: dict[str, DrinkParams] = {
    "expert": DrinkParams(switch_s=0.7),
    "novice": DrinkParams(switch_s=1.2, mouth_std=0.006, at_mouth_tol=0.02),
    "low-bandwidth": DrinkParams(switch_s=1.5, at_mouth_tol=0.02),
}


class DrinkPilot(Pilot):
    """A simulated person who drinks (module docstring).

    Args:
        grasp_height: Height above the cup's base where the person grabs it, m.
        params: The person's joystick characteristics (:data:`~sct_sim.users.PRESETS`).
        drink: What they do after the grasp (:data:`DRINK_PRESETS`).
        mode_switching: Drive the baseline's translation / rotation modes.
        seed: Seed of the first :meth:`reset`.

    Attributes:
        phase: The pick's phases, then ``lift``, ``carry``, ``tilt``, ``sip``, ``untilt``,
            ``return`` and ``done``; without an SCT also ``turn`` (presenting the cup).
        mode: The baseline's stick mode as the person believes it, ``"translation"`` or
            ``"rotation"``.
    """

    PHASES = ("approach", "in", "closing", "lift", "carry", "turn", "tilt", "sip", "untilt",
              "return", "done")

    def __init__(
        self,
        grasp_height: float,
        params: PilotParams | None = None,
        drink: DrinkParams | None = None,
        mode_switching: bool = False,
        seed: int | Sequence[int] = 0,
    ) -> None:
        self.drink = drink if drink is not None else DrinkParams()
        self.mode_switching = bool(mode_switching)
        super().__init__(grasp_height, params, seed)

    @classmethod
    def from_preset(cls, name: str, grasp_height: float, seed: int = 0,
                    mode_switching: bool = False,
                    **overrides) -> DrinkPilot:
        """A drinker with a named preset's joystick and drinking characteristics."""
        return cls(grasp_height, replace(get_preset(name), **overrides),
                   DRINK_PRESETS[name] if name in DRINK_PRESETS else DrinkParams(),
                   mode_switching, seed)

    def reset(self, seed: int | Sequence[int]) -> None:
        super().reset(seed)
        self.mouth_offset = self.drink.mouth_std * self.rng.normal(size=3)
        self.mode = "translation"
        self.switches = 0
        self._switch_until = -np.inf
        self._phase_since: float | None = None
        self._rest_z: float | None = None
        self._stop = 0  # the next stop of the route
        self._aiming = False  # re-aiming the rim between tilt steps (without an SCT)
        self._step_goal: float | None = None
        self._last_yaw: float | None = None
        self._turns: deque[tuple[float, float]] = deque()  # (t, yaw) while turning

    # ------------------------------------------------------------------ the person
    def command(self, obs: DrinkObservation) -> tuple[np.ndarray, bool, bool]:
        """The joystick command, the grasp / next button and the mode button for this tick."""
        u, press = self(obs)
        return u, press, self.switch_pressed

    def _decide(self, obs: Observation) -> tuple[np.ndarray, bool]:
        assert isinstance(obs, DrinkObservation)
        if self._rest_z is None:
            self._rest_z = float(obs.object_pos[2])
        if self.phase in ("approach", "in") and obs.arrow is not None:
            # "Push along the arrow": with an SCT the person follows the page's arrow to the
            # grasp (the learned path may first turn where they would not have gone), and
            # aims themselves once it ends there.
            self._stalled(float(obs.time), np.asarray(obs.tcp_pos, dtype=float))
            return self._imperfect(np.asarray(obs.arrow, dtype=float)), False
        if self.phase in ("approach", "in", "closing"):
            u, press = super()._decide(obs)
            if self.phase != "lift":
                return u, press
            self._enter("lift")
        return self._after_grasp(obs)

    def _enter(self, phase: str) -> None:
        super()._enter(phase)
        self._phase_since = None  # set by the phase's first decision
        # A tilt step (without an SCT) belongs to its phase: tipping and tipping back are
        # each stepped from where the cup is when the phase starts.
        self._aiming, self._step_goal = False, None

    def _in_phase(self, t: float) -> float:
        """How long the current phase has lasted at decision time ``t``, s."""
        if self._phase_since is None:
            self._phase_since = t
        return t - self._phase_since

    def _switch_to(self, mode: str, t: float) -> bool:
        """Press the mode button once if the stick is not in ``mode``; True while switching
        (the stick released)."""
        if t < self._switch_until - _EPS:
            return True
        if self.mode == mode:
            return False
        self.mode = mode
        self.switches += 1
        self._switch_until = t + self.drink.switch_s
        self._switch_decided = True
        return True

    def _after_grasp(self, obs: DrinkObservation) -> tuple[np.ndarray, bool]:
        d, t = self.drink, float(obs.time)
        mouth = np.asarray(obs.mouth_pos, dtype=float) + self.mouth_offset
        # Where the person brings the rim: just in front of the lips, not into them.
        aim = mouth + np.array([d.lip_gap, 0.0, 0.0])
        rim = np.asarray(obs.rim_pos, dtype=float)
        tcp = np.asarray(obs.tcp_pos, dtype=float)
        zero = np.zeros(3)
        stalled = self._stalled(t, tcp)
        if self.phase == "lift":
            assert self._rest_z is not None
            if obs.object_pos[2] - self._rest_z >= d.lift or stalled:
                self._enter("carry")
            else:
                return self._imperfect(np.array([0.0, 0.0, self.params.lift_command])), False
        if self.phase == "carry":
            if self.mode_switching and self._stop < len(d.route):
                # The way the person has learned their arm can go: to each stop of the route,
                # then turn the cup there (the arm cannot turn it anywhere).
                goal = mouth + np.asarray(d.route[self._stop][0], dtype=float)
                if np.linalg.norm(goal - tcp) < 2 * self.params.waypoint_tol or stalled:
                    self._enter("turn")
                else:
                    return self._translate(goal - tcp, t), False
            else:
                near = np.linalg.norm(aim - rim) < d.at_mouth_tol
                if (obs.state == "tilt") if not self.mode_switching else (near or (
                        stalled and np.linalg.norm(aim - rim) < 2 * d.at_mouth_tol)):
                    self._enter("tilt")
                elif obs.arrow is not None:  # "carry: push along the arrow"
                    return self._imperfect(np.asarray(obs.arrow, float)), False
                else:
                    return self._translate(aim - rim, t), False
        if self.phase == "turn":
            yaw = self._yaw(np.asarray(obs.tcp_quat, dtype=float))
            remaining = np.radians(d.route[self._stop][1]) - yaw
            if abs(remaining) < d.angle_tol_rad or self._turn_stalled(t, yaw):
                self._stop += 1
                self._enter("carry")
                return self._translate(zero, t), False
            return self._rotate(np.array([0.0, 0.0, remaining]), t), False
        if self.phase == "tilt":
            if obs.tilt_deg >= d.tilt_goal_deg:
                self._enter("sip")
            elif self.mode_switching:
                return self._tilt_in_steps(obs, aim, rim, +1.0, t), False
            else:
                return self._imperfect(np.array(d.tilt_command)), False
        if self.phase == "sip":
            sipping = self._in_phase(t)
            if self.mode_switching and np.linalg.norm(aim - rim) > d.at_mouth_tol * 1.5 \
                    and sipping < 0.5 * d.sip_s + 4.0:
                # The rim moved as the cup turned about the gripper: bring it back.
                self._phase_since = t  # the sip starts once it is back
                return self._translate(aim - rim, t), False
            if sipping >= d.sip_s - _EPS and obs.tilt_deg >= d.tilt_goal_deg - 15:
                self._enter("untilt")
            elif obs.tilt_deg < d.tilt_goal_deg - 8:
                self._enter("tilt")
            else:
                return self._hold(t), False
        if self.phase == "untilt":
            if obs.tilt_deg <= d.upright_tol_deg:
                self._enter("return")
            elif self.mode_switching:
                return self._tilt_in_steps(obs, aim, rim, -1.0, t), False
            else:
                return self._imperfect(-np.array(d.tilt_command)), False
        if self.phase == "return":
            goal = mouth + np.asarray(d.route[-1][0], dtype=float)  # away from the face
            if not self.mode_switching and obs.at_end and obs.state == "return":
                self._enter("done")
                return zero, True
            if self.mode_switching and np.linalg.norm(goal - tcp) < d.return_tol:
                self._enter("done")
            elif obs.arrow is not None:
                return self._imperfect(np.asarray(obs.arrow, float)), False
            else:
                return self._translate(goal - tcp, t), False
        return self._hold(t), False

    # ------------------------------------------------------------------ helpers
    def _tilt_in_steps(self, obs: DrinkObservation, aim: np.ndarray, rim: np.ndarray,
                       sign: float, t: float) -> np.ndarray:
        """Without an SCT: tip the cup (``sign`` +1) or back (−1) by ``tilt_step_deg`` at a
        time in rotation mode, easing off near each step's angle (upright is 0°: the tilt
        the person sees has no sign, and past it the cup tips the other way), and bring the
        rim back to the lips in translation mode between steps (the cup turns about the
        gripper, so each step moves the rim)."""
        d = self.drink
        if self._aiming:
            if np.linalg.norm(aim - rim) >= d.at_mouth_tol:
                return self._translate(aim - rim, t)
            self._aiming = False
        if self._step_goal is None:
            self._step_goal = max(0.0, obs.tilt_deg + sign * d.tilt_step_deg)
        remaining = sign * (self._step_goal - obs.tilt_deg)
        if remaining <= d.step_tol_deg:
            self._aiming, self._step_goal = True, None
            return self._translate(aim - rim, t)
        axis = self._tilt_axis(obs) if sign > 0 else self._upright_axis(obs)
        return self._rotate(axis * np.radians(remaining), t)

    @staticmethod
    def _upright_axis(obs: DrinkObservation) -> np.ndarray:
        """The world axis that turns the cup's axis straight back up (the person sees which
        way it leans, whatever way it was tipped)."""
        w, x, y, z = np.asarray(obs.object_quat, dtype=float)
        cup_axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        axis = np.cross(cup_axis, [0.0, 0.0, 1.0])
        norm = float(np.linalg.norm(axis))
        return axis / norm if norm > 1e-9 else np.zeros(3)

    def _turn_stalled(self, t: float, yaw: float) -> bool:
        """The gripper has turned less than ``angle_tol_rad`` over the last ``2 settle_s`` of
        rotation mode (the arm can turn it no further here): the person goes on."""
        if self.mode != "rotation" or t < self._switch_until:
            self._turns.clear()
            return False
        self._turns.append((t, yaw))
        window = 2.0 * self.params.settle_s
        while len(self._turns) > 1 and self._turns[1][0] <= t - window + _EPS:
            self._turns.popleft()
        t0, yaw0 = self._turns[0]
        return t - t0 >= window - _EPS and abs(yaw - yaw0) < self.drink.angle_tol_rad

    def _yaw(self, quat: np.ndarray) -> float:
        """The gripper's pointing yaw, unwrapped continuously from the first reading (a person
        keeps track of which way they have turned it)."""
        w, x, y, z = quat
        yaw = float(np.arctan2(2.0 * (y * z - w * x), 2.0 * (x * z + w * y)))
        if self._last_yaw is not None:
            yaw = self._last_yaw + (yaw - self._last_yaw + np.pi) % (2 * np.pi) - np.pi
        self._last_yaw = yaw
        return yaw

    def _tilt_axis(self, obs: DrinkObservation) -> np.ndarray:
        """The world axis that tips the cup's top toward the mouth (rotation mode's stick)."""
        toward = np.asarray(obs.mouth_pos, float) - np.asarray(obs.object_pos, float)
        toward[2] = 0.0
        toward /= max(float(np.linalg.norm(toward)), 1e-9)
        axis = np.cross([0.0, 0.0, 1.0], toward)
        return axis

    def _hold(self, t: float) -> np.ndarray:
        """Hands off the stick (the noise of a hand resting on it stays)."""
        return self._imperfect(np.zeros(3) - self.bias_vector)

    def _translate(self, error: np.ndarray, t: float) -> np.ndarray:
        if self.mode_switching and self._switch_to("translation", t):
            self._recent.clear()  # a stick at rest while switching is not a stalled arm
            return np.zeros(3)
        return self._imperfect(np.asarray(error, float) / self.params.gain_distance)

    def _rotate(self, error: np.ndarray, t: float, full: bool = False) -> np.ndarray:
        if self._switch_to("rotation", t):
            return np.zeros(3)
        raw = np.asarray(error, float) / (1.0 if full else self.drink.angle_gain_rad)
        return self._imperfect(raw)
