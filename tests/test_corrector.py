"""The simulated corrector sees the problems a person sees and fixes them in correction mode;
`sct-sim adapt` writes the adapted SCT and its report."""

import json

import numpy as np
import pytest

from sct_sim import cli
from sct_sim.resources import SHIPPED_SCT_DIR
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sim import load_scenario
from sct_sim.users import CORRECTION_SETTINGS, Corrector, TableView, run_correction

ASSETS = SHIPPED_SCT_DIR


def _setup(scenario, sct_file="pick_cup_object.json"):
    sim = load_scenario(scenario)
    runtime = Runtime(sim, SharedControlTemplate.load(ASSETS / sct_file),
                      correction=CORRECTION_SETTINGS)
    corrector = Corrector(TableView.from_sim(sim), sim.object_pose()[0],
                          sim.scenario.grasp_height)
    return runtime, corrector


def test_table_view_reads_the_scene():
    view = TableView.from_sim(load_scenario("cup-edge"))
    assert view.top_z == pytest.approx(0.72) and view.near_edge_x == pytest.approx(0.55)


def test_sees_the_problems_of_each_scene():
    runtime, corrector = _setup("cup-edge")
    assert corrector.problems(runtime.constraint.centers) == []  # the learned SCT fits its scene
    runtime, corrector = _setup("cup-center")
    kinds = {p.kind for p in corrector.problems(runtime.constraint.centers)}
    assert kinds == {"table"}
    runtime, corrector = _setup("thermos")
    found = corrector.problems(runtime.constraint.centers)
    assert {p.kind for p in found} == {"grasp"} and all(p.direction[2] == 1 for p in found)
    # The level end is too low: worst at the grasp, none on the rise in front of the table.
    assert max(found, key=lambda p: p.amount).s == 1.0 and min(p.s for p in found) > 0.4


def _approach(points):
    """A directrix (y = -0.65) through the (x, z) ``points``, 100 samples evenly in x."""
    points = np.asarray(points, dtype=float)
    x = np.linspace(points[0, 0], points[-1, 0], 100)
    z = np.interp(x, points[:, 0], points[:, 1])
    return np.column_stack([x, np.full(100, -0.65), z])


def test_wants_a_ramp_up_to_the_grasp_not_a_step():
    """The person wants the last grasp_level before the grasp at grasp height and the climb to
    it no steeper than ramp_slope: a ramp of that slope is fine, a step up just before the
    object is not (a pilot pushing toward the object stalls on it), nor is an end too low."""
    view = TableView(top_z=0.72, bottom_z=0.68, near_edge_x=0.55)
    obj = np.array([0.75, -0.65, 0.72])
    corrector = Corrector(view, obj, 0.18)  # grasp at z = 0.90, x = 0.75
    p = corrector.params
    want = 0.90 - p.grasp_tol
    top = 0.75 - p.grasp_level
    ramp = _approach([(0.40, 0.78), (top - 0.10 / p.ramp_slope, want - 0.10), (top, want),
                      (0.75, want)])
    assert corrector.problems(ramp) == []
    step = _approach([(0.40, 0.78), (top - 0.005, 0.78), (top, want), (0.75, want)])
    found = corrector.problems(step)
    assert found and {q.kind for q in found} == {"grasp"}
    # Just before the step the path is almost the whole rise below the ramp.
    assert max(q.amount for q in found) == pytest.approx(want - 0.78 - 0.005 * p.ramp_slope,
                                                         abs=5e-3)
    assert all(q.s < 0.95 for q in found)  # the level end itself is at grasp height
    low_end = _approach([(0.40, 0.78), (0.75, 0.78)])
    worst = corrector.worst_problem(low_end)
    # (the whole level end is equally low; the person starts with the first of it)
    assert worst.amount == pytest.approx(want - 0.78)
    assert worst.s >= 1.0 - (p.grasp_level + 0.004) / 0.35


def _rise_then_level(start, top):
    """A directrix (100 points) rising straight from ``start`` to ``top`` (x, z) over its first
    fifth, then running level at the top's height to x = 0.9; y = -0.65."""
    rise = np.linspace(start, top, 20, endpoint=False)
    level = np.column_stack([np.linspace(top[0], 0.9, 80), np.full(80, top[1])])
    xz = np.vstack([rise, level])
    return np.column_stack([xz[:, 0], np.full(100, -0.65), xz[:, 1]])


