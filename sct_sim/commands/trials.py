"""``sct-sim trials``: many randomized headless picks with a simulated user
(docs/design.md §6.1)."""

from __future__ import annotations

import argparse
import os
import sys

# --video renders offscreen: MuJoCo takes its OpenGL backend when first imported (as render).
os.environ.setdefault("MUJOCO_GL", "egl")

# ruff: noqa: E402
from sct_sim.commands.argtypes import (
    MAX_TIME_LIMIT_S,
    check_object_pos,
    finite_float,
    float_in,
    int_in,
    registered,
    sct_file,
)
from sct_sim.errors import SctSimError
from sct_sim.sim.scenarios import SCENARIOS, get_scenario
from sct_sim.trials.stats import MAX_TRIALS
from sct_sim.users import PILOTS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--sct", metavar="PATH", type=sct_file,
        help="SCT file, or a shipped one by name (default: the scenario's task's, pick_cup or "
             "drink_cup)"
    )
    which.add_argument(
        "--no-sct",
        action="store_true",
        help="baseline: the pilot drives the gripper directly, without the SCT's constraint "
             "(on a drinking scenario with the usual mode button: the stick translates or "
             "rotates)",
    )
    parser.add_argument(
        "--n", type=int_in(1, MAX_TRIALS), default=50, help=f"number of trials (1..{MAX_TRIALS})"
    )
    parser.add_argument(
        "--seed", type=int_in(0), default=0, help="seed of the run (per-trial seeds)"
    )
    parser.add_argument(
        "--workers", type=int_in(1), default=1, help="worker processes (at most the CPU count)"
    )
    parser.add_argument(
        "--user", default="expert", type=registered(PILOTS), help=f"one of {', '.join(PILOTS)}"
    )
    parser.add_argument(
        "--object-pos",
        nargs=2,
        type=finite_float,
        metavar=("X", "Y"),
        help="fixed object position on the table (world frame, m); default: jittered placement",
    )
    parser.add_argument(
        "--time-limit", type=float_in(0.0, MAX_TIME_LIMIT_S),
        help="seconds per trial (default: 30 for a pick, 90 for a drink)"
    )
    parser.add_argument("--out", metavar="PATH", help="write the results as JSON")
    parser.add_argument("--csv", metavar="PATH", help="write one row per trial as CSV")
    parser.add_argument("--plot", metavar="PNG", help="write a success-rate / time figure")
    for flag, what in (("--record", "each trial's episode as a one-demonstration .npz (plays "
                        "back and exports like demonstrations)"),
                       ("--video", "one MP4 per trial (offscreen rendering: MUJOCO_GL=egl)"),
                       ("--plot-episodes", "one PNG per trial: the TCP path in the tube, "
                        "command and SCT state over time")):
        parser.add_argument(flag, metavar="DIR", help=f"a new or empty folder: {what}; files "
                            "are named trial<index>_seed<seed>_<outcome>")


def capped_workers(args: argparse.Namespace, command: str) -> int:
    """The ``--workers`` to use: capped at the CPU count, with a warning (argparse has checked
    ``--seed``, ``--n`` and ``--workers`` themselves)."""
    from sct_sim.trials.executors import available_cpus

    cpus = available_cpus()
    if args.workers > cpus and not getattr(args, "ray_address", None):
        print(
            f"sct-sim {command}: warning: --workers {args.workers} is more than the {cpus} "
            f"CPUs here; using {cpus}",
            file=sys.stderr,
        )
        return cpus
    return args.workers


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no trial machinery.
    from sct_sim.fileio import check_output_dir, check_outputs
    from sct_sim.resources import default_sct
    from sct_sim.trials import TrialConfig, format_table, run_trials
    from sct_sim.trials.episodes import EpisodeOutputs
    from sct_sim.trials.judge import TIME_LIMITS
    from sct_sim.trials.output import OUTPUT_KINDS, write_outputs

    workers = capped_workers(args, "trials")
    wanted = {"json": args.out, "csv": args.csv, "png": args.plot}
    flags = {"json": "--out", "csv": "--csv", "png": "--plot"}
    get_scenario(args.scenario)  # a one-line error before anything else
    check_outputs(
        [(flags[k], p, OUTPUT_KINDS[k][0]) for k, p in wanted.items()],
        [("--sct", None if args.no_sct else args.sct)],
    )
    folders = {flag: check_output_dir(flag, getattr(args, flag[2:].replace("-", "_")))
               for flag in ("--record", "--video", "--plot-episodes")}
    if args.video:
        from sct_sim.sim.render import check_offscreen_gl

        try:
            check_offscreen_gl()
        except SctSimError as exc:
            raise SctSimError(f"--video: {exc}") from None
    check_object_pos(args.scenario, args.object_pos)
    task = get_scenario(args.scenario).task
    config = TrialConfig(
        scenario=args.scenario,
        user=args.user,
        sct=None if args.no_sct else (args.sct or str(default_sct(task))),
        time_limit=args.time_limit if args.time_limit is not None else TIME_LIMITS[task],
        object_xy=tuple(args.object_pos) if args.object_pos else None,
    )
    record, video, plots = (None if p is None else str(p) for p in folders.values())
    episodes = EpisodeOutputs(record_dir=record, video_dir=video, plot_dir=plots)
    results = run_trials(config, n=args.n, seed=args.seed, workers=workers,
                         episodes=episodes if episodes else None)
    print(format_table(results))
    for path in write_outputs(results, wanted):
        print(f"wrote {path}")
    return 0
