"""The mink controller: step response, limits, saturation, instability detection."""

import json

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from sct_sim import cli
from sct_sim.errors import InvalidInputError
from sct_sim.sim import ARM_JOINTS, Simulation, SimUnstable, load_scenario

#: Object placement for the tracking tests: far on the table, out of the arm's way.
FAR = (1.25, -0.95)


def _limits(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = sim.model
    rng = np.array([m.joint(j).range for j in ARM_JOINTS])
    speed = np.array([m.joint(j).user[0] for j in ARM_JOINTS])
    return rng[:, 0], rng[:, 1], speed


def _track(sim: Simulation, pos, quat, seconds: float) -> list[float]:
    """Step toward a fixed target; assert limits every tick; return the position errors."""
    lo, hi, speed = _limits(sim)
    errors = []
    for _ in range(int(round(seconds / sim.control_dt))):
        sim.step(pos, quat)
        q, v = sim.joint_positions(), sim.joint_velocities()
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
        assert np.all(q >= lo) and np.all(q <= hi)
        assert np.all(np.abs(v) <= speed)
        errors.append(float(np.linalg.norm(sim.tcp_pose()[0] - pos)))
    return errors


@pytest.mark.parametrize(
    "step", [(0.1, 0, 0), (-0.1, 0, 0), (0, 0.1, 0), (0, -0.1, 0), (0, 0, 0.1), (0, 0, -0.1)]
)
def test_10cm_step_within_2mm_in_1_5s(sim, step):
    sim.reset(seed=0, object_xy=FAR, keyframe="home", start_jitter=False)
    pos, quat = sim.tcp_pose()
    target = pos + np.array(step)
    errors = _track(sim, target, quat, 1.5)
    assert errors[-1] < 0.002
    # Orientation is held while moving.
    err = (Rotation.from_quat(sim.tcp_pose()[1], scalar_first=True).inv()
           * Rotation.from_quat(quat, scalar_first=True))
    assert err.magnitude() < np.radians(1.0)


@settings(max_examples=6, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1))
def test_random_reachable_targets_respect_limits(sim, seed):
    rng = np.random.default_rng(seed)
    m = sim.model
    home = m.key_qpos[sim.home_key].copy()
    # A reachable pose: forward kinematics of a configuration near home, well inside the joint
    # ranges and with the whole arm clear of the table top (z = 0.72).
    q = home.copy()
    q[:7] += rng.uniform(-0.3, 0.3, size=7)
    lo, hi, _ = _limits(sim)
    assume(np.all(q[:7] > lo + 0.1) and np.all(q[:7] < hi - 0.1))
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    arm = [m.body(f"link{i}").id for i in range(3, 8)]
    assume(np.all(d.xpos[arm, 2] > 0.82))
    tcp = m.site("tcp").id
    pos = d.site_xpos[tcp].copy()
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, d.site_xmat[tcp])
    assume(pos[2] > 0.80)
    sim.reset(seed=seed % 1000, object_xy=FAR, keyframe="home")
    errors = _track(sim, pos, quat, 2.5)
    assert errors[-1] < 0.005


def test_unreachable_target_saturates_smoothly(sim):
    sim.reset(seed=0, object_xy=FAR, keyframe="home", start_jitter=False)
    start = sim.tcp_pose()[0]
    target = np.array([2.5, -2.0, 1.5])
    _track(sim, target, sim.tcp_pose()[1], 3.0)
    end = sim.tcp_pose()[0]
    # It went as far as it could toward the target: the arm is (nearly) stretched out.
    assert np.linalg.norm(target - end) < np.linalg.norm(target - start) - 0.2
    shoulder = sim.data.xpos[sim.model.body("link2").id]
    wrist = sim.data.xpos[sim.model.body("link6").id]
    assert np.linalg.norm(wrist - shoulder) > 0.95 * (0.40 + 0.39)
    # ...and it creeps at most slowly there, without oscillating.
    before = end.copy()
    _track(sim, target, sim.tcp_pose()[1], 0.5)
    assert np.linalg.norm(sim.tcp_pose()[0] - before) < 0.05


