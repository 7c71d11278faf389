"""``sct-sim bench trials``: how fast headless pick trials run, against bare physics.

Measured in one run, in interleaved rounds so that all figures see the same machine load. Each
round times, on one core:

* bare physics, as :func:`sct_sim.benchmarks.sim.run_benchmark` measures it (``mj_step`` on
  ``cup-edge`` holding the rest pose), one short round of it;
* ``trials_per_round`` whole trials on ``cup-edge`` with the ``expert`` pilot through the
  shipped SCT, and as many through the no-SCT baseline (same seeds).

Reported, as medians over rounds: trials per minute per worker, the trials' real-time factor
(simulated seconds / wall seconds; the pilot, the judge, the SCT projection and the IK all
count), and that real-time factor over bare physics' real-time factor.
"""

from __future__ import annotations

import argparse
import statistics
import time

from sct_sim.benchmarks.report import add_json_flag, measure_and_report
from sct_sim.resources import DEFAULT_SCT

MODES = {"sct": str(DEFAULT_SCT), "no-sct": None}


def run_benchmark(rounds: int = 5, trials_per_round: int = 4, progress: bool = True) -> dict:
    """Time ``rounds`` rounds of bare physics and of ``trials_per_round`` trials per mode."""
    # Imported here: ``sct-sim bench trials --help`` imports none of what it measures.
    from tqdm import tqdm

    from sct_sim.benchmarks.sim import run_benchmark as bench_sim
    from sct_sim.trials import TrialConfig, TrialRunner, trial_seeds

    runners = {m: TrialRunner(TrialConfig("cup-edge", "expert", sct)) for m, sct in MODES.items()}
    seeds = trial_seeds(0, rounds * trials_per_round)
    bare: list[float] = []
    per_mode: dict[str, dict[str, list[float]]] = {
        m: {"trials_per_min": [], "rtf": [], "ratio": []} for m in MODES
    }
    for r in tqdm(range(rounds), desc="bench trials", disable=not progress):
        rtf_bare = bench_sim(rounds=1, ticks=300, progress=False)["bare_rtf"]
        bare.append(rtf_bare)
        chunk = seeds[r * trials_per_round : (r + 1) * trials_per_round]
        for mode, runner in runners.items():
            t0 = time.perf_counter()
            simulated = sum(runner.run(s)["time_s"] for s in chunk)
            wall = time.perf_counter() - t0
            out = per_mode[mode]
            out["trials_per_min"].append(60.0 * len(chunk) / wall)
            out["rtf"].append(simulated / wall)
            out["ratio"].append(simulated / wall / rtf_bare)
    return {
        "bare_rtf": statistics.median(bare),
        "modes": {m: {k: statistics.median(v) for k, v in d.items()} for m, d in per_mode.items()},
        "rounds": rounds,
        "trials_per_round": trials_per_round,
        "scenario": "cup-edge",
        "user": "expert",
    }


def format_table(result: dict) -> str:
    lines = [
        f"{'cup-edge, expert pilot':<24} {'trials/min/worker':>18} {'RTF':>8} {'RTF / bare':>11}",
        f"{'bare physics':<24} {'':>18} {result['bare_rtf']:>8.1f} {1.0:>11.2f}",
    ]
    for mode, r in result["modes"].items():
        lines.append(
            f"{'trials, ' + mode:<24} {r['trials_per_min']:>18.1f} {r['rtf']:>8.1f} "
            f"{r['ratio']:>11.3f}"
        )
    lines.append(
        f"(median of {result['rounds']} rounds x {result['trials_per_round']} trials per mode)"
    )
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_json_flag(parser)
    parser.add_argument("--quick", action="store_true", help="few short rounds (a smoke run)")


def run(args: argparse.Namespace) -> int:
    return measure_and_report(
        args,
        lambda: run_benchmark(rounds=2, trials_per_round=1) if args.quick else run_benchmark(),
        format_table)