def test_picks_the_smaller_fix():
    """Where a rise stands over the table, the person lifts it if that is the smaller change
    (a low start a few centimetres under the clearance), and moves it back toward the user if
    lifting would be larger (a rise from far below the top)."""
    view = TableView(top_z=0.72, bottom_z=0.68, near_edge_x=0.55)
    corrector = Corrector(view, np.array([0.9, -0.65, 0.72]), 0.055)
    shallow = _rise_then_level((0.70, 0.72), (0.74, 0.765))
    found = corrector.problems(shallow)
    assert found and all(p.direction[2] == 1 for p in found)  # lift: at most 3 cm
    assert max(p.amount for p in found) == pytest.approx(0.03, abs=1e-9)
    deep = _rise_then_level((0.70, 0.45), (0.71, 0.765))
    corrector = Corrector(view, np.array([0.9, -0.65, 0.72]), 0.055)
    found = corrector.problems(deep)
    lowest = min(found, key=lambda p: p.s)
    assert lowest.direction[0] == -1  # 0.3 m to lift, 0.21 m to move back
    assert lowest.amount == pytest.approx(0.70 - (0.55 - 0.03), abs=1e-9)
    assert max(found, key=lambda p: p.s).direction[2] == 1  # its top is only just too low


@pytest.mark.slow
def test_expert_lifts_the_start_at_cup_center_in_a_few_strokes():
    """The moved cup needs the early part of the approach lifted (docs/design.md §5.1): the expert
    does it pushing across the path (no push refused as a fold, none nullified into a slide), in a
    person's handful of strokes and without doubling the path."""
    runtime, corrector = _setup("cup-center")
    runtime.enter_correction()
    pushes = slides = 0
    while not corrector.done and runtime.correction.duration < 30.0:
        u = corrector.command(runtime)
        if np.any(u):
            t = runtime.correction.tangent()
            along = abs(u @ t)
            pushes += along < np.linalg.norm(u - (u @ t) * t)
            slides += along >= np.linalg.norm(u - (u @ t) * t)
        runtime.tick(u)
    session = runtime.correction
    assert corrector.done and session.n_refused == 0
    assert session.n_strokes <= 30 and pushes > 0 and slides > 0
    assert runtime.deformation_pct < 35.0
    assert corrector.problems(runtime.preview_constraint.centers) == []


