"""The learned pick SCT: constraints that hold the demonstrations, a runtime that keeps the
target inside them, transitions, a goal-seeking pick, and the SCT file."""

import json

import numpy as np
import pytest

from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.learning import NullSpaceAction
from sct_sim.sct import Runtime, SharedControlTemplate, learn_sct
from sct_sim.sim import load_scenario
from sct_sim.sim.recording import record_scripted_demos

SHOULDER = np.array([0.2, -0.30, 0.70 + 0.31])  # arm base + shoulder height (docs/design.md §5.1)
REACH = 0.40 + 0.39 + 0.08 + 0.15  # upper arm + forearm + flange + gripper to TCP, generous


@pytest.fixture(scope="module")
def demos():
    return record_scripted_demos(load_scenario("cup-edge"), n=5, seed=0)


@pytest.fixture(scope="module")
def sct_file(demos, tmp_path_factory):
    path = tmp_path_factory.mktemp("sct") / "pick.json"
    learn_sct(demos, source="test").save(path)
    return path


@pytest.fixture
def sct(sct_file):
    return SharedControlTemplate.load(sct_file)


@pytest.fixture
def sim():
    return load_scenario("cup-edge")


def test_cylinders_contain_the_demonstrations(demos, sct):
    for phase, state in enumerate(sct.states):
        inside, total = 0, 0
        for demo in demos.demos:
            seg = demo.segment(phase)
            path = demo.tcp_pos[seg] - demo.object_pose[seg.start, :3]
            inside += int(np.count_nonzero(state.constraint.contains(path)))
            total += len(path)
        assert inside / total >= 0.95, f"{state.name}: {inside}/{total} demo samples inside"


def test_approach_funnels_toward_the_grasp(sct):
    """Wide far from the object, narrow at the grasp (the demonstrations agree there)."""
    axes = sct.state("approach").constraint.semi_axes
    assert axes[:10].mean() > 2.0 * axes[-10:].mean()
    end = sct.state("approach").constraint.centers[-1]
    np.testing.assert_allclose(end, [0.0, 0.0, 0.055], atol=0.01)


@pytest.mark.slow
def test_random_commands_stay_inside_constraint_and_reach(sct, sim):
    rng = np.random.default_rng(1)
    rt = Runtime(sim, sct)
    u = np.zeros(3)
    joined = None
    for k in range(10_000):
        if k % 25 == 0:  # piecewise-constant commands explore the whole cylinder
            u = rng.uniform(-1.5, 1.5, 3)  # beyond [-1, 1]: clipped
        before, entering = rt.target.copy(), rt.entering
        rt.tick(u)
        if entering:  # drawn in, but never faster than the command
            step = np.linalg.norm(rt.target - before)
            assert step <= sct.v_max * sim.control_dt * np.sqrt(3) + 1e-12, f"tick {k}: too fast"
        cyl = rt.constraint
        if not rt.entering and joined is None:
            joined = k
        if joined is not None:  # once in, the target never leaves
            assert cyl.contains(rt.target, tol=1e-9), f"tick {k}: target left the constraint"
        assert np.linalg.norm(rt.target - SHOULDER) < REACH
    assert joined is not None and joined < 500, "random pushes never brought the target in"
    np.testing.assert_allclose(cyl.project(rt.target), rt.target, atol=1e-9)


def test_zero_command_holds_still(sct, sim):
    rt = Runtime(sim, sct)
    for _ in range(50):
        rt.tick([0.5, 0.2, 0.8])
    target = rt.target.copy()
    quat = rt.target_quat.copy()
    for _ in range(100):
        rt.tick(np.zeros(3))
    np.testing.assert_array_equal(rt.target, target)
    np.testing.assert_array_equal(rt.target_quat, quat)


def test_bad_commands_are_rejected_without_moving(sct, sim):
    rt = Runtime(sim, sct)
    target, t = rt.target.copy(), sim.time
    for bad in ([np.nan, 0, 0], [0, np.inf, 0], [1, 2], "up"):
        with pytest.raises(InvalidInputError, match="joystick command"):
            rt.tick(bad)
    np.testing.assert_array_equal(rt.target, target)
    assert sim.time == t


def test_trigger_moves_approach_to_lift(sct, sim):
    rt = Runtime(sim, sct)
    rt.tick(np.zeros(3))
    assert rt.state.name == "approach"
    rt.tick(np.zeros(3), trigger=True)
    assert rt.state.name == "lift" and rt.events[0][1:] == ("approach", "lift")
    assert rt.constraint.contains(rt.target, tol=1e-9)


