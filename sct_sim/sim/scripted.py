"""The scripted pick: the nominal, object-relative approach the demonstrations follow.

The approach starts at the rest pose (the arm raised in front of the user, TCP just below the
height of the table top and 0.15 m in front of its near edge, gripper pitched 20° down), rises
gently while moving forward to cross the near edge low (the TCP a few centimetres above the
table top), and reaches the grasp pose: gripper horizontal, pointing +x, fingers closing along
y, TCP at the object's grasp height. Then it closes and lifts.

All waypoints are offsets from the grasp point ``object_pos + (0, 0, grasp_height)``, so the
path is carried along with the object: on ``cup-center`` the same offsets put the low start of
the approach inside the table top (the failure the Shared Control Template has to be corrected
for: its early part must be lifted). Quaternions are MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.sim.simulation import Simulation


def gripper_quat(pitch_down_deg: float = 0.0) -> np.ndarray:
    """TCP orientation pointing +x, pitched down by ``pitch_down_deg``, fingers closing along y.

    The TCP's z axis (approach) is ``(cos p, 0, -sin p)``, its y axis (closing) is world +y:
    a rotation about world y by ``90° + p``.
    """
    half = np.radians(90.0 + pitch_down_deg) / 2.0
    return np.array([np.cos(half), 0.0, np.sin(half), 0.0])


@dataclass(frozen=True)
class Waypoint:
    """A TCP pose to pass through, the gripper command held on the way, and a dwell time."""

    pos: np.ndarray
    quat: np.ndarray
    closed: bool = False
    dwell: float = 0.0


#: (offset from the grasp point, pitch down in degrees) of the nominal approach.
APPROACH_OFFSETS: tuple[tuple[tuple[float, float, float], float], ...] = (
    ((-0.25, 0.00, -0.075), 20.0),  # the rest pose: in front of the user, below the top
    ((-0.15, 0.00, -0.010), 0.0),  # risen at the near edge, just above the table top
    ((-0.08, 0.00, 0.000), 0.0),  # pre-grasp: fingertips just in front of the object
    ((0.00, 0.00, 0.000), 0.0),  # grasp
)


def nominal_approach(object_pos: np.ndarray, grasp_height: float) -> list[Waypoint]:
    """Waypoints of the nominal approach (gripper open) to an object standing at ``object_pos``.

    Args:
        object_pos: Centre of the object's base (3,), world frame.
        grasp_height: TCP height above the object's base at the grasp, metres.
    """
    pos = np.asarray(object_pos, dtype=float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise InvalidInputError(f"object_pos must be 3 finite numbers, got {object_pos!r}")
    grasp = pos + np.array([0.0, 0.0, float(grasp_height)])
    return [Waypoint(grasp + np.array(off), gripper_quat(pitch)) for off, pitch in APPROACH_OFFSETS]


#: Where a person crosses the table's near edge on the way to an object anywhere on the table:
#: this far in front of the edge, m, and this far below the grasp height (a few centimetres
#: above the top for the cup). At the ``cup-edge`` placement this is the nominal path's crossing.
EDGE_CROSSING_BEFORE = 0.05
EDGE_CROSSING_BELOW = 0.010
#: Distance of the pre-grasp point in front of the grasp point, m.
PRE_GRASP = 0.08


def person_approach(
    start_pos: np.ndarray, object_pos: np.ndarray, grasp_height: float, edge_x: float
) -> list[Waypoint]:
    """The approach a person makes from where the arm is to an object anywhere on the table.

    Unlike :func:`nominal_approach`, which is carried along with the object, this path is
    anchored at both ends: it heads in a straight line (in plan) from ``start_pos`` to the
    pre-grasp point, rising to cross the near edge (world ``x = edge_x``) just above the grasp
    height's table clearance, then moves level to the pre-grasp point and in to the grasp.
    Demonstrations made this way at several placements carry what a start frame and an object
    frame each explain (docs/design.md §3.12).

    Returns:
        Waypoints (gripper open): the edge crossing, the pre-grasp point, the grasp.
    """
    start = np.asarray(start_pos, dtype=float)
    grasp = np.asarray(object_pos, dtype=float) + np.array([0.0, 0.0, float(grasp_height)])
    pre = grasp - np.array([PRE_GRASP, 0.0, 0.0])
    cross_x = min(edge_x - EDGE_CROSSING_BEFORE, pre[0] - 0.01)
    frac = float(np.clip((cross_x - start[0]) / max(pre[0] - start[0], 1e-9), 0.0, 1.0))
    cross = np.array([cross_x, start[1] + frac * (pre[1] - start[1]),
                      grasp[2] - EDGE_CROSSING_BELOW])
    level = gripper_quat(0.0)
    return [Waypoint(cross, level), Waypoint(pre, level), Waypoint(grasp, level)]


def pick_waypoints(
    object_pos: np.ndarray,
    grasp_height: float,
    lift: float = 0.15,
    close_time: float = 0.6,
    hold_time: float = 2.0,
) -> list[Waypoint]:
    """Nominal approach, then close (dwelling ``close_time``), lift by ``lift`` and hold."""
    approach = nominal_approach(object_pos, grasp_height)
    grasp = approach[-1]
    return [
        *approach,
        Waypoint(grasp.pos, grasp.quat, closed=True, dwell=close_time),
        Waypoint(grasp.pos + np.array([0.0, 0.0, lift]), grasp.quat, closed=True, dwell=hold_time),
    ]


def densify(
    waypoints: list[Waypoint],
    dt: float,
    start_pos: np.ndarray,
    start_quat: np.ndarray,
    speed: float = 0.15,
    angular_speed: float = 0.8,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-tick targets along the waypoints: linear in position, slerp in orientation.

    Each segment lasts long enough for both ``speed`` (m/s) and ``angular_speed`` (rad/s);
    the gripper command of a waypoint holds while moving to it and during its dwell.

    Returns:
        Positions (T, 3), quaternions (T, 4) and gripper-closed flags (T,).
    """
    pos_out, quat_out, closed_out = [], [], []
    p0, q0 = np.asarray(start_pos, dtype=float), np.asarray(start_quat, dtype=float)
    err = np.empty(3)
    for wp in waypoints:
        mujoco.mju_subQuat(err, wp.quat, q0)
        angle = float(np.linalg.norm(err))
        dist = float(np.linalg.norm(wp.pos - p0))
        n = max(1, int(np.ceil(max(dist / speed, angle / angular_speed) / dt)))
        for k in range(1, n + 1):
            s = k / n
            q = q0.copy()
            mujoco.mju_quatIntegrate(q, err, s)  # q0 * exp(s * err): slerp
            pos_out.append(p0 + s * (wp.pos - p0))
            quat_out.append(q)
            closed_out.append(wp.closed)
        for _ in range(int(round(wp.dwell / dt))):
            pos_out.append(wp.pos.copy())
            quat_out.append(wp.quat.copy())
            closed_out.append(wp.closed)
        p0, q0 = wp.pos, wp.quat
    return np.array(pos_out), np.array(quat_out), np.array(closed_out, dtype=bool)