@pytest.mark.slow
def test_expert_raises_the_thermos_approach_into_a_ramp():
    """The thermos needs the end of the approach 12.5 cm higher: the expert bends it into a ramp
    up to the grasp height (no step before the object, nothing refused as a fold) in fewer
    than 30 strokes and with less than 35 % deformation (issue targets; paper Table I)."""
    runtime, corrector = _setup("thermos")
    report = run_correction(runtime, corrector, max_time_s=60.0)
    assert report["satisfied"] and report["n_refused"] == 0
    assert report["n_strokes"] <= 30 and report["deformation_pct"] < 35.0
    centers = runtime.constraint.centers
    assert corrector.problems(centers) == []
    # Climbing toward the object, no 1 cm stretch is steeper than 70° (a step is 90°).
    d = centers[10:] - centers[:-10]
    steep = np.degrees(np.arctan2(d[:, 2], np.linalg.norm(d[:, :2], axis=1)))
    assert steep[len(steep) // 2:].max() < 70.0


def test_slides_to_the_problem_then_pushes_across():
    runtime, corrector = _setup("thermos")
    runtime.enter_correction()
    u = corrector.command(runtime)
    t = runtime.correction.tangent()
    assert abs(u @ t) > 0.9 * np.linalg.norm(u)  # far from the problem: slide along Γ
    pushes_up = 0
    for _ in range(600):
        u = corrector.command(runtime)
        runtime.tick(u)
        if runtime.correction.s_hat >= 0.79 and u[2] > 0.8:
            pushes_up += 1  # at the low end of the approach: push up
    assert pushes_up > 10


def test_correcting_reduces_the_problem():
    runtime, corrector = _setup("thermos")
    before = sum(p.amount for p in corrector.problems(runtime.constraint.centers))
    runtime.enter_correction()
    for _ in range(800):
        runtime.tick(corrector.command(runtime))
    after = sum(p.amount for p in corrector.problems(runtime.preview_constraint.centers))
    assert after < 0.9 * before  # 8 s of a ~17 s correction


@pytest.mark.parametrize(
    ("scenario", "sct_file"), [("cup-center", "pick_cup_center.json"),
                               ("thermos", "pick_thermos.json")]
)
def test_shipped_adapted_scts_are_adapted(scenario, sct_file):
    runtime, corrector = _setup(scenario, sct_file)
    assert runtime.sct.states[0].corrections  # the actions are kept in the file
    assert corrector.problems(runtime.constraint.centers) == []


@pytest.mark.slow
def test_adapt_command(tmp_path, capsys):
    out, report = tmp_path / "a.json", tmp_path / "r.json"
    argv = ["adapt", "--scenario", "thermos", "--sct", str(ASSETS / "pick_cup_object.json"),
            "--out", str(out), "--max-time", "5", "--report", str(report)]
    assert cli.main(argv) == 0
    rep = json.loads(report.read_text())
    assert rep["mode_time_s"] == pytest.approx(5.0, abs=0.02)
    assert 0.3 <= rep["modulation_time_s"] < rep["mode_time_s"]  # released between strokes
    assert rep["n_commands"] > 0 and 1 <= rep["n_strokes"] <= 10 and rep["satisfied"] is False
    adapted = SharedControlTemplate.load(out)
    assert len(adapted.states[0].corrections) == 1
    captured = capsys.readouterr()
    assert rep["state"] == adapted.states[0].name == "approach"
    assert "state 'approach': NOT satisfied" in captured.out
    assert "correcting" in captured.err and "strokes=" in captured.err  # the progress bar
    assert "sim s" in captured.err


@pytest.mark.slow
def test_strokes_are_human(tmp_path):
    """Every stroke lasts >= 0.3 s, at most 2 start per second, and the stick is released
    between them; the session counts them as the person made them. (On the thermos, which
    takes a score of strokes: the cup-center correction is done in 4.)"""
    runtime, corrector = _setup("thermos")
    runtime.enter_correction()
    pressed, starts, lengths = False, [], []
    for _ in range(1500):
        u = corrector.command(runtime)
        runtime.tick(u)
        if np.any(u) and not pressed:
            starts.append(runtime.sim.time)
            lengths.append(0.0)
        if np.any(u):
            lengths[-1] += runtime.sim.control_dt
        pressed = bool(np.any(u))
    assert len(starts) >= 5 and runtime.correction.n_strokes == len(starts)
    assert min(lengths[:-1]) >= 0.3 - 1e-6  # (the last may be cut by the loop's end)
    assert np.min(np.diff(starts)) >= 0.5 - 1e-6
    assert runtime.correction.modulation_time == pytest.approx(sum(lengths), abs=1e-6)


def test_corrector_sees_any_placement():
    """The corrector reads the object and table from the simulation: a cup moved onto the
    table where no scenario puts it shows a table problem, and one at the edge shows none."""
    sim = load_scenario("cup-edge")
    sct = SharedControlTemplate.load(ASSETS / "pick_cup_object.json")
    for xy, want in (((0.80, 0.05), {"table"}), ((0.65, -0.05), set())):
        sim.reset(seed=1, object_xy=xy)
        runtime = Runtime(sim, sct, correction=CORRECTION_SETTINGS)
        corrector = Corrector(TableView.from_sim(sim), sim.object_pose()[0],
                              sim.scenario.grasp_height)
        assert {p.kind for p in corrector.problems(runtime.constraint.centers)} == want


@pytest.mark.slow
def test_adapt_object_pos(tmp_path):
    out, report = tmp_path / "a.json", tmp_path / "r.json"
    argv = ["adapt", "--scenario", "cup-edge", "--sct", str(ASSETS / "pick_cup_object.json"),
            "--out", str(out), "--max-time", "2", "--report", str(report),
            "--object-pos", "0.85", "-0.55"]  # a placement trials accept (0.8, 0.05: off the table)
    assert cli.main(argv) == 0
    rep = json.loads(report.read_text())
    assert rep["object_xy"] == pytest.approx([0.85, -0.55]) and rep["n_strokes"] >= 1
    bad = ["adapt", "--scenario", "cup-edge", "--sct", str(ASSETS / "pick_cup_object.json"),
           "--out", str(out), "--object-pos", "nan", "0"]
    with pytest.raises(SystemExit):  # argparse: "argument --object-pos: expected a finite..."
        cli.main(bad)


def test_adapt_bad_user(tmp_path, flag_error):
    argv = ["adapt", "--scenario", "thermos", "--sct", str(ASSETS / "pick_cup_object.json"),
            "--out", str(tmp_path / "a.json"), "--user", "robot"]
    err = flag_error(cli.main, argv)
    assert err.startswith("sct-sim adapt: error: ")
    assert "argument --user: unknown corrector 'robot'; known: expert, novice" in err


@pytest.mark.parametrize(("field", "value"), [("aim", 0.0), ("aim", 1.5), ("aim", float("nan")),
                                              ("push", 1.2), ("ramp_slope", 0.0),
                                              ("rate_hz", -1.0)])
def test_bad_corrector_parameters_are_refused(field, value):
    from sct_sim.errors import InvalidInputError
    from sct_sim.users.corrector import CorrectorParams

    with pytest.raises(InvalidInputError, match=field):
        CorrectorParams(**{field: value})


def test_a_push_is_timed_a_little_short():
    """The first push at a problem is timed for aim × the amount seen at the gain."""
    runtime, corrector = _setup("thermos")
    runtime.enter_correction()
    runtime.correction.s_hat = 1.0  # the sphere already at the low end: the first stroke pushes
    goal = corrector.worst_problem(runtime.correction.mean + runtime.frame_origin)
    u, duration = corrector._decide(runtime)
    assert u[2] > 0.9
    p = corrector.params
    expected = corrector._quantum(p.aim * goal.amount / (CORRECTION_SETTINGS.gain * p.push))
    assert duration == pytest.approx(expected)
    assert duration < corrector._quantum(goal.amount / (CORRECTION_SETTINGS.gain * p.push))