def test_lift_starts_where_the_approach_ended_and_holds_still_while_the_gripper_closes(sct, sim):
    rt = Runtime(sim, sct)
    assert [st.anchor for st in sct.states] == ["object", "entry"]
    for _ in range(30):
        rt.tick([0.0, 0.0, 1.0])
    grasp_at = rt.target.copy()
    rt.tick(np.zeros(3), trigger=True)
    assert rt.state.name == "lift"
    # "entry": the lift directrix starts at the target the approach ended with, wherever
    # that was (a grasp made higher lifts from there); an "object" state would start at the
    # learned offset from the object.
    np.testing.assert_allclose(rt.constraint.centers[0], grasp_at, atol=1e-12)
    entered, up = sim.time, [0.0, 0.0, 1.0]
    while sim.time - entered < rt.close_time - 1.5 * sim.control_dt:
        rt.tick(up)
        np.testing.assert_array_equal(rt.target, grasp_at)  # the gripper closes: no motion
    for _ in range(5):
        rt.tick(up)
    assert rt.target[2] > grasp_at[2] + 1e-3  # then the lift follows the command


def test_constraint_follows_the_object(sct, sim):
    sim.reset(seed=0, object_xy=(0.65, -0.65))
    a = Runtime(sim, sct).constraint.centers
    sim.reset(seed=0, object_xy=(0.70, -0.60))
    b = Runtime(sim, sct).constraint.centers
    np.testing.assert_allclose(b - a, np.broadcast_to([0.05, 0.05, 0.0], a.shape), atol=1e-12)


def _goal_seeking_pick(sim, sct, ticks=2000):
    rt = Runtime(sim, sct)
    goal = sim.object_pose()[0] + [0.0, 0.0, sim.scenario.grasp_height]
    finger_table = 0
    for _ in range(ticks):
        tcp = sim.tcp_pose()[0]
        if rt.state.name == "approach":
            u = np.clip((goal - tcp) / 0.05, -1.0, 1.0)
            rt.tick(u, trigger=bool(np.linalg.norm(goal - tcp) < 0.01))
        else:
            rt.tick([0.0, 0.0, 1.0])
        finger_table += sim.contacts().finger_table
        if rt.done:
            break
    return rt, finger_table


def test_goal_seeking_user_picks_the_cup(sct, sim):
    sim.reset(seed=3)
    rt, finger_table = _goal_seeking_pick(sim, sct)
    assert rt.done and [e[2] for e in rt.events] == ["lift", "done"]
    assert sim.lift_height() >= 0.10 and sim.grasped() and finger_table == 0


def test_unadapted_sct_hits_the_table_on_cup_center(sct):
    sim = load_scenario("cup-center")
    _, finger_table = _goal_seeking_pick(sim, sct, ticks=600)
    assert finger_table > 0  # (the runtime goes on; a trial's judge ends at the first contact)


def test_file_round_trip_is_exact(sct, tmp_path):
    sct.states[0].commit([NullSpaceAction(0.3, [0.0, 0.0, 1e3])])
    path = sct.save(tmp_path / "a.json")
    back = SharedControlTemplate.load(path)
    assert back.to_dict() == sct.to_dict()
    for a, b in zip(sct.states, back.states, strict=True):
        np.testing.assert_array_equal(a.constraint.centers, b.constraint.centers)
        np.testing.assert_array_equal(a.constraint.sections, b.constraint.sections)


def test_a_bend_at_a_stiff_place_saves_and_loads(sct, tmp_path):
    """ξ̂ is a displacement over the projector, which is the demonstrations' variance where they
    agree: 10 cm at a place learned to 0.1 mm takes ξ̂ ~ 1e7, beyond the file's bound on other
    numbers. Such a file must load; an absurd ξ̂ is still refused."""
    sct.states[0].commit([NullSpaceAction(1.0, [0.0, 0.0, 0.1 / 1e-8])])
    path = sct.save(tmp_path / "stiff.json")
    back = SharedControlTemplate.load(path)
    np.testing.assert_array_equal(back.states[0].constraint.centers,
                                  sct.states[0].constraint.centers)
    bad = tmp_path / "absurd.json"
    bad.write_text(path.read_text().replace("10000000.0", "1e+300"))
    with pytest.raises(FileFormatError, match=r"corrections\[0\]\[0\]\.xi_hat: contains a value"):
        SharedControlTemplate.load(bad)


