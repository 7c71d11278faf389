"""``sct-sim trials``: many randomized headless picks with a simulated user (DESIGN §1, §5)."""

from __future__ import annotations

import argparse

from sct_sim.errors import InvalidInputError
from sct_sim.sim import SCENARIOS
from sct_sim.trials import (
    DEFAULT_SCT,
    TrialConfig,
    format_table,
    plot_results,
    run_trials,
    write_csv,
    write_json,
)
from sct_sim.users import PRESETS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--sct", metavar="PATH", default=str(DEFAULT_SCT), help="SCT file (default: shipped)"
    )
    which.add_argument(
        "--no-sct",
        action="store_true",
        help="baseline: the pilot drives the gripper directly, without the SCT's constraint",
    )
    parser.add_argument("--n", type=int, default=50, help="number of trials")
    parser.add_argument("--seed", type=int, default=0, help="seed of the run (per-trial seeds)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes")
    parser.add_argument("--user", default="expert", help=f"one of {', '.join(PRESETS)}")
    parser.add_argument(
        "--object-pos",
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="fixed object position on the table (world frame, m); default: jittered placement",
    )
    parser.add_argument("--time-limit", type=float, default=30.0, help="seconds per trial")
    parser.add_argument("--out", metavar="PATH", help="write the results as JSON")
    parser.add_argument("--csv", metavar="PATH", help="write one row per trial as CSV")
    parser.add_argument("--plot", metavar="PNG", help="write a success-rate / time figure")


def run(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {args.seed}")
    if args.n <= 0:
        raise InvalidInputError(f"--n must be a number of trials > 0, got {args.n}")
    config = TrialConfig(
        scenario=args.scenario,
        user=args.user,
        sct=None if args.no_sct else args.sct,
        time_limit=args.time_limit,
        object_xy=tuple(args.object_pos) if args.object_pos else None,
    )
    results = run_trials(config, n=args.n, seed=args.seed, workers=args.workers)
    print(format_table(results))
    for path, write in ((args.out, write_json), (args.csv, write_csv), (args.plot, plot_results)):
        if path:
            print(f"wrote {write(results, path)}")
    return 0
