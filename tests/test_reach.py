"""The placement check's reach test and recording at several placements (design §5.1)."""

from __future__ import annotations

import numpy as np
import pytest

from sct_sim import cli
from sct_sim.sim import get_scenario, load_scenario
from sct_sim.sim.placement import REACH_TOL, PlacementChecker, PlacementError
from sct_sim.sim.recording import record_scripted_demos
from sct_sim.trials.runner import placement_checker


def test_the_arm_must_reach_the_grasp_pose_from_rest():
    checker = placement_checker("cup-edge")
    assert checker.problem((0.65, -0.65)) is None
    left = checker.problem((0.6, -0.35))  # close to the chair and to its left: the elbow
    assert left is not None and "cannot reach the grasp pose from rest" in left
    assert "joint a4 at its limit" in left
    right = checker.problem((1.0, -0.85))  # far to the right: the wrist
    assert right is not None and "gripper cannot be level" in right
    # The same geometry without the simulation knows nothing of the arm's limits.
    bare = PlacementChecker(checker.model, get_scenario("cup-edge").grasp_height)
    assert bare.problem((0.6, -0.35)) is None
    assert REACH_TOL == pytest.approx(0.01)


def test_the_reach_check_agrees_with_the_scripted_teacher():
    # Where the check accepts, the teacher's own pick (a varied approach at its own speed)
    # lifts the cup; where it refuses, it does not.
    sim = load_scenario("cup-edge")
    checker = placement_checker("cup-edge")
    from sct_sim.sim.recording import record_scripted_demo

    for xy in [(0.7, -0.45), (0.7, -0.35)]:
        demo = record_scripted_demo(sim, seed=1, object_xy=xy)
        lifted = demo.object_pose[-1, 2] - demo.object_pose[0, 2] > 0.10
        assert lifted == (checker.problem(xy) is None), xy


def test_recording_at_placements_puts_each_demo_where_asked():
    sim = load_scenario("cup-edge")
    places = [(0.65, -0.65), (0.85, -0.55)]
    demos = record_scripted_demos(sim, 3, seed=4, placements=places)
    for k, demo in enumerate(demos.demos):
        np.testing.assert_allclose(demo.object_pose[0, :2], places[k % 2], atol=1e-9)
    with pytest.raises(PlacementError, match="cannot reach"):
        record_scripted_demos(sim, 2, placements=[(0.65, -0.65), (0.6, -0.35)])


def test_record_refuses_bad_placements_in_one_line(tmp_path, capsys):
    out = tmp_path / "d.npz"
    assert cli.main(["record", "--scripted", "--n", "2", "--placements", "0.6,-0.35",
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the grasp pose" in err[0] and not out.exists()
    with pytest.raises(SystemExit):
        cli.main(["record", "--scripted", "--placements", "1,2,3", "--out", str(out)])
    assert "expected X,Y" in capsys.readouterr().err
