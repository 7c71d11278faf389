"""Recording demonstrations from the simulation, and playing them back (docs/design.md §7.1).

:class:`DemoRecorder` samples everything a :class:`~sct_sim.demos.Demo` holds after every
control tick, whoever drives the arm (the scripted "kinesthetic" teacher here, or the browser).
:func:`record_scripted_demos` makes a set of scripted demonstrations that differ the way a
person's do: start pose, path height and speed vary, while all of them end at the same grasp.
:func:`playback_states` and :func:`playback_targets` replay a recorded demonstration.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sct_sim.demos import Demo, DemoSet
from sct_sim.errors import InvalidInputError
from sct_sim.sim.placement import placement_checker, table_top
from sct_sim.sim.scripted import Waypoint, densify, person_approach
from sct_sim.sim.scripted_drink import PHASES as DRINK_PHASES
from sct_sim.sim.scripted_drink import drink_plan, varied_drink
from sct_sim.sim.simulation import Simulation, SimUnstable

APPROACH, LIFT = 0, 1
#: The site a drink is carried to, recorded with every sample of a drink.
MOUTH_SITE = "mouth"
#: A scripted drink whose rim stays farther than this from the mouth failed, m.
DRINK_REACH_M = 0.03


class DemoRecorder:
    """Collects one demonstration, one sample per control tick.

    Sample 0 is the state before the first step; every :meth:`record` call after a
    ``sim.step`` appends the state reached and the target and command that led there.
    """

    def __init__(self, sim: Simulation, site_names: Sequence[str] = ()) -> None:
        self.sim = sim
        self.site_names = tuple(site_names)
        self._rows: dict[str, list[np.ndarray]] = {k: [] for k in Demo.__dataclass_fields__}
        pos, quat = sim.tcp_pose()
        self.record(pos, quat, 0.0, np.zeros(3), APPROACH)

    def record(
        self,
        target_pos: np.ndarray,
        target_quat: np.ndarray,
        gripper: float,
        command: np.ndarray,
        phase: int,
        correcting: bool = False,
    ) -> None:
        """Append the current sim state with the target/command that was just applied
        (``correcting``: the tick was spent in correction mode)."""
        sim = self.sim
        pos, quat = sim.tcp_pose()
        obj_pos, obj_quat = sim.object_pose()
        row = {
            "time": sim.time,
            "tcp_pos": pos,
            "tcp_quat": quat,
            "target_pos": np.asarray(target_pos, dtype=float),
            "target_quat": np.asarray(target_quat, dtype=float),
            "gripper": float(gripper),
            "opening": sim.gripper_opening(),
            "qpos": sim.data.qpos.copy(),
            "object_pose": np.concatenate([obj_pos, obj_quat]),
            "command": np.asarray(command, dtype=float),
            "phase": int(phase),
            "mj_state": sim.state(),
            "site_pos": np.concatenate([np.zeros(0), *(sim.site_pos(n) for n in self.site_names)]),
            "correcting": float(correcting),
        }
        if self._rows["time"] and row["time"] <= self._rows["time"][-1]:
            raise InvalidInputError("record() must be called once after every sim.step()")
        for key, value in row.items():
            self._rows[key].append(value)

    def __len__(self) -> int:
        return len(self._rows["time"])

    def finish(self) -> Demo:
        """The recorded demonstration (validated)."""
        demo = Demo(**{k: np.array(v) for k, v in self._rows.items()})
        demo.validate("recorded demo")
        return demo


def varied_pick_waypoints(
    start_pos: np.ndarray,
    object_pos: np.ndarray,
    grasp_height: float,
    edge_x: float,
    rng: np.random.Generator,
    lift: float = 0.15,
) -> list[Waypoint]:
    """A person's approach (:func:`~sct_sim.sim.scripted.person_approach`) with a person's
    variation, then close and lift.

    The demonstrator starts from wherever the arm rests (the reset jitters it, by a few
    centimetres at the TCP); the edge crossing varies by a centimetre or two, in height only
    upward (a person keeps clear of the table), the pre-grasp by millimetres and the grasp not
    at all: demonstrations spread far from the object and agree at it, which is what gives the
    learned cylinder its funnel shape (paper Fig. 5 [A]).
    """
    nominal = person_approach(start_pos, object_pos, grasp_height, edge_x)
    spread = [
        rng.uniform([-0.015, -0.015, 0.0], [0.015, 0.015, 0.015]),  # risen, at the near edge
        np.array([0.0, rng.uniform(-0.004, 0.004), rng.uniform(0.0, 0.006)]),  # pre-grasp
        np.zeros(3),  # grasp
    ]
    approach = [Waypoint(w.pos + d, w.quat) for w, d in zip(nominal, spread, strict=True)]
    grasp = approach[-1]
    up = grasp.pos + np.array([rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), lift])
    return [
        *approach,
        Waypoint(grasp.pos, grasp.quat, closed=True, dwell=0.6),
        Waypoint(up, grasp.quat, closed=True, dwell=0.5),
    ]


def record_scripted_demo(
    sim: Simulation,
    seed: int,
    on_step: Callable[[], None] | None = None,
    object_xy: tuple[float, float] | None = None,
) -> Demo:
    """Reset ``sim`` with ``seed`` (the object at ``object_xy`` if given, else at the scene's
    placement with jitter) and record one varied scripted pick.

    The approach phase ends when the gripper is commanded closed; the lift phase is the rest.
    """
    rng = np.random.default_rng(seed)
    sim.reset(seed=seed, object_xy=object_xy)
    obj = sim.object_pose()[0]
    start_pos, start_quat = sim.tcp_pose()
    edge_x = table_top(sim.model, sim.data).x[0]
    waypoints = varied_pick_waypoints(start_pos, obj, sim.scenario.grasp_height, edge_x, rng)
    speed = rng.uniform(0.10, 0.18)
    pos, quat, closed = densify(waypoints, sim.control_dt, start_pos, start_quat, speed=speed)
    rec = DemoRecorder(sim)
    for p, q, c in zip(pos, quat, closed, strict=True):
        sim.step(p, q, bool(c))
        rec.record(p, q, float(c), np.zeros(3), LIFT if c else APPROACH)
        if on_step is not None:
            on_step()
    return rec.finish()


def record_scripted_drink(
    sim: Simulation,
    seed: int,
    on_step: Callable[[], None] | None = None,
    object_xy: tuple[float, float] | None = None,
) -> Demo:
    """Reset ``sim`` with ``seed`` (the head jittered by the scenario, the cup at ``object_xy``
    if given) and record one varied scripted drink (:mod:`sct_sim.sim.scripted_drink`), the
    mouth's position with every sample.

    Phases as :data:`~sct_sim.sim.scripted_drink.PHASES`; as in the pick, the approach ends
    when the gripper is commanded closed.

    Raises:
        InvalidInputError: The teacher failed (the cup slipped, or its rim did not come within
            3 cm of the mouth): nothing to learn from.
    """
    sim.reset(seed=seed, object_xy=object_xy)
    variation = varied_drink(np.random.default_rng(seed))
    pos, quat, closed, phases = drink_plan(sim, variation)
    rec = DemoRecorder(sim, site_names=(MOUTH_SITE,))
    approach, lift = DRINK_PHASES.index("approach"), DRINK_PHASES.index("lift")
    slipped, closest = False, np.inf
    for p, q, c, name in zip(pos, quat, closed, phases, strict=True):
        sim.step(p, q, bool(c))
        phase = DRINK_PHASES.index(name)
        rec.record(p, q, float(c), np.zeros(3), lift if (c and phase == approach) else phase)
        if name in ("lift", "carry", "tilt"):
            slipped = slipped or not sim.grasped()
            closest = min(closest, sim.rim_distance(MOUTH_SITE))
        if on_step is not None:
            on_step()
    if slipped or closest > DRINK_REACH_M:
        why = "the cup slipped" if slipped else (
            f"its rim came only {100 * closest:.1f} cm near the mouth")
        raise InvalidInputError(f"scripted drink (seed {seed}) failed: {why}")
    return rec.finish()


def record_scripted_demos(
    sim: Simulation,
    n: int,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    placements: Sequence[tuple[float, float]] | None = None,
) -> DemoSet:
    """``n`` varied scripted picks on ``sim``'s scenario (drinks on a drinking scenario), seeds
    ``seed … seed + n − 1``.

    With ``placements``, demonstration k puts the object at ``placements[k % len]`` (each is
    checked like a trial's); otherwise at the scene's placement with its jitter.

    Raises:
        InvalidInputError: if n < 2 (a KMP needs at least two demonstrations) or a
            demonstration does not lift the object (the teacher failed: nothing to learn from).
    """
    if n < 2:
        raise InvalidInputError(f"n: expected at least 2 demonstrations, got {n}")
    if placements is not None:
        if not placements:
            raise InvalidInputError("placements: expected at least one (x, y), got none")
        checker = placement_checker(sim.scenario.name)
        for place in placements:
            checker.check(place)
    drink = sim.scenario.task == "drink"
    demos = []
    for k in range(n):
        at = None if placements is None else placements[k % len(placements)]
        xy = None if at is None else (float(at[0]), float(at[1]))
        if drink:
            demos.append(record_scripted_drink(sim, seed + k, object_xy=xy))
            if progress is not None:
                progress(k + 1)
            continue
        demo = record_scripted_demo(sim, seed + k, object_xy=xy)
        lifted = demo.object_pose[-1, 2] - demo.object_pose[0, 2]
        if lifted < 0.10:
            raise InvalidInputError(
                f"scripted demo {k} (seed {seed + k}) lifted the object only {lifted:.3f} m"
            )
        demos.append(demo)
        if progress is not None:
            progress(k + 1)
    if drink:
        return DemoSet(demos=demos, scene=sim.scenario.name, source="scripted",
                       state_names=DRINK_PHASES, site_names=(MOUTH_SITE,))
    return DemoSet(demos=demos, scene=sim.scenario.name, source="scripted")


@dataclass(frozen=True)
class PlaybackReport:
    """Result of a playback: the TCP deviation from the recording at every sample.

    Attributes:
        mode: ``"states"`` or ``"targets"``.
        time: Recorded sample times, s.
        deviation: |replayed TCP − recorded TCP| at every sample, m.
        lift_recorded, lift_replayed: How far the object ended above where it started, m, in
            the recording and in the replay (a targets replay that drifts may drop it).
    """

    mode: str
    time: np.ndarray
    deviation: np.ndarray
    lift_recorded: float = 0.0
    lift_replayed: float = 0.0

    @property
    def max_deviation(self) -> float:
        return float(self.deviation.max())

    @property
    def final_deviation(self) -> float:
        return float(self.deviation[-1])


def _check_scene(sim: Simulation, demo: Demo) -> None:
    if demo.mj_state.shape[1] != sim.state_size:
        raise InvalidInputError(
            f"the demonstration's states have {demo.mj_state.shape[1]} values, the scenario "
            f"{sim.scenario.name!r} needs {sim.state_size}: recorded on another scene?"
        )


def playback_states(
    sim: Simulation, demo: Demo, on_step: Callable[[int], None] | None = None
) -> PlaybackReport:
    """Restore every recorded MuJoCo state in turn (exact replay; no physics is stepped)."""
    _check_scene(sim, demo)
    dev = np.empty(len(demo))
    for k in range(len(demo)):
        sim.set_state(demo.mj_state[k])
        dev[k] = np.linalg.norm(sim.tcp_pose()[0] - demo.tcp_pos[k])
        if on_step is not None:
            on_step(k)
    lift = float(demo.object_pose[-1, 2] - demo.object_pose[0, 2])
    return PlaybackReport("states", demo.time.copy(), dev, lift, float(
        sim.object_pose()[0][2] - demo.object_pose[0, 2]))


def playback_targets(
    sim: Simulation,
    demo: Demo,
    on_step: Callable[[int], None] | None = None,
) -> PlaybackReport:
    """Re-execute the recorded targets through the controller and physics; measure the drift.

    Args:
        sim: The scenario to replay on; a different physics ``timestep`` than the recording's
            shows how much the recording depends on it.
        demo: The recording.
        on_step: Called with the sample index after every control period.

    The replay starts from the recorded first state (time, velocities, solver warm start, IK
    configuration), so on the recording's own physics it is bit-exact and the drift is 0 at
    every sample: MuJoCo and the controller are deterministic. A drift shows that the
    targets or the physics differ from the recording's (another timestep, another MuJoCo,
    edited targets). The deviation at sample k is |TCP(replay) − TCP(recorded)| after the k-th
    target: the drift a user sees (robosuite-style divergence), not the tracking error.
    """
    _check_scene(sim, demo)
    sim.set_state(demo.mj_state[0])
    dev = np.zeros(len(demo))
    dev[0] = np.linalg.norm(sim.tcp_pose()[0] - demo.tcp_pos[0])
    z0 = sim.object_pose()[0][2]
    try:
        for k in range(1, len(demo)):
            sim.step(demo.target_pos[k], demo.target_quat[k], float(1.0 - demo.gripper[k]))
            dev[k] = np.linalg.norm(sim.tcp_pose()[0] - demo.tcp_pos[k])
            if on_step is not None:
                on_step(k)
    except SimUnstable as exc:
        raise SimUnstable(f"the replay diverged at sample {k} of {len(demo)}: {exc}") from exc
    return PlaybackReport(
        "targets", demo.time.copy(), dev,
        lift_recorded=float(demo.object_pose[-1, 2] - demo.object_pose[0, 2]),
        lift_replayed=float(sim.object_pose()[0][2] - z0),
    )


__all__ = [
    "APPROACH",
    "LIFT",
    "DemoRecorder",
    "PlaybackReport",
    "playback_states",
    "playback_targets",
    "record_scripted_demo",
    "record_scripted_demos",
    "varied_pick_waypoints",
]
