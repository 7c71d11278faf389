"""``sct-sim adapt``: a simulated corrector adapts an SCT to a scenario in correction mode."""

from __future__ import annotations

import argparse
import json

from sct_sim.commands.argtypes import (
    MAX_CORRECTION_S,
    check_object_pos,
    finite_float,
    float_in,
    int_in,
    registered,
    sct_file,
)
from sct_sim.sim.scenarios import SCENARIOS, get_scenario
from sct_sim.users import CORRECTORS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument(
        "--sct", required=True, type=sct_file,
        help="SCT file to adapt, or a shipped one by name (pick_cup_object, ...)",
    )
    parser.add_argument("--out", required=True, help="adapted SCT file to write")
    parser.add_argument(
        "--user", default="expert", type=registered(CORRECTORS),
        help=f"corrector: {', '.join(CORRECTORS)}",
    )
    parser.add_argument(
        "--seed", type=int_in(0), default=0, help="seed of the scene and the user"
    )
    parser.add_argument(
        "--object-pos",
        nargs=2,
        type=finite_float,
        metavar=("X", "Y"),
        help="object position on the table (world frame, m); default: the scenario's, jittered",
    )
    parser.add_argument(
        "--max-time", type=float_in(0.0, MAX_CORRECTION_S), default=300.0,
        help="sim seconds the user may spend correcting",
    )
    parser.add_argument("--report", metavar="JSON", help="write the correction report as JSON")


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no simulation.
    from sct_sim.fileio import JSON_REPORT, atomic_write_many, check_outputs
    from sct_sim.sct.sct_file import SCT_FILE
    from sct_sim.users.adapt import adapt

    get_scenario(args.scenario)  # a one-line error before anything else
    check_outputs(
        [("--out", args.out, SCT_FILE), ("--report", args.report, JSON_REPORT)],
        [("--sct", args.sct)],
    )
    check_object_pos(args.scenario, args.object_pos)
    xy = tuple(args.object_pos) if args.object_pos else None
    sct, report = adapt(
        args.scenario, args.sct, args.user, args.seed, args.max_time, xy, progress=True
    )
    files = [(args.out, sct.to_json().encode())]
    if args.report:
        files.append((args.report, (json.dumps(report, indent=1) + "\n").encode()))
    path = atomic_write_many(files)[0]  # the SCT and its report, all or none
    verdict = "satisfied" if report["satisfied"] else "NOT satisfied (time limit)"
    print(
        f"{args.user} corrector on {args.scenario}, state {report['state']!r}: {verdict}; "
        f"modulation time "
        f"{report['modulation_time_s']:.1f} s (in the mode {report['mode_time_s']:.1f} s), "
        f"{report['n_strokes']} strokes, {report['n_commands']} commands, deformation "
        f"{report['deformation_pct']:.1f} % -> {path}"
    )
    return 0
