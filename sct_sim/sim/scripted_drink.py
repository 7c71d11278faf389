"""The scripted drink: a cup from the table to the seated person's mouth, tilted, and back.

The physical half of a drinking skill, for demonstrations (docs/design.md §5.1). Five phases:

* ``approach`` — a person's approach to the cup (:func:`~sct_sim.sim.scripted.person_approach`,
  as the pick's demonstrations make it), then close;
* ``lift`` — up by about 9 cm, closed;
* ``carry`` — along one smooth curve to the pose where the rim's person-side point is just in
  front of the lips, the cup upright all the way: the gripper only turns about the vertical
  (its yaw), which turns the cup about its own axis;
* ``tilt`` — about that rim point, so that the rim stays at the mouth and the top tips toward
  the person; held; back upright;
* ``return`` — back along the carry's last span, out of the face, to its via point 0.5 m in
  front of it (fixed relative to the mouth, so the same movement at every placement).

**Why the gripper ends up where it does.** The arm's shoulder (its second joint, at
(0.2, −0.30, 1.01)) is only about 0.37 m from the mouth, and the LWR's elbow bends at most 120°:
its wrist cannot come nearer the shoulder than about 0.40 m. A gripper that reaches the cup from
the person's right (pointing +y, fingers closing along x) or from straight in front (pointing
−x) would need the wrist 0.22 m or 0.32 m from the shoulder: out of reach. What remains is a
gripper pointing back and to the person's right, :data:`MOUTH_YAW_DEG` from straight at the
face, its wrist in front of the face and to its left (0.43 m from the shoulder, the elbow bent
113° and high, 1.37 m up in front of the person's right shoulder). The fingers then hold the cup
front-right and back-left, the back-left one 4.5 cm below the rim and 1.2 cm clear of the chin
(more once tilted), and the rim's person-side point is free.

**Why the carry curves.** A straight line from the table to the mouth passes within a few
centimetres of that shoulder: the elbow would fold onto its limit half way. The carry rises to a
point high at the person's front right, swings in front of the face (0.5 m out) and comes in
toward it, while the yaw turns steadily one way (from +x through +y to pointing back-right, 235°
in all), so that the wrist stays far from the shoulder and the IK in one configuration family.
The via points were searched for in the scene's own controller over placements across the table
and both head positions: every joint stays about 0.07 rad or more inside the IK's limits.

All mouth-relative offsets are in the face's frame (``face_dir``: the direction the person looks,
horizontal; +x in the scenes). Quaternions are MuJoCo's ``(w, x, y, z)``. What a run did and how
it is judged: :mod:`sct_sim.sim.drink_report`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.sim.drink_report import DrinkLog
from sct_sim.sim.placement import table_top
from sct_sim.sim.scripted import Waypoint, densify, gripper_quat, person_approach
from sct_sim.sim.simulation import Simulation

#: Gap the drink leaves between the rim and the lips, m: the cup leans a few degrees in a
#: novice's fingers, and 5 mm let its side touch the face.
RIM_GAP_M = 0.012
#: The approach runs straight in, lined up with the cup, for this far before the grasp, m
#: (where the table allows: never before the near edge's crossing).
LINE_UP_M = 0.16
#: The drink's phases, in order.
PHASES: tuple[str, ...] = ("approach", "lift", "carry", "tilt", "return")

#: Gripper yaw at the mouth, degrees from pointing straight at the face, positive turning
#: toward the person's right (see the module docstring): with the person looking +x, the
#: gripper points 234° counter-clockwise from world +x, back and to the person's right.
MOUTH_YAW_DEG = 55.0
#: The direction the seated person looks, in the scenes.
FACE_DIR = (1.0, 0.0, 0.0)


@dataclass(frozen=True)
class DrinkVariation:
    """The free parameters of one drink; the defaults are the nominal drink.

    Attributes:
        crossing: Offset of the approach's near-edge crossing from the nominal one, m.
        pre_grasp: Offset of the approach's pre-grasp point, m.
        lift: Rise from the grasp before the carry, m.
        side: Carry's first via point, high at the person's front right, from the mouth:
            (out of the face, to the person's left, up), m.
        side_yaw_deg: Gripper yaw there, degrees counter-clockwise from world +x (the grasp
            points +x, yaw 0).
        front: Carry's second via point, in front of the face, from the mouth, the same way.
        front_yaw_deg: Gripper yaw there, degrees from pointing straight at the face, positive
            toward the person's right.
        mouth_yaw_deg: Gripper yaw at the mouth, the same way (:data:`MOUTH_YAW_DEG`).
        rim_gap: Gap between the rim's person-side point and the mouth, along the face, m.
        tilt_deg: How far the cup tips at the mouth, degrees.
        hold: How long it is held tipped, s.
        speed: TCP speed of the approach, lift, carry and return, m/s.
        near_speed: TCP speed within :attr:`near` of the mouth, m/s.
        near: Radius around the mouth pose where the motion slows to ``near_speed``, m.
        tilt_speed: Angular speed of the tilt, rad/s.
    """

    crossing: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pre_grasp: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lift: float = 0.09
    side: tuple[float, float, float] = (0.755, -0.38, 0.085)
    side_yaw_deg: float = 52.0
    front: tuple[float, float, float] = (0.50, 0.13, -0.03)
    front_yaw_deg: float = -40.0
    mouth_yaw_deg: float = MOUTH_YAW_DEG
    rim_gap: float = RIM_GAP_M
    tilt_deg: float = 38.0
    hold: float = 1.5
    speed: float = 0.15
    near_speed: float = 0.06
    near: float = 0.08
    tilt_speed: float = 0.5


def varied_drink(rng: np.random.Generator) -> DrinkVariation:
    """A person's variation of the nominal drink: the approach as the varied pick's
    (:func:`~sct_sim.sim.recording.varied_pick_waypoints`: the edge crossing by a centimetre or
    two, only upward, the pre-grasp by millimetres, the grasp not at all), the lift's height,
    the carry's curve, the speed and the tilt. The pose at the mouth does not vary: the rim
    has to be at the lips."""
    nominal = DrinkVariation()
    return replace(
        nominal,
        crossing=_offset((0.0, 0.0, 0.0075), rng, (0.015, 0.015, 0.0075)),
        pre_grasp=(0.0, float(rng.uniform(-0.004, 0.004)), float(rng.uniform(0.0, 0.006))),
        lift=float(rng.uniform(0.08, 0.10)),
        side=_offset(nominal.side, rng, (0.02, 0.02, 0.03)),
        side_yaw_deg=float(nominal.side_yaw_deg + rng.uniform(-6.0, 6.0)),
        front=_offset(nominal.front, rng, (0.03, 0.03, 0.02)),
        front_yaw_deg=float(nominal.front_yaw_deg + rng.uniform(-6.0, 6.0)),
        tilt_deg=float(rng.uniform(35.0, 40.0)),
        hold=float(rng.uniform(1.5, 2.0)),
        speed=float(rng.uniform(0.11, 0.17)),
    )


def _offset(
    nominal: tuple[float, float, float], rng: np.random.Generator, spread: tuple[float, ...]
) -> tuple[float, float, float]:
    x, y, z = (float(a + rng.uniform(-b, b)) for a, b in zip(nominal, spread, strict=True))
    return x, y, z


def _yaw_quat(yaw: float) -> np.ndarray:
    """Gripper horizontal, pointing at ``yaw`` (rad, from world +x), fingers closing
    horizontally: the pick's grasp orientation turned about the vertical."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]),
                       gripper_quat(0.0))
    return out


