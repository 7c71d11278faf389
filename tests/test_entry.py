"""No motion without a command (docs/design.md §4.2).

A state starts where the arm is. Where the active constraint does not contain the TCP, the
target moves only as the user pushes and is drawn into the tube as it goes.
"""

from __future__ import annotations

import numpy as np
import pytest

from sct_sim.resources import DEFAULT_SCT, OBJECT_ONLY_SCT
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sct.template import SctState
from sct_sim.sim import load_scenario
from sct_sim.trials.runner import placement_checker

#: Grid the placements are drawn from (the success maps' table area).
X_RANGE, Y_RANGE = (0.6, 1.0), (-0.95, -0.25)


def _legal_placements(n: int, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    checker = placement_checker("cup-edge")
    out: list[tuple[float, float]] = []
    while len(out) < n:
        xy = (float(rng.uniform(*X_RANGE)), float(rng.uniform(*Y_RANGE)))
        if checker.problem(xy) is None:
            out.append(xy)
    return out


@pytest.mark.parametrize(("sct_path", "first", "end"), [
    pytest.param(DEFAULT_SCT, 0, 3, id="shipped"),
    # The rest of the shipped SCT's 50 placements: 5 s each, minutes on 2 cores.
    pytest.param(DEFAULT_SCT, 3, 50, id="shipped-more", marks=pytest.mark.slow),
    pytest.param(OBJECT_ONLY_SCT, 0, 4, id="object"),
    pytest.param(OBJECT_ONLY_SCT, 4, 12, id="object-more", marks=pytest.mark.slow),
])
def test_zero_command_from_rest_keeps_the_arm_still(sct_path, first, end):
    # 5 s of u = 0 at random legal placements: the TCP stays within 1 cm of where it rested
    # (settling only), with no contact, whichever SCT runs, including the paper's object-only
    # one whose tube starts inside the table top away from cup-edge.
    sim = load_scenario("cup-edge")
    sct = SharedControlTemplate.load(sct_path)
    for k, xy in list(enumerate(_legal_placements(end, seed=7)))[first:]:
        sim.reset(seed=k, object_xy=xy)
        start = sim.tcp_pose()[0]
        rt = Runtime(sim, sct)
        moved = 0.0
        for _ in range(500):
            rt.tick(np.zeros(3))
            moved = max(moved, float(np.linalg.norm(sim.tcp_pose()[0] - start)))
            c = sim.contacts()
            assert not (c.finger_table or c.left_finger_object or c.right_finger_object), xy
        assert moved <= 0.01, f"{xy}: the TCP moved {100 * moved:.1f} cm with no command"


def test_entry_stage_draws_the_target_in_only_as_the_user_pushes():
    sim = load_scenario("cup-center")  # the object-only tube starts inside the table here
    rt = Runtime(sim, SharedControlTemplate.load(OBJECT_ONLY_SCT))
    assert rt.entering
    start = rt.target.copy()
    way_in = rt.travel_direction
    assert abs(np.linalg.norm(way_in) - 1.0) < 1e-12
    for _ in range(20):
        rt.tick(np.zeros(3))
    np.testing.assert_array_equal(rt.target, start)
    dt, v = sim.control_dt, rt.sct.v_max
    ticks = 0
    toward_cup = sim.object_pose()[0] - start
    toward_cup[2] = 0.0
    toward_cup /= np.linalg.norm(toward_cup)
    gap = np.linalg.norm(rt.constraint.centers[0] - start)
    while rt.entering and ticks < 1000:
        before = rt.target.copy()
        rt.tick(toward_cup)  # a person heads for the cup; the pull does the rest
        step = np.linalg.norm(rt.target - before)
        assert step <= v * dt + 1e-12  # never faster than the command
        ticks += 1
    assert not rt.entering and rt.constraint.contains(rt.target)
    assert ticks * v * dt < 1.5 * gap  # not much farther than the way in is long
    # Drawn to the directrix's start: the state is entered at its beginning.
    assert rt.progress < 0.2


@pytest.mark.slow
def test_a_committed_bend_away_from_the_target_does_not_move_it():
    sim = load_scenario("cup-edge")
    rt = Runtime(sim, SharedControlTemplate.load(OBJECT_ONLY_SCT))
    for _ in range(150):
        rt.tick(rt.travel_direction)
    target = rt.target.copy()
    rt.enter_correction()
    for _ in range(150):  # push the path 15 cm down at the sphere
        rt.tick(np.array([0.0, 0.0, -1.0]))
    rt.leave_correction(commit=True)
    np.testing.assert_array_equal(rt.target, target)
    if rt.entering:  # the bend left the target outside: it waits for a push
        for _ in range(10):
            rt.tick(np.zeros(3))
        np.testing.assert_array_equal(rt.target, target)


def test_orientation_eases_from_the_arms_to_the_learned_one():
    sim = load_scenario("cup-edge")
    sim.reset(seed=2)
    quat = sim.tcp_pose()[1]
    rt = Runtime(sim, SharedControlTemplate.load(DEFAULT_SCT))
    assert abs(abs(float(rt.target_quat @ quat)) - 1.0) < 1e-9  # the arm's own, at first
    for _ in range(100):  # 10 cm along the path: past the blend
        rt.tick(rt.travel_direction)
    learned = rt.constraint.orientation(rt.target, rt.state.orientations)
    learned_wxyz = np.concatenate([learned[3:], learned[:3]])
    assert abs(abs(float(rt.target_quat @ learned_wxyz)) - 1.0) < 1e-9


def test_a_task_parameterised_tube_starts_at_the_arm():
    sim = load_scenario("cup-edge")
    sct = SharedControlTemplate.load(DEFAULT_SCT)
    approach: SctState = sct.state("approach")
    assert approach.frames
    for xy in _legal_placements(8, seed=3):
        sim.reset(seed=1, object_xy=xy)
        rt = Runtime(sim, sct)
        assert np.linalg.norm(rt.constraint.centers[0] - sim.tcp_pose()[0]) < 0.02, xy
        # The TCP may sit a little behind the start plane: a push of at most 2 cm gets in.
        for _ in range(20):
            if not rt.entering:
                break
            rt.tick(rt.travel_direction)
        assert not rt.entering, xy


def test_the_page_says_the_arm_is_outside_and_points_the_way_in():
    from sct_sim.ui import TeleopApp

    app = TeleopApp("cup-center", OBJECT_ONLY_SCT)
    app.connect(1)
    snap = app.snapshot()
    assert snap.hint is not None and "outside the constraint" in snap.hint
    rt = app.runtime
    way = 0.5 * (rt.constraint.centers[0] + rt.constraint.centers[1]) - rt.target
    assert snap.travel_direction @ (way / np.linalg.norm(way)) > 0.999
    shipped = TeleopApp("cup-center")
    shipped.connect(1)
    assert "outside" not in shipped.snapshot().hint  # the shipped SCT's tube starts on the arm
