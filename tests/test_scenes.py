"""The MJCF scenes: geometry of docs/design.md §5.1, keyframes, determinism, saved state."""

import mujoco
import numpy as np
import pytest

from sct_sim.errors import InvalidInputError
from sct_sim.sim import SCENARIOS, Simulation, load_scenario


@pytest.fixture(scope="module")
def sims() -> dict[str, Simulation]:
    return {name: load_scenario(name) for name in SCENARIOS}


def _fk(model: mujoco.MjModel, qpos: np.ndarray) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(model, d)
    return d


def test_scenarios_listed():
    # The pick scenarios first (the trials and docs list them in this order), then the drink's.
    assert list(SCENARIOS) == ["cup-edge", "cup-center", "thermos", "drink", "drink-head-forward"]


def test_unknown_scenario_lists_valid_names():
    with pytest.raises(InvalidInputError) as exc:
        load_scenario("cup-top")
    for name in SCENARIOS:
        assert name in str(exc.value)


def test_every_scenario_loads_with_keyframes(sims):
    for sim in sims.values():
        m = sim.model
        assert m.nu == 8 and m.opt.timestep <= 0.002
        assert {m.key(i).name for i in range(m.nkey)} == {"rest", "home"}
        assert m.site("tcp").id >= 0
        assert sim.control_dt >= 0.0 and 1.0 / sim.control_dt >= 100.0


def test_arm_proportions_and_mount(sims):
    m = sims["cup-edge"].model
    d = _fk(m, np.zeros(m.nq))  # arm straight up
    x = {b: d.xpos[m.body(b).id] for b in ("link0", "link2", "link4", "link6", "link7")}
    np.testing.assert_allclose(x["link0"], [0.2, -0.30, 0.70], atol=1e-9)
    assert x["link2"][2] - x["link0"][2] == pytest.approx(0.31, abs=0.005)  # shoulder height
    assert np.linalg.norm(x["link4"] - x["link2"]) == pytest.approx(0.40, abs=0.005)
    assert np.linalg.norm(x["link6"] - x["link4"]) == pytest.approx(0.39, abs=0.005)
    assert np.linalg.norm(x["link7"] - x["link6"]) == pytest.approx(0.078, abs=0.005)


def test_joint_limits_are_lwr4_datasheet(sims):
    m = sims["cup-edge"].model
    deg = {"a1": 170, "a2": 120, "a3": 170, "a4": 120, "a5": 170, "a6": 120, "a7": 170}
    speed = {"a1": 110, "a2": 110, "a3": 128, "a4": 128, "a5": 204, "a6": 184, "a7": 184}
    for j, lim in deg.items():
        np.testing.assert_allclose(m.joint(j).range, np.radians([-lim, lim]), atol=2e-3)
        assert m.joint(j).user[0] == pytest.approx(np.radians(speed[j]), abs=2e-3)


def _pad_gap(model: mujoco.MjModel, finger_q: float) -> float:
    q = model.key_qpos[model.key("home").id].copy()
    for name in ("finger_left", "finger_right"):
        q[model.joint(name).qposadr[0]] = finger_q
    d = _fk(model, q)
    left, right = model.geom("pad_left"), model.geom("pad_right")
    # Pads are boxes; the closing axis is the TCP's y axis.
    y = d.site_xmat[model.site("tcp").id].reshape(3, 3)[:, 1]
    inner_left = d.geom_xpos[left.id] @ y - left.size[1]
    inner_right = d.geom_xpos[right.id] @ y + right.size[1]
    return float(inner_left - inner_right)


def test_gripper_opens_beyond_9cm_and_force_is_limited(sims):
    m = sims["cup-edge"].model
    hi = m.joint("finger_left").range[1]
    assert _pad_gap(m, hi) >= 0.09
    assert _pad_gap(m, 0.0) < 0.06  # closes on a cup
    grip = m.actuator("gripper")
    assert grip.forcelimited and 40 <= grip.forcerange[1] * 0.5 <= 70  # per finger (coef 0.5)
    for pad in ("pad_left", "pad_right"):
        g = m.geom(pad)
        assert 1.5 <= g.friction[0] <= 2.0 and g.condim in (4, 6)


def test_table_and_objects(sims):
    m = sims["cup-edge"].model
    top = m.geom("table_top")
    assert top.pos[2] + top.size[2] == pytest.approx(0.72, abs=1e-6)
    assert top.pos[0] - top.size[0] == pytest.approx(0.55, abs=1e-6)
    cup = m.geom("object_col")
    assert 0.035 <= cup.size[0] <= 0.04 and cup.size[1] * 2 == pytest.approx(0.10)
    assert m.body_subtreemass[m.body("object").id] == pytest.approx(0.2)
    x_edge = sims["cup-edge"].object_pose()[0][0]
    assert 0.05 <= x_edge - 0.55 <= 0.15
    d = sims["cup-center"].object_pose()[0] - sims["cup-edge"].object_pose()[0]
    assert d[0] == pytest.approx(0.25, abs=0.03) and abs(d[1]) < 0.03

    t = sims["thermos"].model
    foot, body = t.geom("object_foot_col"), t.geom("object_col")
    height = body.pos[2] + body.size[1]
    assert height == pytest.approx(0.25, abs=0.01)
    assert foot.pos[2] + foot.size[1] == pytest.approx(0.12, abs=0.01)
    gap_open = _pad_gap(t, t.joint("finger_left").range[1])
    assert 2 * foot.size[0] > gap_open > 2 * body.size[0]  # foot does not fit, body does


