"""``sct-sim record --scripted``: record scripted "kinesthetic" demonstrations to a file."""

from __future__ import annotations

import argparse

from sct_sim.commands.argtypes import MAX_DEMOS, int_in, xy_pair
from sct_sim.errors import InvalidInputError
from sct_sim.sim.scenarios import SCENARIOS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scripted",
        action="store_true",
        help="record with the scripted teacher (the only source on the command line; your own "
             "demonstrations: Record demo on the teleop page)",
    )
    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument(
        "--n", type=int_in(2, MAX_DEMOS), default=5,
        help=f"number of demonstrations (2..{MAX_DEMOS})",
    )
    parser.add_argument(
        "--seed", type=int_in(0), default=0, help="seed of the first demonstration"
    )
    parser.add_argument(
        "--placements", nargs="+", type=xy_pair, metavar="X,Y",
        help="object positions on the table, m; demo k uses the k-th modulo their number "
             "(default: the scene's own placement, jittered)",
    )
    parser.add_argument("--out", required=True, help="output .npz demonstration file")


def run(args: argparse.Namespace) -> int:
    if not args.scripted:
        raise InvalidInputError(
            "the command line records the scripted teacher only: pass --scripted. To record "
            "your own demonstrations, press Record demo on the teleop page (sct-sim teleop), "
            "drive the pick, save it, and sct-sim learn the file (2 or more demonstrations)"
        )
    # Imported here so that ``--help`` and argument errors cost no simulation.
    from tqdm import tqdm

    from sct_sim.demos import DEMO_FILE
    from sct_sim.fileio import check_outputs
    from sct_sim.sim import load_scenario
    from sct_sim.sim.placement import PlacementError, placement_checker
    from sct_sim.sim.recording import record_scripted_demos

    check_outputs([("--out", args.out, DEMO_FILE)])
    sim = load_scenario(args.scenario)
    for xy in args.placements or ():
        try:
            placement_checker(args.scenario).check(xy)
        except PlacementError as exc:
            raise InvalidInputError(f"--placements: {exc}") from None
    with tqdm(total=args.n, desc="recording", unit="demo") as bar:
        demos = record_scripted_demos(
            sim, args.n, seed=args.seed, progress=lambda k: bar.update(1),
            placements=args.placements,
        )
    path = demos.save(args.out)
    lengths = [f"{d.time[-1]:.1f}" for d in demos.demos]
    print(f"wrote {len(demos.demos)} demonstrations ({', '.join(lengths)} s) to {path}")
    return 0
