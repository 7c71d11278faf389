"""Where an object may be placed: on the table top, clear of the chair and the arm, in reach.

Everything is read from the compiled MuJoCo model, not from numbers for one scene:

* the **table top** is the collision geom of the ``table`` body whose top face is highest (a
  box; its footprint is taken as the axis-aligned rectangle of its corners);
* the **object's footprint radius** is the largest horizontal distance from the object's
  vertical axis that any of its collision geoms reaches, so the check holds for every yaw the
  reset may draw. The object rests upright when that whole disc lies on the table top (the
  top is flat and level, so the support polygon then contains the centre of mass);
* **intersections** are MuJoCo geom distances (``mj_geomDistance``) between the object, stood on
  the table at several yaws, and every other collision geom with the arm in the ``rest``
  keyframe (the trials' start pose), with a clearance for the start-pose jitter;
* the **reach** is an upper bound on how far the TCP can get from the arm's first joint: the sum
  of the body offsets along the chain from that joint to the ``tcp`` site. A grasp point (the
  scenario's grasp height above the table at the placement) beyond it cannot be reached;
* the **grasp pose** must be reachable the way a person drives there: in the scenario's own
  physics and controller, the nominal person's approach
  (:func:`~sct_sim.sim.scripted.person_approach`) from the ``rest`` keyframe must end within
  :data:`REACH_TOL` of the grasp pose. Where it does not, a joint is at its limit (the elbow,
  for placements close to the chair and to its left) or the wrist cannot turn the gripper level
  there (far to the right), and no pilot could grasp either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.sim.controller import ARM_JOINTS
from sct_sim.sim.scenarios import Scenario, get_scenario
from sct_sim.sim.scripted import Waypoint, densify, person_approach
from sct_sim.sim.simulation import Simulation

#: Gap kept between the object and the chair or the arm's start pose, m: the start pose is
#: jittered by up to 0.03 rad per joint, which moves the links by about a centimetre.
CLEARANCE = 0.02
#: Yaws at which the object is tested against the other geoms (it is drawn uniformly at reset).
N_YAWS = 8
#: Largest distance between the IK's TCP and the grasp pose at the end of the reach check, m:
#: the gripper's fingers reach 2 cm past the grasp point on either side of a 7.6 cm cup, so 1 cm
#: short still closes around it, and beyond it the scripted teacher's picks fail.
REACH_TOL = 0.01
#: Speed of the reach check's approach, m/s (the demonstrators' median), and how long it then
#: holds the grasp pose for the arm to settle, s.
REACH_SPEED = 0.15
REACH_HOLD_S = 0.5


class PlacementError(InvalidInputError):
    """An object placement that no trial can start from (off the table, colliding, ...)."""


@dataclass(frozen=True)
class TableTop:
    """The table's top face: ``x`` and ``y`` ranges in the world frame and its height ``z``."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: float


_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_ROUND = {int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_CAPSULE),
          int(mujoco.mjtGeom.mjGEOM_SPHERE)}  # fmt: skip


def _collides(m: mujoco.MjModel, g: int) -> bool:
    return bool(m.geom_contype[g] or m.geom_conaffinity[g])


def table_top(m: mujoco.MjModel, data: mujoco.MjData | None = None) -> TableTop:
    """The top face of the ``table`` body (see the module docstring)."""
    d = data if data is not None else mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    table = m.body("table").id
    best: TableTop | None = None
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != table or not _collides(m, g) or int(m.geom_type[g]) != _BOX:
            continue
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = d.geom_xpos[g] + (signs * m.geom_size[g]) @ d.geom_xmat[g].reshape(3, 3).T
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        if best is None or hi[2] > best.z:
            best = TableTop(
                (float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1])), float(hi[2])
            )
    if best is None:
        raise InvalidInputError("the model has no box geom on a 'table' body to stand objects on")
    return best