def test_target_step_is_clamped_toward_the_target(sim):
    """Independent check of the per-tick clamp with scipy's slerp."""
    sim.reset(seed=0, object_xy=FAR, keyframe="home", start_jitter=False)
    c = sim.controller
    pos, quat = c.tcp_pose()
    far_pos = pos + np.array([0.3, -0.4, 0.0])
    far_rot = Rotation.from_quat(quat, scalar_first=True) * Rotation.from_euler("x", 1.0)
    goal_pos, goal_quat = c.clamp_target(far_pos, far_rot.as_quat(scalar_first=True))
    step = c.max_linear_speed * c.dt
    np.testing.assert_allclose(goal_pos, pos + np.array([0.6, -0.8, 0.0]) * step, atol=1e-12)
    max_angle = c.max_angular_speed * c.dt
    start = Rotation.from_quat(quat, scalar_first=True)
    expected = Slerp([0, 1], Rotation.concatenate([start, far_rot]))(max_angle / 1.0)
    assert 0 < max_angle < 1.0
    got = Rotation.from_quat(goal_quat, scalar_first=True)
    assert (expected.inv() * got).magnitude() < 1e-9
    near_pos, near_quat = c.clamp_target(pos + 1e-4, quat)
    np.testing.assert_allclose(near_pos, pos + 1e-4, atol=1e-15)
    # -q is the same rotation as q: no rotation is commanded (shortest way).
    _, same = c.clamp_target(pos, -quat)
    rel = Rotation.from_quat(same, scalar_first=True).inv() * start
    assert rel.magnitude() < 1e-9


def test_ik_runs_on_its_own_data(sim):
    speed = _limits(sim)[2]
    assert sim.controller.configuration.data is not sim.data
    assert sim.controller.model.nq == 7
    sim.reset(seed=0, object_xy=FAR, keyframe="home", start_jitter=False)
    # The IK never goes further than sync_tolerance from the measured arm, even when blocked.
    pos, quat = sim.tcp_pose()
    for _ in range(100):
        sim.step(pos - np.array([0, 0, 0.5]), quat)  # pushes into the table
        gap = np.abs(sim.controller.q - sim.joint_positions()).max()
        # Clipped to sync_tolerance before the IK step, plus at most one step of motion.
        assert gap <= sim.controller.sync_tolerance + speed.max() * sim.control_dt


def test_bad_targets_rejected(sim):
    sim.reset()
    pos, quat = sim.tcp_pose()
    with pytest.raises(InvalidInputError):
        sim.step([np.nan, 0, 0], quat)
    with pytest.raises(InvalidInputError):
        sim.step(pos, [0, 0, 0, 0])
    with pytest.raises(InvalidInputError):
        sim.step(pos, quat, gripper=1.5)


def test_instability_is_reported_not_crashed():
    sim = load_scenario("cup-edge")
    pos, quat = sim.tcp_pose()
    sim.step(pos, quat)
    # A huge force on the cup makes the accelerations blow up.
    sim.data.xfrc_applied[sim.model.body("object").id, :3] = 1e30
    with pytest.raises(SimUnstable):
        for _ in range(10):
            sim.step(pos, quat)
    assert sim.unstable
    with pytest.raises(SimUnstable):
        sim.step(pos, quat)
    sim.data.xfrc_applied[:] = 0.0
    sim.reset()
    assert not sim.unstable
    sim.step(pos, quat)


