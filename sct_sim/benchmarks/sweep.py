"""``sct-sim bench sweep``: sweep throughput with the process pool and with Ray, 1 and 2 workers.

Every phase runs the same ``trials`` trials (cup-edge, expert pilot, shipped SCT, seeds 0..;
the object at the scene's placement) on a fresh executor, one phase after the other in one run:
``pool`` with 1 worker (this process, as ``--workers 1`` does), ``pool`` with 2, then a local
Ray started with 1 CPU and with 2 CPUs. Each phase first runs one warm-up trial per worker
(worker start, imports, scenario and SCT loading: reported as *startup*, with Ray's own start),
then times the measured trials from the first submission to the last result.

Reported: trials per minute, per minute and core, and each executor's overhead over the pool
at the same worker count (``pool rate / rate − 1``). The phases run in sequence, so a change of
machine load between them shows up in the ratios; the table says when it was measured under
load (the 1-minute load average before and after).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import time
from typing import TYPE_CHECKING, Any

from sct_sim.benchmarks.report import add_json_flag, measure_and_report
from sct_sim.commands.argtypes import int_in
from sct_sim.trials.executors import Task, make_executor

if TYPE_CHECKING:
    from sct_sim.trials import TrialConfig

PHASES = (("pool", 1), ("pool", 2), ("ray", 1), ("ray", 2))


def _phase(kind: str, workers: int, config: TrialConfig, seeds: list[int], warm: list[int]):
    t0 = time.perf_counter()
    ex = make_executor(kind, workers)
    try:
        list(ex.run(Task(("warm", i), config, s) for i, s in enumerate(warm[:workers])))
        t1 = time.perf_counter()
        list(ex.run(Task(i, config, s) for i, s in enumerate(seeds)))
        t2 = time.perf_counter()
    finally:
        ex.close()
    return {"executor": kind, "workers": workers, "startup_s": t1 - t0,
            "trials_per_min": 60.0 * len(seeds) / (t2 - t1)}  # fmt: skip


def run_benchmark(
    trials: int = 8,
    progress: bool = True,
    phases: tuple[tuple[str, int], ...] = PHASES,
    rounds: int = 2,
) -> dict[str, Any]:
    """Time every phase (``(executor, workers)``; Ray phases are left out without Ray) in
    ``rounds`` rounds, forward and backward in turn so that a drift of the machine's load
    weighs on every phase alike; the medians over rounds are reported."""
    # Imported here: ``sct-sim bench sweep --help`` imports none of what it measures.
    from tqdm import tqdm

    from sct_sim.trials import DEFAULT_SCT, TrialConfig, trial_seeds

    config = TrialConfig("cup-edge", "expert", str(DEFAULT_SCT))
    config.validate()
    seeds = trial_seeds(0, trials + 2)
    measured, warm = seeds[:trials], seeds[trials:]
    have_ray = importlib.util.find_spec("ray") is not None
    phases = tuple(p for p in phases if have_ray or p[0] != "ray")
    load_before = os.getloadavg()[0]
    runs: dict[tuple[str, int], list[dict[str, float]]] = {p: [] for p in phases}
    order = [p for r in range(rounds) for p in (phases if r % 2 == 0 else phases[::-1])]
    for kind, workers in tqdm(order, desc="bench sweep", disable=not progress):
        runs[(kind, workers)].append(_phase(kind, workers, config, measured, warm))
    rows: list[dict[str, Any]] = [
        {"executor": k, "workers": w,
         "startup_s": statistics.median(r["startup_s"] for r in runs[(k, w)]),
         "trials_per_min": statistics.median(r["trials_per_min"] for r in runs[(k, w)])}
        for k, w in phases
    ]  # fmt: skip
    pool = {r["workers"]: r["trials_per_min"] for r in rows if r["executor"] == "pool"}
    for r in rows:
        r["per_core"] = r["trials_per_min"] / r["workers"]
        base = pool.get(r["workers"])
        r["overhead_vs_pool"] = None if base is None else base / r["trials_per_min"] - 1.0
    return {
        "trials": trials,
        "rounds": rounds,
        "scenario": "cup-edge",
        "user": "expert",
        "cpus": len(os.sched_getaffinity(0)),
        "load_before": load_before,
        "load_after": os.getloadavg()[0],
        "ray": have_ray,
        "rows": rows,
    }


def format_table(result: dict[str, Any]) -> str:
    def over(v: float | None) -> str:
        return "-" if v is None else f"{v:+.1%}"

    lines = [f"{'executor':<10} {'workers':>7} {'trials/min':>11} {'per core':>9} "
             f"{'vs pool':>8} {'startup':>9}"]  # fmt: skip
    for r in result["rows"]:
        lines.append(
            f"{r['executor']:<10} {r['workers']:>7} {r['trials_per_min']:>11.1f} "
            f"{r['per_core']:>9.1f} {over(r['overhead_vs_pool']):>8} {r['startup_s']:>8.1f}s"
        )
    lines.append(
        f"(median of {result['rounds']} rounds of {result['trials']} trials per phase; cup-edge, "
        f"expert, shipped SCT; {result['cpus']} CPUs; load average "
        f"{result['load_before']:.1f} before, {result['load_after']:.1f} after)"
    )
    if not result["ray"]:
        lines.append("(Ray is not installed: pip install 'sct_sim[ray]' for its rows)")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trials", type=int_in(1, 1000), default=8, help="measured trials per phase"
    )
    add_json_flag(parser)
    parser.add_argument(
        "--rounds", type=int_in(1, 100), default=2, help="rounds over the phases"
    )
    parser.add_argument("--quick", action="store_true", help="2 trials, 1 round (a smoke run)")


def run(args: argparse.Namespace) -> int:
    return measure_and_report(
        args,
        lambda: run_benchmark(trials=2, rounds=1) if args.quick
        else run_benchmark(trials=args.trials, rounds=args.rounds),
        format_table)
