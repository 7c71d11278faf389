"""Sweeps (issue #13): grids, placement checks, the resumable results log, summary and maps,
executors giving identical records, and bounded input."""

import json
import math
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sct_sim.cli import main
from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.resources import OBJECT_ONLY_SCT
from sct_sim.sim import get_scenario
from sct_sim.sim.placement import PlacementChecker, PlacementError
from sct_sim.trials import TrialConfig, wilson_interval
from sct_sim.trials.executors import PoolExecutor, SerialExecutor, Task
from sct_sim.trials.maps import render_maps
from sct_sim.trials.sweep import ResultsLog, grid_points

SCT = str(OBJECT_ONLY_SCT)  # the paper's SCT; the sweep machinery is what is tested
PNG = b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------------------ grid
def test_grid_includes_both_ends_and_keeps_the_step():
    assert grid_points(0.6, 0.7, 0.05) == [0.6, 0.65, 0.7]
    pts = grid_points(0.0, 0.25, 0.1)  # not a multiple: still both ends, spacing <= step
    assert pts[0] == 0.0 and pts[-1] == 0.25 and len(pts) == 4
    assert max(np.diff(pts)) <= 0.1 + 1e-12
    assert grid_points(0.5, 0.5, 0.1) == [0.5]


@pytest.mark.parametrize(
    ("lo", "hi", "step", "message"),
    [(0, 1, 0, "step must be > 0"), (1, 0, 0.1, "must go up"), (0, 1, 1e-6, "at most 201"),
     (0, math.inf, 0.1, "finite")],
)  # fmt: skip
def test_grid_refuses_bad_ranges(lo, hi, step, message):
    with pytest.raises(InvalidInputError, match=message):
        grid_points(lo, hi, step)


# ------------------------------------------------------------------------- placement
@pytest.fixture(scope="module")
def checker():
    sc = get_scenario("cup-edge")
    return PlacementChecker(mujoco.MjModel.from_xml_path(str(sc.path)), sc.grasp_height)


def test_table_and_footprint_come_from_the_model(checker):
    # world.xml: table_top box centred at (0.95, -0.55), half sizes 0.4 x 0.5, top at 0.72;
    # the cup's collision cylinder has radius 0.038.
    t = checker.table
    np.testing.assert_allclose([*t.x, *t.y, t.z], [0.55, 1.35, -1.05, -0.05, 0.72], atol=1e-9)
    assert checker.radius == pytest.approx(0.038)
    # The first arm joint sits 0.11 m above the base at (0.2, -0.3, 0.70).
    np.testing.assert_allclose(checker.shoulder, [0.2, -0.3, 0.81], atol=1e-9)


def test_footprint_must_be_wholly_on_the_table(checker):
    assert checker.problem((0.65, -0.65)) is None
    r = checker.radius
    assert checker.problem((0.55 + r + 1e-4, -0.65)) is None
    assert "table top" in checker.problem((0.55 + r - 1e-3, -0.65))  # hangs over the edge
    assert "table top" in checker.problem((5, 5))
    assert "table top" in checker.problem((0.2, -0.3))  # the arm's base, off the table


def test_reach_is_an_upper_bound_the_arm_cannot_beat(checker):
    # The far corner of the table is within the table but beyond the chain's total length.
    far = (1.35 - 0.04, -1.05 + 0.04)
    assert "reach" in checker.problem(far)
    grasp = np.array([*far, checker.table.z + 0.055])
    assert np.linalg.norm(grasp - checker.shoulder) > checker.reach


