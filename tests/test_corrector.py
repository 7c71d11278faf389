"""The simulated corrector sees the problems a person sees and fixes them in correction mode;
`sct-sim adapt` writes the adapted SCT and its report."""

import json

import numpy as np
import pytest

from sct_sim import cli
from sct_sim.resources import SHIPPED_SCT_DIR
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sim import load_scenario
from sct_sim.users import CORRECTION_SETTINGS, Corrector, TableView

ASSETS = SHIPPED_SCT_DIR


def _setup(scenario, sct_file="pick_cup.json"):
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
    assert min(p.s for p in found) >= 0.8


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
    assert after < 0.9 * before  # 8 s of a ~50 s correction


@pytest.mark.parametrize(
    ("scenario", "sct_file"), [("cup-center", "pick_cup_center.json"),
                               ("thermos", "pick_thermos.json")]
)
def test_shipped_adapted_scts_are_adapted(scenario, sct_file):
    runtime, corrector = _setup(scenario, sct_file)
    assert runtime.sct.states[0].corrections  # the actions are kept in the file
    assert corrector.problems(runtime.constraint.centers) == []


def test_adapt_command(tmp_path, capsys):
    out, report = tmp_path / "a.json", tmp_path / "r.json"
    argv = ["adapt", "--scenario", "thermos", "--sct", str(ASSETS / "pick_cup.json"),
            "--out", str(out), "--max-time", "3", "--report", str(report)]
    assert cli.main(argv) == 0
    rep = json.loads(report.read_text())
    assert rep["mode_time_s"] == pytest.approx(3.0, abs=0.02)
    assert 0.3 <= rep["modulation_time_s"] < rep["mode_time_s"]  # released between strokes
    assert rep["n_commands"] > 0 and 1 <= rep["n_strokes"] <= 6 and rep["satisfied"] is False
    adapted = SharedControlTemplate.load(out)
    assert len(adapted.states[0].corrections) == 1
    captured = capsys.readouterr()
    assert "NOT satisfied" in captured.out
    assert "correcting" in captured.err and "strokes=" in captured.err  # the progress bar
    assert "sim s" in captured.err


def test_strokes_are_human(tmp_path):
    """Every stroke lasts >= 0.3 s, at most 2 start per second, and the stick is released
    between them; the session counts them as the person made them."""
    runtime, corrector = _setup("cup-center")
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
    sct = SharedControlTemplate.load(ASSETS / "pick_cup.json")
    for xy, want in (((0.80, 0.05), {"table"}), ((0.65, -0.05), set())):
        sim.reset(seed=1, object_xy=xy)
        runtime = Runtime(sim, sct, correction=CORRECTION_SETTINGS)
        corrector = Corrector(TableView.from_sim(sim), sim.object_pose()[0],
                              sim.scenario.grasp_height)
        assert {p.kind for p in corrector.problems(runtime.constraint.centers)} == want


def test_adapt_object_pos(tmp_path):
    out, report = tmp_path / "a.json", tmp_path / "r.json"
    argv = ["adapt", "--scenario", "cup-edge", "--sct", str(ASSETS / "pick_cup.json"),
            "--out", str(out), "--max-time", "2", "--report", str(report),
            "--object-pos", "0.8", "0.05"]
    assert cli.main(argv) == 0
    rep = json.loads(report.read_text())
    assert rep["object_xy"] == pytest.approx([0.8, 0.05]) and rep["n_strokes"] >= 1
    bad = ["adapt", "--scenario", "cup-edge", "--sct", str(ASSETS / "pick_cup.json"),
           "--out", str(out), "--object-pos", "nan", "0"]
    with pytest.raises(SystemExit):  # argparse: "argument --object-pos: expected a finite..."
        cli.main(bad)


def test_adapt_bad_user(tmp_path, capsys):
    argv = ["adapt", "--scenario", "thermos", "--sct", str(ASSETS / "pick_cup.json"),
            "--out", str(tmp_path / "a.json"), "--user", "robot"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown corrector 'robot'" in err[0]