def test_commit_and_undo_are_exact(sct):
    state = sct.states[0]
    before = state.constraint.centers.copy()
    stiffness = state.fitted_kmp.projector([0.4], 0.4)[0, 2, 2]  # effect of ξ̂ at ŝ itself
    state.commit([NullSpaceAction(0.4, [0.0, 0.0, 0.05 / stiffness])])
    assert np.abs(state.constraint.centers - before).max() > 0.04
    assert state.undo() and not state.undo()
    np.testing.assert_array_equal(state.constraint.centers, before)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda t: t[: len(t) // 2], "not valid JSON"),
        (lambda t: "\x00\xff" + t, "not"),
        (lambda t: t.replace('"version": 1', '"version": 7'), "version 7 is not supported"),
        (lambda t: t.replace('"sct_sim.sct"', '"other"'), "not an sct_sim SCT file"),
        (lambda t: t.replace('"n_std"', '"n_sd"'), r"missing entry 'states\[0\]\.cylinder\.n_std'"),
    ],
)
def test_bad_files_give_one_clear_error(sct_file, tmp_path, mutate, message):
    bad = tmp_path / "bad.json"
    bad.write_text(mutate(sct_file.read_text()))
    with pytest.raises(FileFormatError, match=message) as info:
        SharedControlTemplate.load(bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("where", "value", "message"),
    [
        (("states", 1, "transition"), {"type": "lifted"},
         r"missing entry 'states\[1\]\.transition\.height'"),
        (("states", 0, "orientation"), [],
         r"states\[0\]\.orientation: expected an object, got a list"),
        (("input_mapping",), [], "input_mapping: expected an object, got a list"),
        (("states", 0, "kmp", "kernel"), [], r"states\[0\]\.kmp\.kernel: expected an object"),
        (("states", 0, "orientation", "quaternions", 3), [0, 0, 0, 0], "quaternion 3 is zero"),
    ],
)
def test_malformed_entries(sct_file, tmp_path, where, value, message):
    data = json.loads(sct_file.read_text())
    node = data
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = value
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(FileFormatError, match=message) as info:
        SharedControlTemplate.load(bad)
    assert "bad.json" in str(info.value)


def test_wrong_shapes_in_file(sct_file, tmp_path):
    data = json.loads(sct_file.read_text())
    data["states"][0]["reference"]["mu"] = data["states"][0]["reference"]["mu"][:-1]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(FileFormatError, match="bad.json: "):
        SharedControlTemplate.load(bad)


def test_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match="no such SCT file"):
        SharedControlTemplate.load(tmp_path / "none.json")


def test_too_few_demonstrations(demos):
    from sct_sim.demos import DemoSet

    one = DemoSet(demos=demos.demos[:1], scene="cup-edge")
    with pytest.raises(InvalidInputError, match="at least 2 demonstrations"):
        learn_sct(one)


def test_direct_teleop_moves_the_target_without_constraint(sim):
    from sct_sim.sct import DirectTeleop

    quat = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])
    tele = DirectTeleop(sim, quat, v_max=0.1)
    start = tele.target.copy()
    for _ in range(100):
        tele.tick([1.0, 0.0, 2.0])  # clipped to [1, 0, 1]
    np.testing.assert_allclose(tele.target - start, [0.1, 0.0, 0.1], atol=1e-12)
    tele.tick(np.zeros(3), trigger=True)
    assert tele.closed and tele.state_name == "closed"
    with pytest.raises(InvalidInputError):
        tele.tick([np.nan, 0, 0])


def test_following_the_travel_direction_reaches_the_end_where_pushing_moves_nothing(sct, sim):
    rt = Runtime(sim, sct)
    assert not rt.at_end and rt.progress < 0.5
    cyl = rt.constraint
    progress = [rt.progress]
    for _ in range(3000):
        if rt.at_end:
            break
        direction = rt.travel_direction
        assert abs(np.linalg.norm(direction) - 1.0) < 1e-9
        # It is the directrix's own direction there: along the chord of the nearby sections
        # (outside the tube, at the start, the way in).
        _, i, _ = cyl.closest(rt.target)
        chord = cyl.centers[min(i + 2, len(cyl.centers) - 1)] - cyl.centers[max(i - 2, 0)]
        if not rt.entering:
            assert direction @ chord / np.linalg.norm(chord) > np.cos(np.radians(20))
        rt.tick(direction)
        progress.append(rt.progress)
    assert rt.at_end, f"stopped at s = {rt.progress:.3f}"
    assert np.all(np.diff(progress) > -1e-9)  # never back along the path
    for _ in range(5):  # on along the path: the last few millimetres to the end plane
        rt.tick(rt.travel_direction)
        assert rt.at_end
    before = rt.target.copy()
    rt.tick(rt.travel_direction)  # the end plane now holds the target
    assert np.linalg.norm(rt.target - before) < 1e-4  # a free tick moves 1 mm
    for _ in range(5):  # 5 mm back along the path leaves the end
        rt.tick(-rt.travel_direction)
    assert not rt.at_end
