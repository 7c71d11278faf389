"""``sct-sim adapt``: a simulated corrector adapts an SCT to a scenario in correction mode."""

from __future__ import annotations

import argparse
import json
import math

from sct_sim.errors import InvalidInputError
from sct_sim.fileio import atomic_write_text
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sim import SCENARIOS, load_scenario
from sct_sim.users.corrector import (
    CORRECTION_SETTINGS,
    CORRECTOR_PRESETS,
    Corrector,
    TableView,
    run_correction,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True, help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument("--sct", required=True, help="SCT file to adapt")
    parser.add_argument("--out", required=True, help="adapted SCT file to write")
    parser.add_argument(
        "--user", default="expert", help=f"corrector preset: {', '.join(CORRECTOR_PRESETS)}"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene and the user")
    parser.add_argument(
        "--object-pos",
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="object position on the table (world frame, m); default: the scenario's, jittered",
    )
    parser.add_argument(
        "--max-time", type=float, default=300.0, help="sim seconds the user may spend correcting"
    )
    parser.add_argument("--report", metavar="JSON", help="write the correction report as JSON")


def adapt(
    scenario: str,
    sct_path: str,
    user: str = "expert",
    seed: int = 0,
    max_time_s: float = 300.0,
    object_xy: tuple[float, float] | None = None,
    progress: bool = False,
) -> tuple[SharedControlTemplate, dict]:
    """Run the simulated corrector on ``scenario`` (with the object at ``object_xy`` if given);
    returns the adapted SCT and the report."""
    if user not in CORRECTOR_PRESETS:
        raise InvalidInputError(
            f"unknown corrector {user!r}; valid: {', '.join(CORRECTOR_PRESETS)}"
        )
    if not max_time_s > 0:
        raise InvalidInputError(f"--max-time must be > 0 seconds, got {max_time_s}")
    if seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {seed}")
    sct = SharedControlTemplate.load(sct_path)
    sim = load_scenario(scenario)
    if object_xy is not None and not all(math.isfinite(v) for v in object_xy):
        raise InvalidInputError(f"--object-pos must be 2 finite numbers, got {object_xy}")
    sim.reset(seed=seed, object_xy=object_xy)
    runtime = Runtime(sim, sct, correction=CORRECTION_SETTINGS)
    corrector = Corrector(
        TableView.from_sim(sim),
        sim.object_pose()[0],
        sim.scenario.grasp_height,
        CORRECTOR_PRESETS[user],
        seed=seed,
    )
    report = run_correction(runtime, corrector, max_time_s=max_time_s, progress=progress)
    where = "" if object_xy is None else f" with the object at {tuple(object_xy)}"
    sct.source = f"{sct_path} adapted on {scenario}{where} by the simulated {user} corrector"
    sct.scene = scenario
    report = {
        "scenario": scenario,
        "object_xy": sim.object_pose()[0][:2].tolist(),
        "user": user,
        "seed": seed,
        **report,
    }
    return sct, report


def run(args: argparse.Namespace) -> int:
    xy = tuple(args.object_pos) if args.object_pos else None
    sct, report = adapt(
        args.scenario, args.sct, args.user, args.seed, args.max_time, xy, progress=True
    )
    path = sct.save(args.out)
    state = "satisfied" if report["satisfied"] else "NOT satisfied (time limit)"
    print(
        f"{args.user} corrector on {args.scenario}: {state}; modulation time "
        f"{report['modulation_time_s']:.1f} s (in the mode {report['mode_time_s']:.1f} s), "
        f"{report['n_strokes']} strokes, {report['n_commands']} commands, deformation "
        f"{report['deformation_pct']:.1f} % -> {path}"
    )
    if args.report:
        atomic_write_text(args.report, json.dumps(report, indent=1) + "\n")
    return 0
