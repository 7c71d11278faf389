"""Headless pick trials: the outcome classifier, the Wilson interval, seeding, the command."""

import csv
import json

import numpy as np
import pytest
from scipy.stats import binomtest

from sct_sim.benchmarks.trials import format_table as bench_table
from sct_sim.benchmarks.trials import run_benchmark
from sct_sim.cli import main
from sct_sim.trials import (
    FAILURE_REASONS,
    OutcomeJudge,
    Sample,
    TrialConfig,
    TrialRunner,
    classify,
    trial_seeds,
    wilson_interval,
)

DT = 0.01


def samples(*segments):
    """Samples at 100 Hz from (seconds, lift, grasped, tilt, finger_table) segments."""
    out, t = [], 0.0
    for seconds, lift, grasped, tilt, table in segments:
        for _ in range(round(seconds / DT)):
            t += DT
            out.append(Sample(t, lift, grasped, tilt, table))
    return out


RESTING = (2.0, 0.0, False, 0.0, False)  # approaching: nothing happens


# ------------------------------------------------------------------ outcome classifier
def test_success_needs_the_height_held_for_one_second():
    out = classify(samples(RESTING, (0.5, 0.05, True, 1.0, False), (1.5, 0.12, True, 1.0, False)))
    assert out.success and out.reason == "success"
    assert out.time == pytest.approx(2.5 + DT + 1.0)  # first sample up at 2.5 + DT


def test_hold_restarts_when_interrupted():
    seq = samples(
        RESTING,
        (0.8, 0.12, True, 0.0, False),
        (0.05, 0.09, True, 0.0, False),  # sags below 0.10 m: the second starts over
        (0.9, 0.12, True, 0.0, False),
    )
    assert classify(seq) is None
    assert classify(samples(RESTING, (0.8, 0.12, True, 0, False), (0.05, 0.09, True, 0, False),
                            (1.1, 0.12, True, 0, False))).success  # fmt: skip


def test_any_finger_table_contact_ends_the_trial():
    seq = samples(RESTING, (0.01, 0.0, False, 0.0, True), (2.0, 0.12, True, 0.0, False))
    out = classify(seq)
    assert out.reason == "finger_table_contact" and out.time == pytest.approx(2.0 + DT)


def test_knocked_over_beyond_30_degrees():
    assert classify(samples(RESTING, (1.0, 0.0, False, 29.9, False))) is None
    out = classify(samples(RESTING, (1.0, 0.0, False, 31.0, False)))
    assert out.reason == "knocked_over" and out.time == pytest.approx(2.0 + DT)


def test_dropped_after_being_held_but_not_a_brief_slip():
    held = (0.5, 0.05, True, 0.0, False)
    slip = classify(
        samples(RESTING, held, (0.1, 0.05, False, 0.0, False), (1.0, 0.05, True, 0, False))
    )
    assert slip is None
    out = classify(samples(RESTING, held, (1.0, 0.0, False, 0.0, False)))
    assert out.reason == "dropped" and out.time == pytest.approx(2.5 + DT + 0.2)
    # Both fingers on the cup on the table, then off it: never held up, so not a drop.
    assert (
        classify(samples(RESTING, (0.5, 0.0, True, 0, False), (1.0, 0.0, False, 0, False))) is None
    )


def test_timeout_and_unstable_and_the_outcome_sticks():
    out = classify(samples((3.0, 0.0, False, 0.0, False)), time_limit=2.0)
    assert out.reason == "timeout" and out.time == pytest.approx(2.0)
    judge = OutcomeJudge()
    assert judge.update(Sample(0.01, 0.0, False, 0.0, False)) is None
    assert judge.unstable(0.02).reason == "sim_unstable"
    assert judge.update(Sample(0.03, 0.2, True, 0.0, True)).reason == "sim_unstable"


# ------------------------------------------------------------------ statistics, seeds
@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 3), (48, 50), (25, 50), (1, 1), (7, 19)])
def test_wilson_interval_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    np.testing.assert_allclose(wilson_interval(k, n), (ci.low, ci.high), atol=1e-12)


def test_wilson_interval_known_value():
    # 0 of 10: upper bound z²/(n + z²) with z = 1.96.
    assert wilson_interval(0, 10)[1] == pytest.approx(1.959963984540054**2 / (10 + 3.8414588))


def test_trial_seeds_do_not_depend_on_n():
    assert trial_seeds(0, 3) == trial_seeds(0, 5)[:3]
    assert len(set(trial_seeds(0, 50))) == 50 and trial_seeds(1, 3) != trial_seeds(0, 3)


