"""``sct-sim sweep``: success maps over object placements x pilots x SCTs (issue #13)."""

from __future__ import annotations

import argparse

from sct_sim.commands.argtypes import (
    MAX_TIME_LIMIT_S,
    finite_float,
    float_in,
    int_in,
    registered,
    sct_file,
)
from sct_sim.errors import InvalidInputError
from sct_sim.sim.scenarios import SCENARIOS, get_scenario
from sct_sim.trials.executors import EXECUTORS
from sct_sim.trials.stats import MAX_TRIALS
from sct_sim.users import PILOTS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sct", metavar="PATH", action="append", default=[], type=sct_file,
        help="SCT file or shipped SCT name (repeatable)"
    )
    parser.add_argument(
        "--no-sct-baseline",
        action="store_true",
        help="do not run the no-SCT baseline (direct teleop) beside each SCT",
    )
    parser.add_argument(
        "--user", action="append", required=True, type=registered(PILOTS),
        help=f"pilot, repeatable: {', '.join(PILOTS)}",
    )
    for axis in ("x", "y"):
        parser.add_argument(
            f"--{axis}",
            nargs=2,
            type=finite_float,
            required=True,
            metavar=(f"{axis.upper()}0", f"{axis.upper()}1"),
            help=f"object {axis} range, both ends included (world frame, m)",
        )
    parser.add_argument("--step", type=float, required=True, help="grid step (at most), m")
    parser.add_argument(
        "--n", type=int_in(1, MAX_TRIALS), required=True, help=f"trials per cell (1..{MAX_TRIALS})"
    )
    parser.add_argument(
        "--seed", type=int_in(0), default=0, help="seed of the per-trial seeds"
    )
    parser.add_argument("--out", metavar="DIR", required=True, help="output folder (resumable)")
    parser.add_argument("--executor", choices=EXECUTORS, default="pool", help="where trials run")
    parser.add_argument(
        "--ray-address", metavar="ADDR", help="an existing Ray cluster (default: a local Ray)"
    )
    parser.add_argument(
        "--workers", type=int_in(1), default=1, help="worker processes / Ray CPUs"
    )
    parser.add_argument(
        "--scenario", default="cup-edge", help=f"scene of the trials: {', '.join(SCENARIOS)}"
    )
    parser.add_argument(
        "--time-limit", type=float_in(0.0, MAX_TIME_LIMIT_S),
        help="seconds per trial (default: 30 for a pick, 90 for a drink)"
    )


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no trial machinery.
    from sct_sim.commands.trials import capped_workers
    from sct_sim.trials.executors import make_executor
    from sct_sim.trials.judge import TIME_LIMITS
    from sct_sim.trials.sweep import (
        SweepSpec,
        check_out_dir,
        format_summary,
        grid_points,
        run_sweep,
    )

    workers = capped_workers(args, "sweep")
    if args.ray_address and args.executor != "ray":
        raise InvalidInputError("--ray-address needs --executor ray")
    try:
        (x0, x1), (y0, y1) = args.x, args.y
        xs = grid_points(x0, x1, args.step)
        ys = grid_points(y0, y1, args.step)
    except InvalidInputError as exc:
        raise InvalidInputError(f"--x/--y/--step: {exc}") from None
    spec = SweepSpec(
        scenario=args.scenario,
        scts=tuple(args.sct),
        baseline=not args.no_sct_baseline,
        users=tuple(args.user),
        xs=tuple(xs),
        ys=tuple(ys),
        n=args.n,
        seed=args.seed,
        time_limit=args.time_limit if args.time_limit is not None else
        TIME_LIMITS[get_scenario(args.scenario).task],
    )
    spec.validate()  # everything the user typed is checked before a worker or Ray starts
    check_out_dir(args.out, spec)
    executor = make_executor(args.executor, workers, args.ray_address)
    try:
        summary = run_sweep(spec, args.out, executor)
    finally:
        executor.close()
    print(format_summary(summary))
    return 0
