"""The drinking scenes: a seated person with a mocap head, and the scripted drink (design §5.1)."""

import mujoco
import numpy as np
import pytest

from sct_sim.errors import InvalidInputError
from sct_sim.sim import ARM_JOINTS, Contacts, load_scenario
from sct_sim.sim.drink_report import drink_report
from sct_sim.sim.scripted_drink import (
    PHASES,
    DrinkVariation,
    drink_waypoints,
    mouth_pose,
    scripted_drink,
    varied_drink,
)

#: cup-edge after reset(seed=3), recorded before the scenes had a head: the object's position
#: and orientation and the arm's joints. The head's jitter must not change the earlier draws.
CUP_EDGE_SEED3_OBJECT = ([0.6431947782927416, -0.6453084569718157, 0.72],
                         [0.34956913219385044, 0.0, 0.0, -0.9369105730096328])  # fmt: skip
CUP_EDGE_SEED3_ARM = [-0.8088610499713825, 1.411208630395766, -0.5859235320876162,
                      -1.961070277836138, -0.983352281465576, -1.8300123835858115,
                      0.18474307788845004]  # fmt: skip


@pytest.fixture(scope="module")
def drink():
    return load_scenario("drink")


@pytest.fixture(scope="module")
def cup_edge():
    return load_scenario("cup-edge")


def _head(sim) -> np.ndarray:
    return sim.data.mocap_pos[sim.model.body("head").mocapid[0]].copy()


def test_the_scene_loads_with_a_mocap_head_and_a_mouth(drink):
    m = drink.model
    assert {m.key(i).name for i in range(m.nkey)} == {"rest", "home"}
    assert m.body("head").mocapid[0] >= 0
    for keyframe in ("rest", "home"):
        drink.reset(seed=0, keyframe=keyframe, start_jitter=False)
        mouth = drink.site_pos("mouth")
        assert 1.10 <= mouth[2] <= 1.20 and abs(mouth[1]) < 0.03, mouth
        # The keyframes' arm poses touch nothing, the person least of all.
        assert drink.data.ncon == 0, keyframe
        assert drink.person_force() == 0.0
    person = drink.geom_ids("person")
    assert len(person) > 0
    assert all(m.geom_contype[g] == 1 and m.geom_conaffinity[g] == 2
               for g in person if m.geom_contype[g])  # fmt: skip


def test_head_jitter_is_deterministic_per_seed_and_bounded(drink):
    m = drink.model
    keyframe_head = m.key("rest").mpos.reshape(-1, 3)[m.body("head").mocapid[0]]
    drink.reset(seed=3)
    a = _head(drink)
    drink.reset(seed=3)
    np.testing.assert_array_equal(_head(drink), a)
    heads = []
    for seed in range(6):
        drink.reset(seed=seed)
        heads.append(_head(drink))
    assert len({tuple(h) for h in heads}) == len(heads)  # every seed its own head
    jitter = drink.scenario.head_jitter
    assert jitter > 0
    assert np.all(np.abs(np.array(heads) - keyframe_head) <= jitter)


def test_head_forward_moves_the_head_by_its_offset_only(drink):
    forward = load_scenario("drink-head-forward")
    for seed in (0, 5):
        drink.reset(seed=seed)
        forward.reset(seed=seed)
        np.testing.assert_allclose(_head(forward) - _head(drink), forward.scenario.head_offset,
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(forward.site_pos("mouth") - drink.site_pos("mouth"),
                                   [0.05, 0.0, 0.0], atol=1e-12)  # fmt: skip


def test_earlier_draws_are_unchanged(cup_edge, drink):
    cup_edge.reset(seed=3)
    pos, quat = cup_edge.object_pose()
    np.testing.assert_array_equal(pos, CUP_EDGE_SEED3_OBJECT[0])
    np.testing.assert_array_equal(quat, CUP_EDGE_SEED3_OBJECT[1])
    np.testing.assert_array_equal(cup_edge.joint_positions(), CUP_EDGE_SEED3_ARM)
    # The draws' order, independently: arm joints, object (x, y), object yaw, then the head.
    rng = np.random.default_rng(3)
    m = cup_edge.model
    qadr = [m.joint(j).qposadr[0] for j in ARM_JOINTS]
    arm = m.key_qpos[m.key("rest").id][qadr] + rng.uniform(-0.03, 0.03, size=7)
    xy = np.array([0.65, -0.65]) + rng.uniform(-0.01, 0.01, size=2)
    yaw = rng.uniform(-np.pi, np.pi)
    np.testing.assert_allclose(cup_edge.joint_positions(), arm, atol=1e-15)
    np.testing.assert_allclose(pos[:2], xy, atol=1e-15)
    np.testing.assert_allclose(quat, [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)], atol=1e-15)
    # The drink scene draws the same, and its head after them.
    drink.reset(seed=3)
    np.testing.assert_array_equal(drink.object_pose()[0], pos)
    np.testing.assert_array_equal(drink.joint_positions(), cup_edge.joint_positions())
    head0 = drink.model.key("rest").mpos.reshape(-1, 3)[0]
    np.testing.assert_allclose(_head(drink), head0 + rng.uniform(-0.01, 0.01, size=3), atol=1e-15)


