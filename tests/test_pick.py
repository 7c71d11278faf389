"""Scripted picks are physical: contacts and friction lift the cup; the thermos foot blocks a
low grasp; the cup-edge approach carried to cup-center runs the fingers into the table."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sct_sim.sim import Simulation, load_scenario
from sct_sim.sim.scenarios import CUP_GRASP_HEIGHT
from sct_sim.sim.scripted import (
    densify,
    nominal_approach,
    pick_waypoints,
    run_targets,
    scripted_pick,
)

TABLE_TOP, NEAR_EDGE = 0.72, 0.55


def test_nominal_approach_shape(sim):
    sim.reset(seed=0)
    obj = sim.object_pose()[0]
    wps = nominal_approach(obj, CUP_GRASP_HEIGHT)
    rest = sim.tcp_pose()[0]
    assert np.linalg.norm(wps[0].pos - rest) < 0.06  # starts near the rest pose
    assert wps[0].pos[2] < TABLE_TOP < wps[1].pos[2]  # rises from below the top's height
    assert wps[0].pos[0] < wps[1].pos[0] < NEAR_EDGE  # ...forward, in front of the near edge
    # Crossing the near edge (densified path) happens low: a few cm above the table top.
    pos, _, _ = densify(wps, 0.01, wps[0].pos, wps[0].quat)
    i = int(np.argmax(pos[:, 0] >= NEAR_EDGE))
    assert TABLE_TOP + 0.02 < pos[i, 2] < TABLE_TOP + 0.08
    # Grasp pose: TCP at the grasp height, approach axis (z) along +x, closing axis (y) along y.
    grasp = wps[-1]
    np.testing.assert_allclose(grasp.pos, obj + [0, 0, CUP_GRASP_HEIGHT], atol=1e-12)
    R = Rotation.from_quat(grasp.quat, scalar_first=True).as_matrix()
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-12)
    assert abs(abs(R[1, 1]) - 1) < 1e-12


def test_waypoints_are_carried_with_the_object():
    p, d = np.array([0.65, -0.65, 0.72]), np.array([0.25, 0.02, 0.0])
    for a, b in zip(pick_waypoints(p, 0.05), pick_waypoints(p + d, 0.05), strict=True):
        np.testing.assert_allclose(b.pos - a.pos, d, atol=1e-12)
        np.testing.assert_array_equal(a.quat, b.quat)
        assert a.closed == b.closed


def test_cup_edge_pick_lifts_and_holds(sim):
    sim.reset(seed=2)
    log = scripted_pick(sim)
    assert max(log.lift) > 0.14  # lifted the 0.15 m of the script, not dragged
    assert log.held_time(min_lift=0.10) >= 2.0
    assert not any(log.finger_table)
    assert sim.grasped() and sim.tilt_deg() < 10.0


def test_thermos_high_grasp_lifts():
    sim = load_scenario("thermos")
    log = scripted_pick(sim)  # the scenario's grasp height is the high one
    assert sim.scenario.grasp_height > 0.12
    assert log.held_time(min_lift=0.10) >= 2.0


def test_thermos_low_grasp_blocked_by_the_foot():
    sim = load_scenario("thermos")
    foot = sim.model.geom("object_foot_col").id
    gripper = set(sim.geom_ids("finger").tolist())
    start_x = sim.object_pose()[0][0]
    foot_hit_open = []

    def watch(s: Simulation, tick: int) -> None:
        d = s.data
        pairs = {(int(a), int(b)) for a, b in d.contact.geom[: d.ncon]}
        hit = any((a == foot and b in gripper) or (b == foot and a in gripper) for a, b in pairs)
        if hit and s.data.ctrl[s.model.actuator("gripper").id] > 0.04:  # jaws still open
            foot_hit_open.append(tick)

    log = scripted_pick(sim, grasp_height=CUP_GRASP_HEIGHT, on_step=watch)
    assert foot_hit_open  # the open jaws ran into the foot
    assert sim.object_pose()[0][0] - start_x > 0.02  # ...and pushed it along
    assert max(log.lift) < 0.02 and not any(log.grasped[-50:])
    assert sim.tilt_deg() < 30.0


def test_cup_edge_path_on_cup_center_hits_the_table(sim):
    sim.reset(seed=0)
    edge_obj = sim.object_pose()[0]
    center = load_scenario("cup-center")
    center.reset(seed=0)
    shift = center.object_pose()[0] - edge_obj
    assert shift[0] == pytest.approx(0.25, abs=0.03)
    # The cup-edge path, translated by the object's displacement.
    carried = [
        type(w)(w.pos + shift, w.quat, w.closed, w.dwell) for w in pick_waypoints(edge_obj, 0.055)
    ]
    start_pos, start_quat = center.tcp_pose()
    log = run_targets(center, *densify(carried, center.control_dt, start_pos, start_quat))
    assert any(log.finger_table)
    assert max(log.lift) < 0.02


def test_cup_center_pick_works_once_the_rise_is_kept_before_the_edge(sim):
    """The world allows a fix of the carried path: rise in front of the near edge as
    demonstrated, then cross the table low to the moved cup."""
    sim.reset(seed=0)
    edge_obj = sim.object_pose()[0]
    center = load_scenario("cup-center")
    center.reset(seed=0)
    obj = center.object_pose()[0]
    early = nominal_approach(edge_obj, CUP_GRASP_HEIGHT)[:2]  # in front of the edge, as shown
    late = pick_waypoints(obj, CUP_GRASP_HEIGHT)[2:]  # pre-grasp, grasp, close, lift
    assert all(w.pos[0] < NEAR_EDGE for w in early)
    start_pos, start_quat = center.tcp_pose()
    log = run_targets(center, *densify(early + late, center.control_dt, start_pos, start_quat))
    assert not any(log.finger_table)
    assert log.held_time(min_lift=0.10) >= 2.0