def _axis_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _catmull_rom(points: np.ndarray, samples: int) -> np.ndarray:
    """A C¹ curve through ``points`` (n, k), ``samples`` points per span, ends included.

    The end tangents are the first and last chords, so the curve leaves the first point and
    arrives at the last one along straight lines.
    """
    p = np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])
    out = [points[0]]
    for i in range(1, len(p) - 2):
        p0, p1, p2, p3 = p[i - 1], p[i], p[i + 1], p[i + 2]
        for s in np.linspace(0.0, 1.0, samples + 1)[1:]:
            out.append(0.5 * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2
                              + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3))
    return np.array(out)


def mouth_pose(
    mouth_pos: np.ndarray,
    grasp_height: float,
    rim_radius: float,
    object_height: float,
    face_dir: tuple[float, float, float] | np.ndarray = FACE_DIR,
    yaw_deg: float = MOUTH_YAW_DEG,
    rim_gap: float = RIM_GAP_M,
    tilt_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """TCP pose (position, quaternion) that puts the rim's person-side point ``rim_gap`` in
    front of the mouth, the cup tipped by ``tilt_deg`` about that point; and the point (3,).

    Upright, the cup's axis is ``rim_radius + rim_gap`` out of the face from the mouth and the
    TCP (at the grasp height, on the axis) ``object_height − grasp_height`` below the rim.
    """
    u = _face(face_dir)
    rim = np.asarray(mouth_pos, dtype=float) + rim_gap * u
    tcp = rim + rim_radius * u + np.array([0.0, 0.0, grasp_height - object_height])
    quat = _yaw_quat(np.arctan2(-u[1], -u[0]) + np.radians(yaw_deg))
    if tilt_deg:
        # About u × z: the cup's axis turns toward −u, its top toward the person.
        tilt = _axis_quat(np.cross(u, [0.0, 0.0, 1.0]), np.radians(tilt_deg))
        offset = np.empty(3)
        mujoco.mju_rotVecQuat(offset, tcp - rim, tilt)
        tcp = rim + offset
        mujoco.mju_mulQuat(quat, tilt, quat.copy())
    return tcp, quat, rim


def _face(face_dir: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    u = np.array([face_dir[0], face_dir[1], 0.0], dtype=float)
    norm = float(np.linalg.norm(u))
    if not (np.isfinite(norm) and norm > 1e-9):
        raise InvalidInputError(f"face_dir must have a finite horizontal part, got {face_dir!r}")
    return u / norm


def drink_waypoints(
    object_pos: np.ndarray,
    mouth_pos: np.ndarray,
    grasp_height: float,
    start_pos: np.ndarray,
    edge_x: float,
    *,
    rim_radius: float = 0.038,
    object_height: float = 0.10,
    face_dir: tuple[float, float, float] | np.ndarray = FACE_DIR,
    variation: DrinkVariation = DrinkVariation(),
    curve_samples: int = 10,
    tilt_steps: int = 8,
) -> list[tuple[Waypoint, str]]:
    """The drink's waypoints, each labelled with the phase its segment belongs to.

    Args:
        object_pos: Centre of the cup's base on the table (3,), world frame.
        mouth_pos: The mouth (3,), world frame (the scene's ``mouth`` site).
        grasp_height: TCP height above the cup's base at the grasp, m.
        start_pos: Where the TCP starts (the approach heads from there).
        edge_x: World x of the table's near edge.
        rim_radius, object_height: The cup's rim circle (the scenario's).
        face_dir: The direction the person looks (horizontal).
        variation: The drink's free parameters (:func:`varied_drink` draws them).
        curve_samples: Waypoints per span of the carry's curve.
        tilt_steps: Waypoints of each rotation about the rim (linear interpolation between
            them keeps the rim within a fraction of a millimetre of its point).

    Returns:
        ``(waypoint, phase)`` pairs; the phase is the one of the segment that ends at the
        waypoint (and of its dwell).
    """
    v = variation
    obj = np.asarray(object_pos, dtype=float)
    mouth = np.asarray(mouth_pos, dtype=float)
    for name, arr in (("object_pos", obj), ("mouth_pos", mouth)):
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"{name} must be 3 finite numbers, got {arr!r}")
    u = _face(face_dir)
    left = np.cross([0.0, 0.0, 1.0], u)
    face_yaw = np.arctan2(-u[1], -u[0])  # the gripper's yaw pointing straight at the face

    nominal = person_approach(start_pos, obj, grasp_height, edge_x)
    spread = (np.asarray(v.crossing), np.asarray(v.pre_grasp), np.zeros(3))
    approach = [Waypoint(w.pos + d, w.quat) for w, d in zip(nominal, spread, strict=True)]
    cross, pre, grasp = approach
    # Lined up with the cup well before it: a person carrying a full cup to their face grasps
    # it squarely, so the straight run in is long, and the fingers never brush it on the way.
    line_x = max(cross.pos[0] + 0.01, grasp.pos[0] - LINE_UP_M)
    if line_x < pre.pos[0] - 0.01:
        approach.insert(1, Waypoint(np.array([line_x, pre.pos[1], pre.pos[2]]), pre.quat))
    out = [(w, "approach") for w in approach]
    out.append((Waypoint(grasp.pos, grasp.quat, closed=True, dwell=0.6), "approach"))
    lifted = Waypoint(grasp.pos + np.array([0.0, 0.0, v.lift]), grasp.quat, closed=True, dwell=0.3)
    out.append((lifted, "lift"))

    def pose(tilt_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        p, q, _ = mouth_pose(mouth, grasp_height, rim_radius, object_height, u,
                             v.mouth_yaw_deg, v.rim_gap, tilt_deg)
        return p, q

    def from_mouth(offset: tuple[float, float, float]) -> np.ndarray:
        return mouth + offset[0] * u + offset[1] * left + np.array([0.0, 0.0, offset[2]])

    at_mouth, q_mouth = pose()
    # The carry's knots, with the yaw as a fourth coordinate: the grasp's 0 (pointing +x), the
    # via points', the mouth's, unwrapped so that the yaw turns steadily counter-clockwise.
    yaws = np.unwrap([0.0, np.radians(v.side_yaw_deg), face_yaw + np.radians(v.front_yaw_deg),
                      face_yaw + np.radians(v.mouth_yaw_deg)])
    for i in range(1, len(yaws)):
        while yaws[i] < yaws[i - 1]:
            yaws[i] += 2 * np.pi
    knots = np.column_stack(
        [np.vstack([lifted.pos, from_mouth(v.side), from_mouth(v.front), at_mouth]), yaws]
    )
    curve = _catmull_rom(knots, curve_samples)
    carry = [Waypoint(p[:3], _yaw_quat(p[3]), closed=True) for p in curve[1:-1]]
    carry.append(Waypoint(at_mouth, q_mouth, closed=True, dwell=0.3))
    out += [(w, "carry") for w in carry]

    steps = np.linspace(0.0, v.tilt_deg, tilt_steps + 1)[1:]
    for k, angle in enumerate(steps):
        pos, quat = pose(angle)
        out.append((Waypoint(pos, quat, closed=True, dwell=v.hold if k == len(steps) - 1 else 0.0),
                    "tilt"))
    for angle in steps[::-1][1:]:
        pos, quat = pose(angle)
        out.append((Waypoint(pos, quat, closed=True), "tilt"))
    out.append((Waypoint(at_mouth, q_mouth, closed=True, dwell=0.3), "tilt"))

    # Back along the carry's last span to its via point in front of the face: a pose fixed
    # relative to the mouth, so that the return is the same movement at every placement.
    front_knot = 2 * curve_samples - 1  # carry[k] is curve[k + 1]
    back = [Waypoint(w.pos, w.quat, closed=True) for w in carry[-2:front_knot:-1]]
    back.append(Waypoint(carry[front_knot].pos, carry[front_knot].quat, closed=True, dwell=0.5))
    out += [(w, "return") for w in back]
    return out


def drink_targets(
    waypoints: list[tuple[Waypoint, str]],
    dt: float,
    start_pos: np.ndarray,
    start_quat: np.ndarray,
    variation: DrinkVariation = DrinkVariation(),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Per-tick targets along labelled waypoints (:func:`~sct_sim.sim.scripted.densify`, one
    segment at a time): at ``variation.speed``, slower (``near_speed``) within
    ``variation.near`` of the mouth pose, the tilt at ``variation.tilt_speed``.

    Returns:
        Positions (T, 3), quaternions (T, 4), gripper-closed flags (T,), phase per tick.
    """
    pos, quat, closed, phases = [], [], [], []
    p0, q0 = np.asarray(start_pos, dtype=float), np.asarray(start_quat, dtype=float)
    # The mouth pose: where the carry dwells.
    mouth = next((w.pos for w, ph in waypoints if ph == "carry" and w.dwell > 0), None)
    for wp, phase in waypoints:
        speed, angular = variation.speed, 0.8
        if phase in ("carry", "return"):
            near = mouth is not None and min(
                np.linalg.norm(wp.pos - mouth), np.linalg.norm(p0 - mouth)) < variation.near
            speed = variation.near_speed if near else speed
        elif phase == "tilt":
            speed, angular = variation.near_speed, variation.tilt_speed
        p, q, c = densify([wp], dt, p0, q0, speed=speed, angular_speed=angular)
        pos.append(p)
        quat.append(q)
        closed.append(c)
        phases += [phase] * len(p)
        p0, q0 = wp.pos, wp.quat
    return np.concatenate(pos), np.concatenate(quat), np.concatenate(closed), phases


def drink_plan(
    sim: Simulation, variation: DrinkVariation = DrinkVariation()
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """The drink's per-tick targets (:func:`drink_targets`) from ``sim``'s current state: the
    cup where it stands, the mouth where the ``mouth`` site is, the scenario's rim."""
    mouth = sim.site_pos("mouth")
    start_pos, start_quat = sim.tcp_pose()
    sc = sim.scenario
    wps = drink_waypoints(
        sim.object_pose()[0], mouth, sc.grasp_height, start_pos,
        table_top(sim.model, sim.data).x[0], rim_radius=sc.rim_radius,
        object_height=sc.object_height, variation=variation,
    )
    return drink_targets(wps, sim.control_dt, start_pos, start_quat, variation)


def scripted_drink(
    sim: Simulation,
    variation: DrinkVariation | None = None,
    seed: int | None = None,
    on_step: Callable[[Simulation, int], None] | None = None,
) -> DrinkLog:
    """Run the drink in ``sim`` from its current state (a reset with the arm at rest).

    Args:
        sim: A reset simulation of a scene with a ``mouth`` site.
        variation: The drink's parameters; drawn by :func:`varied_drink` from ``seed`` if it is
            given, else the nominal drink.
        seed: Seed of the variation (ignored when ``variation`` is given).
        on_step: Called after every control tick with ``(sim, tick)``.
    """
    if variation is None:
        variation = DrinkVariation() if seed is None else varied_drink(np.random.default_rng(seed))
    pos, quat, closed, phases = drink_plan(sim, variation)
    log = DrinkLog()
    for i in range(len(pos)):
        sim.step(pos[i], quat[i], bool(closed[i]))
        c = sim.contacts()
        tcp = sim.tcp_pose()[0]
        log.time.append(sim.time)
        log.phase.append(phases[i])
        log.target_pos.append(pos[i].copy())
        log.tcp_pos.append(tcp)
        log.ik_error.append(float(np.linalg.norm(tcp - pos[i])))
        log.object_pos.append(sim.object_pose()[0])
        log.tilt_deg.append(sim.tilt_deg())
        log.rim_distance.append(sim.rim_distance("mouth"))
        log.lift.append(sim.lift_height())
        log.grasped.append(c.grasped)
        log.finger_table.append(c.finger_table)
        log.finger_person.append(c.finger_person)
        log.arm_person.append(c.arm_person)
        log.object_person.append(c.object_person)
        log.person_force.append(sim.person_force())
        if on_step is not None:
            on_step(sim, i)
    return log