def test_the_head_survives_a_saved_state(drink):
    drink.reset(seed=4)
    saved, head, mouth = drink.state(), _head(drink), drink.site_pos("mouth")
    drink.reset(seed=9)
    assert not np.array_equal(_head(drink), head)
    drink.set_state(saved)
    np.testing.assert_array_equal(_head(drink), head)
    np.testing.assert_array_equal(drink.site_pos("mouth"), mouth)


def test_site_pos_and_its_error(drink):
    drink.reset(seed=0)
    np.testing.assert_array_equal(drink.site_pos("tcp"), drink.tcp_pose()[0])
    np.testing.assert_allclose(drink.site_pos("object"), drink.object_pose()[0], atol=1e-12)
    with pytest.raises(InvalidInputError) as exc:
        drink.site_pos("nose")
    message = str(exc.value)
    assert "\n" not in message and "mouth" in message and "tcp" in message


def test_rim_point_matches_a_sampled_rim(drink):
    from scipy.spatial.transform import Rotation

    sc = drink.scenario
    a = drink.model.joint("object").qposadr[0]
    base = np.array([0.3, -0.2, 1.0])
    rng = np.random.default_rng(7)
    angles = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    circle = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    for rot in (Rotation.from_euler("y", -35, degrees=True),
                *Rotation.random(3, random_state=rng.integers(1 << 30))):  # fmt: skip
        drink.reset(seed=0)
        drink.data.qpos[a : a + 3] = base  # test-only writes of a known cup pose
        drink.data.qpos[a + 3 : a + 7] = rot.as_quat(scalar_first=True)
        mujoco.mj_forward(drink.model, drink.data)
        rim = base + rot.apply(sc.rim_radius * circle + [0.0, 0.0, sc.object_height])
        for toward in rng.uniform(-0.3, 0.3, size=(4, 3)) + base:
            nearest = rim[np.argmin(np.linalg.norm(rim - toward, axis=1))]
            np.testing.assert_allclose(drink.rim_point(toward), nearest, atol=2e-5)
    mouth = drink.site_pos("mouth")
    assert drink.rim_distance("mouth") == pytest.approx(
        np.linalg.norm(mouth - drink.rim_point(mouth)), abs=1e-12
    )
    with pytest.raises(InvalidInputError):
        drink.rim_point(np.array([np.nan, 0.0, 0.0]))


def test_the_rim_geometry_is_the_scenes(drink, cup_edge):
    """Every scenario's rim_radius / object_height is its object's top collision geom's."""
    from sct_sim.sim import SCENARIOS

    for name in SCENARIOS:
        sim = drink if name == "drink" else cup_edge if name == "cup-edge" else load_scenario(name)
        m = sim.model
        obj = m.body("object").id
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == obj and m.geom_contype[g]]
        top = max(geoms, key=lambda g: m.geom_pos[g][2] + m.geom_size[g][1])
        assert sim.scenario.object_height == pytest.approx(
            m.geom_pos[top][2] + m.geom_size[top][1], abs=1e-9), name  # fmt: skip
        assert sim.scenario.rim_radius == pytest.approx(m.geom_size[top][0], abs=1e-9), name


def test_person_force_is_zero_at_rest_and_felt_when_the_gripper_meets_the_head(drink):
    drink.reset(seed=0, start_jitter=False)
    pos, quat = drink.tcp_pose()
    drink.step(pos, quat)
    assert drink.person_force() == 0.0 and not drink.contacts().finger_person
    # The head leans onto the gripper (a test-only write of the mocap position).
    drink.data.mocap_pos[drink.model.body("head").mocapid[0]] = pos + [0.0, 0.0, 0.12]
    mujoco.mj_forward(drink.model, drink.data)  # a write outside reset: the step needs it
    felt, touched = 0.0, False
    for _ in range(5):
        drink.step(pos, quat)
        felt = max(felt, drink.person_force())
        touched |= drink.contacts().finger_person
    assert touched and felt > 0.0