def test_bench_sim_reports_both_rates(tmp_path):
    out = tmp_path / "bench.json"
    assert cli.main(["bench", "sim", "--quick", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["bare_rtf"] > 0 and r["controlled_rtf"] > 0
    assert r["physics_hz"] >= 500 and r["control_hz"] >= 100
    assert 0 < r["ratio"] < 2  # a median of per-round ratios, near controlled / bare


def _mink_step(c, q: np.ndarray) -> np.ndarray:
    """The same tick's joint velocity from mink's own QP (tasks and limits as the controller's
    docstring names them), solved by qpsolvers: the independent computation."""
    import mink

    from sct_sim.sim import controller as ik

    m = c.model
    cfg = mink.Configuration(m, q)
    posture = mink.PostureTask(m, cost=c.posture_cost)
    posture.set_target(c.posture)
    speeds = {j: float(v) for j, v in zip(ARM_JOINTS, c.max_joint_speed, strict=True)}
    limits = [
        mink.ConfigurationLimit(
            m, gain=ik.LIMIT_GAIN, min_distance_from_limits=ik.JOINT_LIMIT_MARGIN
        ),
        mink.VelocityLimit(m, speeds),
        mink.CollisionAvoidanceLimit(
            m,
            [
                (list(ik.ARM_TABLE_GEOMS), list(ik.TABLE_GEOMS)),
                (list(ik.ARM_CHAIR_GEOMS), list(ik.CHAIR_GEOMS)),
            ],
            gain=ik.LIMIT_GAIN,
            minimum_distance_from_collisions=ik.COLLISION_MIN_DISTANCE,
            collision_detection_distance=ik.COLLISION_DETECTION,
        ),
    ]
    return mink.solve_ik(
        cfg, [c.frame_task, posture], c.dt, solver="daqp", damping=ik.DAMPING, limits=limits
    )


def test_the_ik_solves_minks_qp_near_the_table_and_the_limits(sim):
    """Configurations near home, pressed toward the table, near joint limits: the controller's
    QP (simple bounds, rows only for near pairs) has mink's solution."""
    import mink

    c = sim.controller
    m = c.model
    rng = np.random.default_rng(3)
    lo, hi = m.jnt_range[:7].T
    home = c.posture
    tcp = m.site("tcp").id
    near_rows = at_bound = 0
    for k in range(40):
        for _ in range(500):  # every other sample has an arm link near the table or chair
            q = np.clip(home + rng.uniform(-0.8, 0.8, 7), lo + 0.02, hi - 0.02)
            if k % 4 == 0:  # on a joint's margin
                j = rng.integers(7)
                q[j] = hi[j] - 0.031 if rng.random() < 0.5 else lo[j] + 0.031
            c.reset(q)
            if k % 2 or len(c.collisions.rows(c.configuration.data, c.dt)[1]):
                break
        pos = c.configuration.data.site_xpos[tcp] + rng.normal(0, 0.05, 3)
        pos[2] -= rng.uniform(0, 0.3)  # pressed down toward the table
        quat = rng.normal(size=4)
        c._goal[:] = np.concatenate([quat / np.linalg.norm(quat), pos])  # the QP's target
        c.frame_task.set_target(mink.SE3(c._goal.copy()))  # mink's, for the reference
        near_rows += len(c.collisions.rows(c.configuration.data, c.dt)[1]) > 0
        # The controller's FrameTask residual is the FrameTask's own, bit for bit.
        for ours, minks in zip(c._frame_residual(),
                               c.frame_task.compute_qp_residual(c.configuration), strict=True):
            assert np.array_equal(ours, minks)
        v = c._solve()
        expected = _mink_step(c, q)
        np.testing.assert_allclose(v, expected, atol=1e-7 * (1 + np.abs(expected).max()))
        at_bound += bool(np.any(np.isclose(np.abs(v * c.dt), c.max_joint_speed * c.dt)))
    assert near_rows >= 20 and at_bound >= 5  # the rows and the bounds were exercised


def test_the_near_pairs_include_every_pair_within_detection(sim):
    """The cheap test never drops a pair that MuJoCo's exact distance puts within reach."""
    c = sim.controller
    m, d = c.model, c.configuration.data
    rng = np.random.default_rng(5)
    lo, hi = m.jnt_range[:7].T
    dropped = kept_far = 0
    for _ in range(300):
        c.reset(rng.uniform(lo, hi))
        near = set(c.collisions.candidates(d))
        for k, (a, b) in enumerate(c.collisions.pairs):
            dist = mujoco.mj_geomDistance(m, d, a, b, c.collisions.detection, None)
            if dist < c.collisions.detection:
                dropped += k not in near
            else:
                kept_far += k in near
    assert dropped == 0
    assert kept_far < 300 * len(c.collisions.pairs) / 2  # and it drops most far pairs


def test_a_step_is_mj_step_then_a_forward_pass_bit_for_bit():
    """The physics of a tick, one position and one acceleration stage cheaper, computes exactly
    what mj_step over the substeps and a closing mj_forward do, contacts, grasp and (when
    asked for) contact forces included."""
    from sct_sim.sim.scripted import densify, pick_waypoints

    sim = load_scenario("cup-edge")
    m = sim.model
    ref = mujoco.MjData(m)
    mujoco.mj_copyData(ref, m, sim.data)
    start = sim.tcp_pose()
    pos, quat, closed = densify(
        pick_waypoints(sim.object_pose()[0], sim.scenario.grasp_height), sim.control_dt, *start
    )
    for k in range(len(pos)):
        sim.step(pos[k], quat[k], bool(closed[k]))
        ref.ctrl[:] = sim.data.ctrl
        mujoco.mj_step(m, ref, nstep=sim.n_substeps)
        mujoco.mj_forward(m, ref)
        assert np.array_equal(sim.data.qpos, ref.qpos) and np.array_equal(sim.data.qvel, ref.qvel)
        assert np.array_equal(sim.data.qacc_warmstart, ref.qacc_warmstart)
        if k % 50 == 0:  # the forces, computed when asked for, are the forward pass's too
            sim.compute_forces()
            assert np.array_equal(sim.data.efc_force, ref.efc_force)
            assert np.array_equal(sim.data.qacc, ref.qacc)
    assert sim.grasped()
    sim.compute_forces()
    assert np.array_equal(sim.data.efc_force, ref.efc_force)


def test_a_posture_that_is_not_seven_finite_angles_is_refused(sim):
    """The QP's terms are compiled without bounds checks: a posture of another length would be
    read past its end."""
    c = sim.controller
    before = c.posture.copy()
    for bad in (np.zeros(3), np.zeros(8), np.full(7, np.nan)):
        with pytest.raises(InvalidInputError, match=r"^posture: expected 7 finite joint angles"):
            c.posture = bad
    np.testing.assert_array_equal(c.posture, before)
