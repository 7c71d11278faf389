"""The hand-coded tilt state, the drink's transitions, the skills table, the mode-switching
baseline and the drinking judge, each on stand-ins (no simulator)."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sct_sim.errors import InvalidInputError
from sct_sim.sct import DirectTeleop, Reached, TiltedAndBack, TiltState, skill_for
from sct_sim.sct.sct_file import state_from_dict
from sct_sim.sct.template import SharedControlTemplate
from sct_sim.sct.tilt import TiltMotion
from sct_sim.sct.transitions import LiftedAndHeld, UserTrigger, transition_from_dict
from sct_sim.trials.drink_judge import DrinkJudge, DrinkSample


class World:
    """A stand-in: a cup of rim radius r and height h standing at ``obj``, a mouth site."""

    def __init__(self, mouth=(0.0, 0.0, 1.1), obj=(0.05, 0.0, 1.0), r=0.04, h=0.1):
        self.time = 0.0
        self.mouth = np.array(mouth, float)
        self.obj = np.array(obj, float)
        self.r, self.h = r, h
        self.holding = True
        self.tilt = 0.0
        self.rim_far = None  # overrides rim_distance when set

    def site_pos(self, name):
        assert name == "mouth"
        return self.mouth.copy()

    def object_pose(self):
        return self.obj.copy(), np.array([1.0, 0, 0, 0])

    def rim_point(self, toward):
        top = self.obj + [0, 0, self.h]
        d = np.asarray(toward, float) - top
        d[2] = 0
        return top + self.r * d / np.linalg.norm(d)

    def rim_distance(self, site):
        if self.rim_far is not None:
            return self.rim_far
        return float(np.linalg.norm(self.site_pos(site) - self.rim_point(self.mouth)))

    def grasped(self):
        return self.holding

    def tilt_deg(self):
        return self.tilt

    def lift_height(self):
        return 0.1


def _run(condition, world, samples, dt=0.01):
    """Feed a condition (tilt, grasped, distance) per tick; the time it fired, or None."""
    memo = None
    for tilt, held, dist in samples:
        world.time += dt
        world.tilt, world.holding, world.rim_far = tilt, held, dist
        fired, memo = condition.check(world, False, memo)
        if fired:
            return round(world.time, 6)
    return None


def test_reached_fires_after_the_hold_and_a_break_restarts_it():
    c = Reached("mouth", radius=0.03, hold_s=0.5)
    near, far = (0.0, True, 0.02), (0.0, True, 0.05)
    # Held since the first sample near (t = 0.01): 0.5 s later is the 51st.
    assert _run(c, World(), [near] * 50) is None
    assert _run(c, World(), [near] * 51) == 0.51
    assert _run(c, World(), [near] * 30 + [far] + [near] * 50) is None
    assert _run(c, World(), [(0.0, False, 0.02)] * 100) is None  # nothing held


def test_tilted_fires_only_once_held_and_back_upright():
    c = TiltedAndBack(angle_deg=30, hold_s=1.0, upright_deg=5)
    tipped, mid, upright = (35, True, 0), (20, True, 0), (3, True, 0)
    assert _run(c, World(), [tipped] * 101 + [upright]) == 1.02
    assert _run(c, World(), [tipped] * 100 + [upright] * 10) is None  # not held long enough
    assert _run(c, World(), [tipped] * 101 + [mid] * 50) is None  # not back upright
    assert _run(c, World(), [tipped] * 60 + [mid] + [tipped] * 60 + [upright]) is None
    assert _run(c, World(), [tipped] * 101 + [(3, False, 0)]) is None  # dropped


@pytest.mark.parametrize("condition", [
    UserTrigger(), LiftedAndHeld(0.1, 1.0), Reached("mouth", 0.03, 0.5),
    TiltedAndBack(30.0, 1.0, 5.0),
])
def test_conditions_round_trip_through_their_file_form(condition):
    d = json.loads(json.dumps(condition.to_dict()))
    assert transition_from_dict(d, "t") == condition


@pytest.mark.parametrize("d, message", [
    ({"type": "fly"}, r"^t\.type: unknown transition 'fly'; known: user_trigger, lifted, "),
    ({"type": "reached", "site": "mouth", "radius": 0.03}, r"missing entry 't\.hold_s'"),
    ({"type": "reached", "site": "", "radius": 0.03, "hold_s": 1}, "site name"),
    ({"type": "tilted", "angle_deg": 30, "hold_s": 1, "upright_deg": 40}, "upright_deg <"),
    ({"type": "lifted", "height": True, "hold_s": 1}, "finite numbers"),
    ({"type": "reached", "site": "m", "radius": float("nan"), "hold_s": 1}, "finite"),
])
def test_bad_conditions_give_one_line_errors(d, message):
    with pytest.raises(InvalidInputError, match=message) as info:
        transition_from_dict(d, "t")
    assert "\n" not in str(info.value)


def _angle_between(q1, q2):
    """Angle of the rotation between two (w, x, y, z) quaternions, degrees (independent of
    the code under test: the dot product of unit quaternions)."""
    return np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(q1, q2))))))


def test_tilt_turns_about_the_rim_toward_the_mouth():
    world = World()
    state = TiltState("tilt")
    start = world.obj + [0, 0, 0.055]
    q0 = np.array([0.5, 0.5, 0.5, 0.5])
    motion = TiltMotion(state, world, start, q0)
    pivot = world.rim_point(world.mouth)
    np.testing.assert_allclose(motion.pivot, pivot)
    u = np.array([-1.0, 0, 0])  # the default mapping: pull back tilts
    for _ in range(100):  # 1 s at 30 deg/s
        pos, quat = motion.move(u, 0.01)
    assert motion.angle_deg == pytest.approx(30.0)
    # The pivot stays put: the TCP keeps its distance to it, the rotation is the angle.
    assert np.linalg.norm(pos - pivot) == pytest.approx(np.linalg.norm(start - pivot))
    assert _angle_between(quat, q0) == pytest.approx(30.0, abs=1e-6)
    # The object's top tips toward the mouth: its axis gains a component toward it.
    axis = Rotation.from_rotvec(np.radians(30) * motion.axis).apply([0, 0, 1])
    toward = world.mouth - world.obj
    toward[2] = 0
    assert axis @ toward > 0.0
    # Tilting back returns exactly to the start, and goes at most upright_deg past it.
    for _ in range(100):
        pos, quat = motion.move(-u, 0.01)
    assert motion.angle_deg == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(pos, start, atol=1e-9)
    for _ in range(200):
        motion.move(-u, 0.01)
    assert motion.angle_deg == -state.upright_deg


def test_tilt_is_limited_away_from_the_mouth_and_ignored_without_a_grasp():
    world = World()
    state = TiltState("tilt", upright_deg=10.0, region_m=0.05)
    motion = TiltMotion(state, world, world.obj + [0, 0, 0.055], np.array([1.0, 0, 0, 0]))
    world.rim_far = 0.2
    for _ in range(200):
        motion.move(np.array([-1.0, 0, 0]), 0.01)
    assert motion.angle_deg == pytest.approx(10.0)
    world.rim_far = None
    world.holding = False
    motion.move(np.array([-1.0, 0, 0]), 0.01)
    assert motion.angle_deg == pytest.approx(10.0) and not motion.held
    world.holding = True
    for _ in range(1000):
        motion.move(np.array([-1.0, 0, 0]), 0.01)
    assert motion.angle_deg == state.max_deg


def test_tilt_state_round_trips_and_bad_entries_are_named():
    state = TiltState("tilt", Reached("mouth", 0.03, 0.5), axis=2, direction=1.0)
    d = json.loads(json.dumps(state.to_dict()))
    assert state_from_dict(d, "states[3]") == state
    bad = dict(d, input_mapping={"type": "tilt", "axis": 5, "direction": 1, "rate_dps": 30,
                                 "max_deg": 60})
    with pytest.raises(InvalidInputError, match=r"states\[3\]: .*axis must be 0, 1 or 2"):
        state_from_dict(bad, "states[3]")
    with pytest.raises(InvalidInputError, match=r"states\[3\]\.kind: must be"):
        state_from_dict(dict(d, kind="juggle"), "states[3]")
    no_rate = dict(d, input_mapping={k: v for k, v in d["input_mapping"].items()
                                     if k != "rate_dps"})
    with pytest.raises(InvalidInputError, match=r"missing entry 'states\[3\]\.input_mapping\."
                                                 r"rate_dps'"):
        state_from_dict(no_rate, "states[3]")


def test_a_learned_state_with_another_input_mapping_is_refused(tmp_path):
    from sct_sim.resources import DEFAULT_SCT

    d = json.loads(DEFAULT_SCT.read_text())
    d["states"][0]["input_mapping"] = {"type": "velocity-squared"}
    with pytest.raises(InvalidInputError, match=r"states\[0\]\.input_mapping"):
        SharedControlTemplate.from_dict(d)


def test_the_skill_comes_from_the_phase_labels():
    assert skill_for(("approach", "lift")).name == "pick"
    assert skill_for(("lift", "approach")).name == "pick"  # the labels' order is free
    assert skill_for(("approach", "lift", "carry", "tilt", "return")).name == "drink"
    with pytest.raises(InvalidInputError, match="no skill's states .*pick: approach, lift"):
        skill_for(("approach", "carry"))


class Arm:
    """A stand-in for the simulation: records the targets it is sent."""

    control_dt = 0.01
    time = 0.0

    def __init__(self):
        self.sent = []

    def tcp_pose(self):
        return np.array([0.5, 0.0, 0.8]), np.array([1.0, 0, 0, 0])

    def step(self, pos, quat, closed):
        self.sent.append((np.array(pos), np.array(quat), closed))


def test_mode_switching_turns_the_stick_into_rotations_about_the_tcp():
    arm = Arm()
    teleop = DirectTeleop(arm, np.array([1.0, 0, 0, 0]), v_max=0.1,
                          angular_speed=np.radians(30))
    teleop.tick([1.0, 0, 0])
    np.testing.assert_allclose(arm.sent[-1][0], [0.501, 0, 0.8])
    teleop.tick([0, 0, 0], switch=True)
    assert teleop.mode == "rotation" and teleop.switches == 1
    for _ in range(100):
        teleop.tick([0, 0, 1.0])
    pos, quat, _ = arm.sent[-1]
    np.testing.assert_allclose(pos, [0.501, 0, 0.8])  # the TCP stays where it is
    assert _angle_between(quat, [1.0, 0, 0, 0]) == pytest.approx(30.0, abs=1e-6)
    np.testing.assert_allclose(Rotation.from_quat(quat[[1, 2, 3, 0]]).as_rotvec(),
                               [0, 0, np.radians(30)], atol=1e-9)  # about world z
    teleop.tick([0, 0, 0], switch=True)
    teleop.tick([0, 1.0, 0])
    assert teleop.mode == "translation"
    np.testing.assert_allclose(arm.sent[-1][0], [0.501, 0.001, 0.8])


def _judge(samples, time_limit=60.0):
    judge = DrinkJudge(time_limit)
    for k, (lift, held, tilt, rim, force) in enumerate(samples):
        out = judge.update(DrinkSample(0.01 * (k + 1), lift, held, tilt, rim, force, False))
        if out is not None:
            return out
    return None


UP, SIP, BACK = (0.1, True, 2, 0.2, 0), (0.1, True, 35, 0.02, 1.0), (0.1, True, 3, 0.15, 0)


def test_drink_judge_success_needs_the_sip_and_the_way_back():
    out = _judge([UP] * 50 + [SIP] * 101 + [BACK] * 51)
    assert out.success and out.time == pytest.approx(2.02)
    assert _judge([UP] * 50 + [SIP] * 100 + [BACK] * 100) is None  # too short a sip
    assert _judge([UP] * 50 + [BACK] * 100) is None  # never drunk


@pytest.mark.parametrize("bad, reason", [
    ((0.1, True, 25, 0.2, 0), "spilled"),
    ((0.1, True, 35, 0.02, 6.0), "face_contact"),
    ((0.1, False, 2, 0.2, 0), "dropped"),
])
def test_drink_judge_names_the_failures(bad, reason):
    out = _judge([UP] * 50 + [bad] * 30)
    assert not out.success and out.reason == reason


def test_drink_judge_times_out():
    out = _judge([UP] * 200, time_limit=1.0)
    assert out.reason == "timeout" and out.time == pytest.approx(1.0)


@pytest.mark.parametrize("change, message", [
    ({"kind": [1]}, r"states\[3\]\.kind: must be"),
    ({"input_mapping": {"type": "tilt", "axis": 1.0, "direction": -1, "rate_dps": 30,
                        "max_deg": 45}}, "axis must be 0, 1 or 2"),
    ({"input_mapping": {"type": "tilt", "axis": 0, "direction": True, "rate_dps": 30,
                        "max_deg": 45}}, "direction must be"),
    ({"input_mapping": {"type": "tilt", "axis": 0, "direction": -1, "rate_dps": 30,
                        "max_deg": 25}}, "could never hand over"),
    ({"transition": {"type": "tilted", "angle_deg": 30, "hold_s": 10 ** 400,
                     "upright_deg": 5}}, "finite numbers within"),
    ({"gripper": "open"}, r"states\[3\]\.gripper: a tilt state holds the object"),
])
def test_corrupt_tilt_entries_are_named_in_one_line(change, message):
    d = dict(TiltState("tilt", max_deg=45.0).to_dict(), **change)
    with pytest.raises(InvalidInputError, match=message) as info:
        state_from_dict(d, "states[3]")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kwargs", [{"leash_m": -0.03}, {"leash_m": float("nan")},
                                    {"angular_speed": float("nan")}, {"v_max": 0.0}])
def test_direct_teleop_refuses_bad_settings(kwargs):
    with pytest.raises(InvalidInputError, match="must be a finite number > 0"):
        DirectTeleop(Arm(), np.array([1.0, 0, 0, 0]), **kwargs)