def footprint_radius(m: mujoco.MjModel) -> float:
    """Largest horizontal distance from the object's axis reached by its collision geoms, m."""
    obj = m.body("object").id
    radius = 0.0
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != obj or not _collides(m, g):
            continue
        off = float(np.hypot(*m.geom_pos[g][:2]))
        size = m.geom_size[g]
        t = int(m.geom_type[g])
        if t in _ROUND:
            extent = float(size[0])  # upright (the scenes' objects stand on their axis)
        elif t == _BOX:
            extent = float(np.hypot(size[0], size[1]))
        else:
            extent = float(m.geom_rbound[g])
        radius = max(radius, off + extent)
    return radius


def arm_reach(m: mujoco.MjModel) -> tuple[np.ndarray, float]:
    """The first arm joint's anchor (world, rest keyframe) and an upper bound of the TCP's
    distance from it, m (the sum of the body offsets from that joint's body to the site)."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("rest").id)
    mujoco.mj_kinematics(m, d)
    first = m.jnt_bodyid[m.joint(ARM_JOINTS[0]).id]
    site = m.site("tcp").id
    reach = float(np.linalg.norm(m.site_pos[site]))
    b = m.site_bodyid[site]
    while b != first:
        reach += float(np.linalg.norm(m.body_pos[b]))
        b = m.body_parentid[b]
        if b == 0:
            raise InvalidInputError("the tcp site is not on the arm's kinematic chain")
    anchor = d.xanchor[m.joint(ARM_JOINTS[0]).id].copy()
    return anchor, reach


class PlacementChecker:
    """Checks object placements (x, y) against one scenario's model.

    Args:
        model: The compiled scene (with the ``rest`` keyframe, an ``object`` body with a free
            joint, a ``table`` body and the arm).
        grasp_height: TCP height above the object's base at the grasp, m.
    """

    def __init__(
        self, model: mujoco.MjModel, grasp_height: float, sim: Simulation | None = None
    ) -> None:
        self.model = model
        self.sim = sim
        self._reach: dict[tuple[float, float], tuple[float, str]] = {}
        self._data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, self._data, model.key("rest").id)
        self.table = table_top(model, self._data)
        self.radius = footprint_radius(model)
        self.shoulder, self.reach = arm_reach(model)
        self.grasp_height = float(grasp_height)
        obj = model.body("object").id
        self._qadr = model.jnt_qposadr[model.body_jntadr[obj]]
        self._object_geoms = [g for g in range(model.ngeom)
                              if model.geom_bodyid[g] == obj and _collides(model, g)]  # fmt: skip
        table = model.body("table").id
        self._others = [g for g in range(model.ngeom)
                        if model.geom_bodyid[g] not in (obj, table) and _collides(model, g)
                        and int(model.geom_type[g]) != _PLANE]  # fmt: skip

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> PlacementChecker:
        """The checker of a scenario, with the reach check in its own simulation."""
        sim = Simulation(scenario)
        return cls(sim.model, scenario.grasp_height, sim)

    def reach_problem(self, xy: tuple[float, float] | np.ndarray) -> str | None:
        """Why the arm cannot get the gripper to the grasp pose at ``xy`` from rest, or None
        (see the module docstring; None too if the checker has no simulation)."""
        sim = self.sim
        if sim is None:
            return None
        key = (round(float(xy[0]), 4), round(float(xy[1]), 4))
        if key not in self._reach:
            self._reach[key] = self._reach_short(sim, key)
        short, a4 = self._reach[key]
        if short <= REACH_TOL:
            return None
        return (f"the arm cannot reach the grasp pose from rest (it stops {100 * short:.1f} cm "
                f"short{a4})")

    def _reach_short(self, sim: Simulation, xy: tuple[float, float]) -> tuple[float, str]:
        sim.reset(seed=0, object_xy=xy, start_jitter=False)
        start_pos, start_quat = sim.tcp_pose()
        path = person_approach(start_pos, sim.object_pose()[0], self.grasp_height,
                               self.table.x[0])
        hold = [Waypoint(path[-1].pos, path[-1].quat, dwell=REACH_HOLD_S)]
        pos, quat, closed = densify([*path, *hold], sim.control_dt, start_pos, start_quat,
                                    speed=REACH_SPEED)
        for p, q, c in zip(pos, quat, closed, strict=True):
            sim.step(p, q, bool(c))
        short = float(np.linalg.norm(sim.tcp_pose()[0] - path[-1].pos))
        m = self.model
        lo, hi = m.jnt_range[[m.joint(j).id for j in ARM_JOINTS]].T
        q = sim.joint_positions()
        margin = np.minimum(q - lo, hi - q)
        worst = int(np.argmin(margin))
        why = (f", joint {ARM_JOINTS[worst]} at its limit" if margin[worst] < 0.05
               else ", the gripper cannot be level there")
        return short, why

    def _body_label(self, g: int) -> str:
        name = self.model.body(int(self.model.geom_bodyid[g])).name
        if name == "wheelchair":
            return "the wheelchair"
        if name in ("person", "head"):
            return "the person"
        if name == "link0":
            return "the arm's base"
        return f"the arm ({name})"

    def problem(self, xy: tuple[float, float] | np.ndarray) -> str | None:
        """Why no trial can start with the object at ``xy``, or None if one can."""
        x, y = (float(v) for v in xy)
        if not (math.isfinite(x) and math.isfinite(y)):
            return "not finite"
        t, r = self.table, self.radius
        if not (t.x[0] + r <= x <= t.x[1] - r and t.y[0] + r <= y <= t.y[1] - r):
            return (
                f"the object (footprint radius {r:.3f} m) would not stand wholly on the table "
                f"top (x {t.x[0]:.3f}..{t.x[1]:.3f}, y {t.y[0]:.3f}..{t.y[1]:.3f})"
            )
        grasp = np.array([x, y, t.z + self.grasp_height])
        dist = float(np.linalg.norm(grasp - self.shoulder))
        if dist > self.reach:
            return (
                f"out of the arm's reach ({dist:.3f} m from its first joint, "
                f"reach {self.reach:.3f} m)"
            )
        m, d = self.model, self._data
        a = self._qadr
        for k in range(N_YAWS):
            yaw = 2 * math.pi * k / N_YAWS
            d.qpos[a : a + 7] = [x, y, t.z, math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
            mujoco.mj_kinematics(m, d)
            for g in self._object_geoms:
                for h in self._others:
                    if mujoco.mj_geomDistance(m, d, g, h, CLEARANCE, None) < CLEARANCE:
                        return f"the object would intersect {self._body_label(h)}"
        return self.reach_problem((x, y))

    def check(self, xy: tuple[float, float] | np.ndarray) -> None:
        """Raise :class:`PlacementError` naming the problem with ``xy``, if any."""
        if (why := self.problem(xy)) is not None:
            x, y = (float(v) for v in xy)
            raise PlacementError(f"object position ({x:g}, {y:g}) is impossible: {why}")


@lru_cache(maxsize=8)
def placement_checker(scenario: str) -> PlacementChecker:
    """The placement checker of a named scenario, with its reach check (one per process)."""
    return PlacementChecker.for_scenario(get_scenario(scenario))


__all__ = [
    "CLEARANCE",
    "placement_checker",
    "REACH_TOL",
    "PlacementChecker",
    "PlacementError",
    "TableTop",
    "arm_reach",
    "default_object_xy",
    "footprint_radius",
    "table_top",
]


def default_object_xy(model: mujoco.MjModel) -> tuple[float, float]:
    """Where the scene puts its object (the ``rest`` keyframe's object position), m."""
    obj = model.body("object").id
    a = model.jnt_qposadr[model.body_jntadr[obj]]
    x, y = model.key_qpos[model.key("rest").id][a : a + 2]
    return float(x), float(y)