def test_rest_pose_is_raised_in_front_of_the_user(sims):
    for name, sim in sims.items():
        sim.reset(seed=0, start_jitter=False)
        pos, _ = sim.tcp_pose()
        assert 0.72 - 0.05 < pos[2] < 0.72, name  # just below the table top's height
        assert pos[0] < 0.55 - 0.1, name  # well in front of the near edge
        c = sim.contacts()
        assert not (c.arm_table or c.arm_wheelchair or c.finger_table or c.finger_wheelchair), name


def test_reset_is_deterministic_and_seeded(sims):
    sim = sims["cup-edge"]
    sim.reset(seed=3)
    a = sim.state()
    sim.reset(seed=3)
    np.testing.assert_array_equal(sim.state(), a)
    sim.reset(seed=4)
    assert not np.array_equal(sim.state(), a)
    sim.reset(seed=0, object_xy=(0.7, -0.6))
    np.testing.assert_allclose(sim.object_pose()[0][:2], [0.7, -0.6])
    with pytest.raises(InvalidInputError):
        sim.reset(object_xy=(np.nan, 0.0))


def test_state_round_trip_replays_exactly(sims):
    sim = sims["cup-edge"]
    sim.reset(seed=1)
    target = sim.tcp_pose()[0] + [0.05, 0.0, 0.08]
    quat = sim.tcp_pose()[1]
    for _ in range(20):
        sim.step(target, quat, gripper=0.5)
    saved = sim.state()
    assert saved.shape == (sim.state_size,)
    # Observations after a step belong to the state reached, as after restoring it.
    tcp, contacts = sim.tcp_pose()[0], sim.contacts()
    sim.set_state(saved)
    np.testing.assert_array_equal(sim.tcp_pose()[0], tcp)
    assert sim.contacts() == contacts
    for _ in range(30):
        sim.step(target, quat, gripper=True)
    after = sim.state()
    sim.reset(seed=9)
    sim.set_state(saved)
    for _ in range(30):
        sim.step(target, quat, gripper=True)
    np.testing.assert_array_equal(sim.state(), after)
    with pytest.raises(InvalidInputError):
        sim.set_state(saved[:-1])


@pytest.mark.slow
def test_render_command_writes_a_picture(tmp_path):
    from sct_sim import cli
    from sct_sim.errors import SctSimError
    from sct_sim.sim.render import render_frame

    sim = load_scenario("cup-edge")
    try:
        image = render_frame(sim, 160, 120, "overview")
    except SctSimError as exc:  # no EGL/OSMesa on this machine
        pytest.skip(str(exc))
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert image.std() > 10  # a scene, not a blank frame
    out = tmp_path / "f.png"
    assert cli.main(["render", "--scenario", "thermos", "--out", str(out), "--width", "96",
                     "--height", "72", "--camera", "side"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert cli.main(["render", "--scenario", "cup-edge", "--out", str(out), "--camera", "x"]) == 2


def test_tilt_matches_an_independent_rotation(sims):
    from scipy.spatial.transform import Rotation

    sim = sims["cup-center"]
    rng = np.random.default_rng(0)
    a = sim.model.joint("object").qposadr[0]
    for rot in Rotation.random(5, random_state=rng.integers(1 << 30)):
        sim.reset(seed=0)
        sim.data.qpos[a + 3 : a + 7] = rot.as_quat(scalar_first=True)  # test-only write
        expected = np.degrees(np.arccos(np.clip(rot.apply([0, 0, 1])[2], -1, 1)))
        assert sim.tilt_deg() == pytest.approx(expected, abs=1e-9)
    sim.reset(seed=0)
    assert sim.tilt_deg() == pytest.approx(0.0, abs=1e-9)
    assert sim.lift_height() == 0.0


def test_gripper_into_the_table_is_a_finger_contact(sims):
    """The IK keeps the arm links off the table but not the gripper: that is the SCT's job."""
    sim = sims["cup-center"]
    sim.reset(seed=0, object_xy=(1.25, -0.95), keyframe="home", start_jitter=False)
    pos, quat = sim.tcp_pose()
    seen_finger = seen_arm = False
    for _ in range(150):
        sim.step(pos - np.array([0.0, 0.0, 0.3]), quat)
        c = sim.contacts()
        seen_finger |= c.finger_table
        seen_arm |= c.arm_table
    assert seen_finger and not seen_arm
    assert sim.tcp_pose()[0][2] > 0.72  # the table stopped it