def test_scenes_without_a_person_have_no_person(cup_edge):
    cup_edge.reset(seed=0)
    assert len(cup_edge.geom_ids("person")) == 0
    assert cup_edge.person_force() == 0.0
    c = cup_edge.contacts()
    assert not (c.finger_person or c.arm_person or c.object_person)
    # Contacts made the old way still work: the person fields default to False.
    old = Contacts(False, False, False, False, True, True)
    assert old.grasped and not old.arm_person


def test_the_placement_checker_works_on_the_drink_scene():
    from sct_sim.sim.placement import placement_checker

    checker = placement_checker("drink")
    assert checker.problem((0.65, -0.65)) is None
    assert "table top" in checker.problem((0.2, -0.65))


def test_drink_waypoints_phases_and_geometry(drink):
    drink.reset(seed=0, start_jitter=False)
    sc = drink.scenario
    mouth = drink.site_pos("mouth")
    v = DrinkVariation()
    wps = drink_waypoints(drink.object_pose()[0], mouth, sc.grasp_height, drink.tcp_pose()[0],
                          0.55, rim_radius=sc.rim_radius, object_height=sc.object_height,
                          variation=v)  # fmt: skip
    order = [PHASES.index(p) for _, p in wps]
    assert order == sorted(order) and set(order) == set(range(len(PHASES)))  # each, in turn
    assert all(w.closed for w, p in wps if p != "approach")

    def x_axis(q):
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, q)
        return mat.reshape(3, 3)[:, 0]

    # Upright cup: the gripper's x axis (the held cup's axis) vertical on the carry and return.
    for w, p in wps:
        if p in ("lift", "carry", "return"):
            assert abs(x_axis(w.quat)[2]) == pytest.approx(1.0, abs=1e-9)
    # The tilt turns about the rim point: the TCP keeps its distance from it.
    _, _, rim = mouth_pose(mouth, sc.grasp_height, sc.rim_radius, sc.object_height)
    radius = np.hypot(sc.rim_radius, sc.object_height - sc.grasp_height)
    for w, p in wps:
        if p == "tilt":
            assert np.linalg.norm(w.pos - rim) == pytest.approx(radius, abs=1e-9)
    np.testing.assert_allclose(rim, mouth + [v.rim_gap, 0.0, 0.0], atol=1e-12)


def test_varied_drinks_are_seeded():
    a = varied_drink(np.random.default_rng(1))
    assert a == varied_drink(np.random.default_rng(1))
    assert a != varied_drink(np.random.default_rng(2))
    assert 35.0 <= a.tilt_deg <= 40.0 and 0.08 <= a.lift <= 0.10


def _check(report, log) -> None:
    assert report.problems() == []
    assert report.held and not (report.finger_table or report.arm_person or report.finger_person)
    assert report.min_rim_distance <= 0.03 and report.tilted_at_mouth >= 1.0
    assert report.max_tilt_away <= 10.0 and report.max_person_force <= 5.0
    assert set(log.phase) == set(PHASES)


@pytest.mark.slow
def test_a_scripted_drink_brings_the_cup_to_the_mouth(drink):
    drink.reset(seed=1)
    log = scripted_drink(drink, seed=1)
    _check(drink_report(log), log)


@pytest.mark.slow
def test_a_scripted_drink_with_the_head_forward_elsewhere_on_the_table():
    sim = load_scenario("drink-head-forward")
    sim.reset(seed=2, object_xy=(0.8, -0.7))
    log = scripted_drink(sim, seed=2)
    _check(drink_report(log), log)


@pytest.mark.slow
def test_render_the_drink_scene(tmp_path):
    from sct_sim import cli
    from sct_sim.errors import SctSimError
    from sct_sim.sim.render import render_frame

    try:
        render_frame(load_scenario("drink"), 32, 24, "overview")
    except SctSimError as exc:  # no EGL/OSMesa on this machine
        pytest.skip(str(exc))
    out = tmp_path / "drink.png"
    assert cli.main(["render", "--scenario", "drink", "--out", str(out), "--width", "96",
                     "--height", "72"]) == 0  # fmt: skip
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