def test_intersection_with_the_chair_is_found_by_geometry():
    # Put an obstacle of the wheelchair body on the table (another scene than the shipped ones):
    # the checker must find it from the model alone.
    spec = mujoco.MjSpec.from_file(str(get_scenario("cup-edge").path))
    chair = spec.body("wheelchair")
    g = chair.add_geom()
    g.type, g.size, g.pos = mujoco.mjtGeom.mjGEOM_BOX, [0.05, 0.05, 0.05], [0.9, -0.5, 0.77]
    g.contype, g.conaffinity = 1, 2
    c = PlacementChecker(spec.compile(), 0.055)
    assert "wheelchair" in c.problem((0.9, -0.5))
    assert "wheelchair" in c.problem((0.9, -0.5 + 0.05 + 0.038 + 0.01))  # within the clearance
    assert c.problem((0.9, -0.5 + 0.05 + 0.038 + 0.03)) is None
    with pytest.raises(PlacementError, match=r"\(0.9, -0.5\) is impossible"):
        c.check((0.9, -0.5))


@pytest.mark.parametrize("pos", [["5", "5"], ["0.2", "-0.3"], ["0.56", "-0.6"]])
def test_trials_refuse_impossible_placements_in_one_line(pos, capsys):
    assert main(["trials", "--n", "1", "--object-pos", *pos]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--object-pos: object position" in err[0] and "table top" in err[0]


# ---------------------------------------------------------------------- results log
def test_results_log_drops_a_torn_line_and_rejects_foreign_lines(tmp_path):
    log = ResultsLog(tmp_path / "results.jsonl")
    rec = {"sct": None, "user": "expert", "x": 0.6, "y": -0.6, "seed": 7, "success": True,
           "reason": "success", "time_s": 5.0}  # fmt: skip
    log.append(rec)
    with log.path.open("a") as f:
        f.write('{"sct": null, "user": "exp')  # interrupted mid-write
    done, torn = log.load()
    assert torn and list(done) == [(None, "expert", 0.6, -0.6, 7)]
    assert log.path.read_text().count("\n") == 1 and log.path.read_text().endswith("\n")
    log.path.write_text("[1, 2]\n")
    with pytest.raises(FileFormatError, match="line 1 is not a sweep trial record"):
        log.load()


# ----------------------------------------------------------------------- executors
@pytest.mark.slow
def test_executors_give_identical_records():
    """Same tasks, serial vs a 2-process pool: the records are the same, bit for bit."""
    tasks = [Task((sct, i), TrialConfig("cup-edge", "novice", sct, 3.0), seed, (0.68, -0.6))
             for sct in (SCT, None) for i, seed in enumerate((11, 12))]  # fmt: skip
    serial = dict(SerialExecutor().run(tasks))
    pool = PoolExecutor(2)
    try:
        pooled = dict(pool.run(tasks))
    finally:
        pool.close()
    assert pooled == serial and len(serial) == 4
    assert all(r["object_xy"] == [0.68, -0.6] for r in serial.values())


# --------------------------------------------------------------------------- command
SWEEP = ["sweep", "--sct", SCT, "--user", "expert", "--x", "0.56", "0.66", "--y", "-0.65",
         "-0.65", "--step", "0.05", "--n", "1", "--time-limit", "9"]  # fmt: skip


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s"
    assert main([*SWEEP, "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_sweep_writes_results_summary_and_maps(swept, capsys):
    lines = [json.loads(s) for s in (swept / "results.jsonl").read_text().splitlines()]
    # 3 grid points in x; 0.56 hangs over the near edge: skipped; 2 cells x (SCT + baseline).
    assert len(lines) == 4
    assert {(r["sct"], r["x"]) for r in lines} == {
        (s, x) for s in (None, "assets/sct/pick_cup_object.json") for x in (0.61, 0.66)
    }
    summary = json.loads((swept / "summary.json").read_text())
    assert [s["x"] for s in summary["skipped"]] == [0.56]
    assert len(summary["cells"]) == 4
    for c in summary["cells"]:
        recs = [r for r in lines if (r["sct"], r["x"], r["y"]) == (c["sct"], c["x"], c["y"])]
        k = sum(r["success"] for r in recs)
        assert c["n"] == len(recs) == 1 and c["successes"] == k and c["success_rate"] == k
        assert c["ci95"] == pytest.approx(list(wilson_interval(k, 1)))
        assert c["user"] == "expert" and c["y"] == -0.65
    assert summary["config"]["training_xy"]["assets/sct/pick_cup_object.json"] == [0.65, -0.65]
    for name in ("baseline_expert.png", "pick_cup_object_expert.png",
                 "pick_cup_object_expert_diff.png"):
        assert (swept / name).read_bytes()[:8] == PNG
    assert (swept / "summary.csv").read_text().splitlines()[0].startswith("sct,user,x,y,n,")


@pytest.mark.slow
def test_sweep_resumes_without_recomputing(swept, capsys):
    before = (swept / "results.jsonl").read_text()
    assert main([*SWEEP, "--out", str(swept)]) == 0
    assert "resuming: 4 of 4 trials" in capsys.readouterr().out
    assert (swept / "results.jsonl").read_text() == before  # nothing rerun, nothing appended


@pytest.mark.slow
def test_interrupted_sweep_resumes_where_it_stopped(swept, tmp_path, capsys):
    """Keep the first finished trial only (as if stopped after one): the rerun does the other
    three and ends with the same records as the uninterrupted sweep."""
    full = (swept / "results.jsonl").read_text().splitlines()
    out = tmp_path / "s"
    out.mkdir()
    (out / "sweep.json").write_text((swept / "sweep.json").read_text())
    (out / "results.jsonl").write_text(full[0] + "\n" + full[1][:40])  # plus a torn line
    assert main([*SWEEP, "--out", str(out)]) == 0
    o = capsys.readouterr().out
    assert "dropped a torn last line" in o and "resuming: 1 of 4 trials" in o
    again = (out / "results.jsonl").read_text().splitlines()
    assert again[0] == full[0] and sorted(again) == sorted(full)


@pytest.mark.slow
def test_maps_show_the_difference(swept):
    """The difference map is blue where the SCT wins and red where it loses (RdBu)."""
    from io import BytesIO

    from PIL import Image

    summary = json.loads((swept / "summary.json").read_text())
    xs, ys = grid_points(0.6, 1.2, 0.1), grid_points(-0.9, -0.2, 0.1)
    summary["config"].update(xs=xs, ys=ys)

    def colours(sct_wins: bool) -> tuple[int, int]:
        summary["cells"] = [
            {"sct": s, "user": "expert", "x": x, "y": y,
             "success_rate": float((s is None) ^ sct_wins)}
            for s in (None, "assets/sct/pick_cup_object.json") for x in xs for y in ys
        ]  # fmt: skip
        pngs = render_maps(summary)
        assert set(pngs) == {"baseline_expert.png", "pick_cup_object_expert.png",
                             "pick_cup_object_expert_diff.png"}  # fmt: skip
        diff = pngs["pick_cup_object_expert_diff.png"]
        img = np.asarray(Image.open(BytesIO(diff)).convert("RGB"))
        r, b = img[..., 0].astype(int), img[..., 2].astype(int)
        return int(((b - r) > 50).sum()), int(((r - b) > 50).sum())

    (blue_win, red_win), (blue_lose, red_lose) = colours(True), colours(False)
    assert blue_win > 3 * blue_lose and red_lose > 3 * red_win


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--step", "0.0001"], "at most 201"),
        (["--sct", "/nonexistent/x.json"], "no such SCT file"),
        (["--ray-address", "1.2.3.4:6379"], "--ray-address needs --executor ray"),
        (["--scenario", "drink"], "skill cannot run the 'drink' task"),
    ],
)
def test_sweep_bad_input_one_line_before_any_work(extra, message, tmp_path, capsys):
    assert main([*SWEEP, *extra, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()  # stopped before the folder (and any trial)


def test_an_unknown_pilot_is_refused_by_its_flag(tmp_path, flag_error):
    argv = [*SWEEP, "--user", "pro", "--out", str(tmp_path / "o")]
    assert "argument --user: unknown pilot 'pro'; known: expert" in flag_error(main, argv)
    assert not (tmp_path / "o").exists()


def test_sweep_trials_per_cell_is_checked_by_its_flag(tmp_path, flag_error):
    argv = [*SWEEP, "--n", "1000000000", "--out", str(tmp_path / "o")]
    assert "argument --n: expected an integer in [1, 10000]" in flag_error(main, argv)
    assert not (tmp_path / "o").exists()


def test_ray_executor_without_ray_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    assert main([*SWEEP, "--executor", "ray", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'sct_sim[ray]'" in err[0]


def test_sweep_out_refuses_files_and_foreign_folders(tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("keep me")
    assert main([*SWEEP, "--out", str(f)]) == 2
    assert "is not a directory" in capsys.readouterr().err and f.read_text() == "keep me"
    d = tmp_path / "photos"
    d.mkdir()
    (d / "holiday.jpg").write_text("x")
    assert main([*SWEEP, "--out", str(d)]) == 2
    assert "non-empty folder without sweep.json" in capsys.readouterr().err


@pytest.mark.slow
def test_sweep_resume_refuses_a_different_seed(swept, capsys):
    assert main([*SWEEP, "--seed", "5", "--out", str(swept)]) == 2
    assert "holds a sweep with seed 0" in capsys.readouterr().err


# ------------------------------------------------------------------ bounded trials
def test_trials_out_refuses_to_replace_an_sct(tmp_path, capsys):
    sct = tmp_path / "pick.json"
    sct.write_text(Path(SCT).read_text())
    assert main(["trials", "--n", "1", "--out", str(sct)]) == 2
    assert "refusing to replace a file that is not a trials results JSON" in capsys.readouterr().err
    assert sct.read_text() == Path(SCT).read_text()


def test_trials_outputs_are_checked_before_work_and_written_all_or_none(tmp_path, capsys):
    out = tmp_path / "r.json"
    out.write_text('{"config": {}, "summary": {}, "trials": []}')
    before = out.read_text()
    assert main(["trials", "--n", "1", "--out", str(out), "--csv", "/proc/x.csv"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/proc/x.csv" in err[0] and "cannot write" in err[0]
    assert out.read_text() == before


def test_workers_above_the_cpu_count_are_capped(tmp_path, capsys):
    cpus = len(os.sched_getaffinity(0))
    argv = ["trials", "--n", "1", "--time-limit", "0.5", "--workers", str(cpus + 7),
            "--out", str(tmp_path / "r.json")]  # fmt: skip
    assert main(argv) == 0
    assert f"--workers {cpus + 7} is more than the {cpus} CPUs here; using {cpus}" in (
        capsys.readouterr().err
    )


def test_sct_with_unexpected_state_names_fails_before_workers_start(tmp_path, capsys):
    """Issue #14: with --workers 2 this was a BrokenProcessPool traceback after 40 s."""
    doc = json.loads(Path(SCT).read_text())
    for s, name in zip(doc["states"], ("reach", "raise"), strict=True):
        s["name"] = name
    bad = tmp_path / "renamed.json"
    bad.write_text(json.dumps(doc))
    assert main(["trials", "--sct", str(bad), "--n", "2", "--workers", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # The parent's validation message (a worker's failure would be a BrokenProcessPool).
    assert len(err) == 1 and "state named 'approach'" in err[0] and str(bad) in err[0]


@pytest.mark.slow
def test_bench_sweep_smoke():
    from sct_sim.benchmarks.sweep import format_table, run_benchmark

    result = run_benchmark(trials=1, progress=False, phases=(("pool", 1),), rounds=1)
    (row,) = result["rows"]
    assert row["executor"] == "pool" and row["workers"] == 1 and row["overhead_vs_pool"] == 0
    assert "trials/min" in format_table(result) and "load average" in format_table(result)