# ------------------------------------------------------------------ the command
@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("trials")
    argv = ["trials", "--scenario", "cup-edge", "--user", "expert", "--n", "3", "--seed", "4",
            "--workers", "1", "--out", str(d / "r.json"), "--csv", str(d / "r.csv"),
            "--plot", str(d / "r.png")]  # fmt: skip
    assert main(argv) == 0
    return d


@pytest.mark.slow
def test_cli_end_to_end(cli_run, capsys):
    res = json.loads((cli_run / "r.json").read_text())
    s, c = res["summary"], res["config"]
    assert c["scenario"] == "cup-edge" and c["user"] == "expert" and c["sct"].endswith(".json")
    assert s["n"] == 3 and len(res["trials"]) == 3
    assert [t["seed"] for t in res["trials"]] == trial_seeds(4, 3)
    assert s["successes"] == sum(t["success"] for t in res["trials"])
    assert s["ci95"] == pytest.approx(list(wilson_interval(s["successes"], 3)))
    assert set(s["failures"]) == set(FAILURE_REASONS)
    assert s["successes"] + sum(s["failures"].values()) == 3
    # The design goal on cup-edge: the expert picks through the shipped SCT.
    assert s["successes"] == 3 and all(t["finger_table_contacts"] == 0 for t in res["trials"])
    for t in res["trials"]:
        assert 0 < t["trigger_time_s"] < t["time_s"] <= 30.0 and t["max_lift_m"] >= 0.10
    rows = list(csv.DictReader((cli_run / "r.csv").open()))
    assert [int(r["seed"]) for r in rows] == trial_seeds(4, 3)
    assert (cli_run / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_workers_do_not_change_results(cli_run, tmp_path):
    argv = ["trials", "--scenario", "cup-edge", "--n", "3", "--seed", "4", "--workers", "2",
            "--out", str(tmp_path / "r2.json")]  # fmt: skip
    assert main(argv) == 0
    one = json.loads((cli_run / "r.json").read_text())
    two = json.loads((tmp_path / "r2.json").read_text())
    assert two["trials"] == one["trials"] and two["summary"] == one["summary"]


@pytest.mark.slow
def test_one_trial_reruns_alone_from_its_seed(cli_run):
    first = json.loads((cli_run / "r.json").read_text())["trials"][1]
    assert TrialRunner(TrialConfig("cup-edge", "expert")).run(first["seed"]) == first


def test_baseline_with_fixed_object(tmp_path, capsys):
    out = tmp_path / "b.json"
    argv = ["trials", "--no-sct", "--n", "1", "--object-pos", "0.66", "-0.64",
            "--time-limit", "3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    res = json.loads(out.read_text())
    assert res["config"]["sct"] == "none" and res["config"]["object_xy"] == [0.66, -0.64]
    t = res["trials"][0]
    assert t["object_xy"] == [0.66, -0.64] and t["time_s"] <= 3.0
    assert t["reason"] == "timeout" and t["path_length_m"] > 0.1  # moved, but 3 s is too short
    assert "none (direct teleop)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "kitchen"], "unknown scenario 'kitchen'"),
        (["--sct", "/nonexistent/pick.json"], "no such SCT file"),
    ],
)
def test_bad_arguments_give_one_clear_line(args, message, capsys):
    assert main(["trials", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--n", "0"], "argument --n: expected an integer in [1, 10000], got 0"),
        (["--n", "-3"], "argument --n: expected an integer in [1, 10000], got -3"),
        (["--time-limit", "0"], "argument --time-limit: expected a number in (0, 600], got 0"),
        (["--workers", "0"], "argument --workers: expected an integer >= 1, got 0"),
        (["--user", "pro"],
         "argument --user: unknown pilot 'pro'; known: expert, novice, low-bandwidth"),
    ],
)
def test_bad_flags_are_named(args, message, flag_error):
    assert message in flag_error(main, ["trials", *args])


@pytest.mark.slow
def test_bench_trials_smoke():
    result = run_benchmark(rounds=1, trials_per_round=1, progress=False)
    for mode in ("sct", "no-sct"):
        r = result["modes"][mode]
        # A trial runs the IK and the pilot on top of the physics: slower than bare physics.
        assert r["trials_per_min"] > 0 and 0.0 < r["ratio"] < 1.0
    assert "RTF / bare" in bench_table(result)
