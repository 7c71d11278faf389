"""``sct-sim bench all``: every benchmark's ratios in one file and one summary line.

Runs ``bench sim``, ``bench trials``, ``bench gc``, ``bench kmp``, ``bench startup`` and
``bench datasets`` (and ``bench sweep`` unless ``--quick``: it starts worker pools and Ray),
each measuring its ratios within its own run, and writes their full results under their names
with a ``ratios`` table of the headline figures:

* ``sim``: controlled over bare real-time factor;
* ``trials_sct``, ``trials_no_sct``: a trial's real-time factor over bare physics';
* ``project_inside``, ``project_outside``: one-point projection over one ``mj_step``;
* ``kmp_replace_over_null``: the slowest-N via-point refit over the null-space route (P = 1);
* ``startup``: ``sct-sim trials --help`` over ``import numpy, mujoco, mink``;
* ``video_over_trial``: a trial's wall time with ``--video`` over without;
* ``sweep_ray_overhead``: Ray's 2-worker trials/min overhead over the process pool.

``--quick`` gives every benchmark its smoke-run size (CI prints its summary line).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from typing import Any

from sct_sim.benchmarks import datasets, gc, kmp, sim, startup, sweep, trials
from sct_sim.benchmarks.report import add_json_flag, write_json

MODULES = {"sim": sim, "trials": trials, "gc": gc, "kmp": kmp, "startup": startup,
           "datasets": datasets, "sweep": sweep}  # fmt: skip
#: name -> (full run, quick run) of each benchmark.
RUNS: dict[str, tuple[Callable[[], dict], Callable[[], dict]]] = {
    "sim": (
        lambda: sim.run_benchmark(progress=False),
        lambda: sim.run_benchmark(rounds=3, ticks=100, progress=False),
    ),
    "trials": (
        lambda: trials.run_benchmark(progress=False),
        lambda: trials.run_benchmark(rounds=2, trials_per_round=1, progress=False),
    ),
    "gc": (
        lambda: gc.run_benchmark(repeats=101, progress=False),
        lambda: gc.run_benchmark(repeats=5, progress=False),
    ),
    "kmp": (
        lambda: kmp.run_benchmark((50, 100, 200, 400), 0.25, 7, progress=False),
        lambda: kmp.run_benchmark((50, 100), 0.02, 3, progress=False),
    ),
    "startup": (
        lambda: startup.run_benchmark(progress=False),
        lambda: startup.run_benchmark(rounds=3, progress=False),
    ),
    "datasets": (
        lambda: datasets.run_benchmark(progress=False),
        lambda: datasets.run_benchmark(rounds=1, progress=False),
    ),
    "sweep": (lambda: sweep.run_benchmark(progress=False), lambda: {}),
}


def ratios(results: dict[str, dict]) -> dict[str, float | None]:
    """The headline ratio of each benchmark (module docstring); None where one did not run."""
    out: dict[str, float | None] = {}
    if "sim" in results:
        out["sim"] = results["sim"]["ratio"]
    if "trials" in results:
        out["trials_sct"] = results["trials"]["modes"]["sct"]["ratio"]
        out["trials_no_sct"] = results["trials"]["modes"]["no-sct"]["ratio"]
    if "gc" in results:
        out["project_inside"] = results["gc"]["one_point_over_mj_step"]["project_inside"]
        out["project_outside"] = results["gc"]["one_point_over_mj_step"]["project_outside"]
    if "kmp" in results:
        rows = [r for r in results["kmp"]["rows"] if r["P"] == 1]
        out["kmp_replace_over_null"] = max(rows, key=lambda r: r["N"])["replace_over_null"]
    if "startup" in results:
        out["startup"] = results["startup"]["ratio"]
    if "datasets" in results:
        out["video_over_trial"] = results["datasets"]["video_over_trial"]
    ray = [r for r in results.get("sweep", {}).get("rows", [])
           if r["executor"] == "ray" and r["workers"] == 2]  # fmt: skip
    out["sweep_ray_overhead"] = ray[0]["overhead_vs_pool"] if ray else None
    return out


def summary_line(table: dict[str, float | None]) -> str:
    """One line: ``bench all: sim 0.41, trials_sct 0.27, ...``."""
    cells = [f"{k} {v:.2f}" for k, v in table.items() if v is not None]
    return "bench all: " + ", ".join(cells)


def run_benchmark(quick: bool = False) -> dict[str, Any]:
    """Run every benchmark (their smoke-run sizes if ``quick``); the machine's 1-minute load
    average is kept from before and after, since the machine may be shared."""
    load_before = os.getloadavg()[0]
    results: dict[str, Any] = {}
    for name, (full, short) in RUNS.items():
        result = short() if quick else full()
        if result:
            results[name] = result
    return {
        "ratios": ratios(results),
        "quick": quick,
        "cpus": os.cpu_count(),
        "load_before": load_before,
        "load_after": os.getloadavg()[0],
        **results,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_json_flag(parser, "write every result as one JSON file")
    parser.add_argument(
        "--quick", action="store_true", help="every benchmark's smoke run, no sweep (CI)"
    )


def run(args: argparse.Namespace) -> int:
    from sct_sim.fileio import JSON_REPORT, check_outputs

    check_outputs([("--json", args.json, JSON_REPORT)])
    result = run_benchmark(quick=args.quick)
    for name, module in MODULES.items():
        if name in result:
            print(f"== bench {name}\n{module.format_table(result[name])}\n")
    write_json(args.json, result)
    print(summary_line(result["ratios"]))
    return 0
