"""``sct-sim bench startup``: how long the command line takes to start, against its imports.

Measured in one run, in interleaved rounds so that both figures see the same machine load: the
wall time of a fresh ``python -m sct_sim.cli trials --help`` and of a fresh ``python -c "import
numpy, mujoco, mink"`` (the libraries any trial needs, the floor of a start), each in a new
process of this interpreter; reported as medians and as the median of the per-round ratios.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

from sct_sim.benchmarks.report import add_json_flag, measure_and_report

COMMAND = ("-m", "sct_sim.cli", "trials", "--help")
IMPORTS = ("-c", "import numpy, mujoco, mink")


def _wall(args: tuple[str, ...]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *args], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def run_benchmark(rounds: int = 7, progress: bool = True) -> dict:
    """Time ``rounds`` starts of each, alternating which goes first."""
    from tqdm import tqdm  # here: this benchmark's own --help stays light

    help_s, imports_s, ratios = [], [], []
    for r in tqdm(range(rounds), desc="bench startup", disable=not progress):
        if r % 2:
            t_help, t_imp = _wall(COMMAND), _wall(IMPORTS)
        else:
            t_imp, t_help = _wall(IMPORTS), _wall(COMMAND)
        help_s.append(t_help)
        imports_s.append(t_imp)
        ratios.append(t_help / t_imp)
    return {
        "trials_help_s": statistics.median(help_s),
        "imports_s": statistics.median(imports_s),
        "ratio": statistics.median(ratios),
        "rounds": rounds,
    }


def format_table(result: dict) -> str:
    r = result
    imports = 'python -c "import numpy, mujoco, mink"'
    rounds = f"ratio (median of {r['rounds']} rounds)"
    return "\n".join(
        [
            f"{'fresh process':<42} {'median s':>9}",
            f"{'sct-sim trials --help':<42} {r['trials_help_s']:>9.3f}",
            f"{imports:<42} {r['imports_s']:>9.3f}",
            f"{rounds:<42} {r['ratio']:>9.2f}",
        ]
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_json_flag(parser)
    parser.add_argument("--quick", action="store_true", help="three rounds (a smoke run)")


def run(args: argparse.Namespace) -> int:
    return measure_and_report(args, lambda: run_benchmark(rounds=3 if args.quick else 7),
                              format_table)