@dataclass
class PickLog:
    """What happened during :func:`run_targets`, one row per control tick."""

    time: list[float] = field(default_factory=list)
    tcp_pos: list[np.ndarray] = field(default_factory=list)
    lift: list[float] = field(default_factory=list)
    grasped: list[bool] = field(default_factory=list)
    finger_table: list[bool] = field(default_factory=list)
    finger_object: list[bool] = field(default_factory=list)
    closed: list[bool] = field(default_factory=list)

    def held_time(self, min_lift: float) -> float:
        """Longest continuous time the object was grasped and at least ``min_lift`` up, s."""
        best = run = 0.0
        dt = self.time[1] - self.time[0] if len(self.time) > 1 else 0.0
        for lifted, grasped in zip(self.lift, self.grasped, strict=True):
            run = run + dt if (lifted >= min_lift and grasped) else 0.0
            best = max(best, run)
        return best


def run_targets(
    sim: Simulation,
    pos: np.ndarray,
    quat: np.ndarray,
    closed: np.ndarray,
    on_step: Callable[[Simulation, int], None] | None = None,
) -> PickLog:
    """Step ``sim`` through per-tick targets (from :func:`densify`) and log what happened."""
    log = PickLog()
    for i in range(len(pos)):
        sim.step(pos[i], quat[i], bool(closed[i]))
        c = sim.contacts()
        log.time.append(sim.time)
        log.tcp_pos.append(sim.tcp_pose()[0])
        log.lift.append(sim.lift_height())
        log.grasped.append(c.grasped)
        log.finger_table.append(c.finger_table)
        log.finger_object.append(c.left_finger_object or c.right_finger_object)
        log.closed.append(bool(closed[i]))
        if on_step is not None:
            on_step(sim, i)
    return log


def scripted_pick(
    sim: Simulation,
    grasp_height: float | None = None,
    object_pos: np.ndarray | None = None,
    on_step: Callable[[Simulation, int], None] | None = None,
    **kwargs,
) -> PickLog:
    """Run the nominal pick in ``sim`` from its current state.

    Args:
        sim: A reset simulation.
        grasp_height: TCP height above the object's base; the scenario's by default.
        object_pos: Object position the path is made for; the object's current one by
            default (pass another to carry a path recorded elsewhere).
        on_step: Called after every control tick with ``(sim, tick)``.
        **kwargs: Passed to :func:`pick_waypoints` (``lift``, ``close_time``, ``hold_time``).
    """
    h = sim.scenario.grasp_height if grasp_height is None else grasp_height
    obj = sim.object_pose()[0] if object_pos is None else object_pos
    start_pos, start_quat = sim.tcp_pose()
    pos, quat, closed = densify(
        pick_waypoints(obj, h, **kwargs), sim.control_dt, start_pos, start_quat
    )
    return run_targets(sim, pos, quat, closed, on_step)
