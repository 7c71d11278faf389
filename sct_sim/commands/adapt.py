"""``sct-sim adapt``: a simulated corrector adapts an SCT to a scenario in correction mode."""

from __future__ import annotations

import argparse
import json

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
        "--max-time", type=float, default=300.0, help="sim seconds the user may spend correcting"
    )
    parser.add_argument("--report", metavar="JSON", help="write the correction report as JSON")


def adapt(
    scenario: str, sct_path: str, user: str = "expert", seed: int = 0, max_time_s: float = 300.0
) -> tuple[SharedControlTemplate, dict]:
    """Run the simulated corrector on ``scenario``; returns the adapted SCT and the report."""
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
    sim.reset(seed=seed)
    runtime = Runtime(sim, sct, correction=CORRECTION_SETTINGS)
    corrector = Corrector(
        TableView.from_sim(sim),
        sim.object_pose()[0],
        sim.scenario.grasp_height,
        CORRECTOR_PRESETS[user],
        seed=seed,
    )
    report = run_correction(runtime, corrector, max_time_s=max_time_s)
    sct.source = f"{sct_path} adapted on {scenario} by the simulated {user} corrector"
    sct.scene = scenario
    report = {"scenario": scenario, "user": user, "seed": seed, **report}
    return sct, report


def run(args: argparse.Namespace) -> int:
    sct, report = adapt(args.scenario, args.sct, args.user, args.seed, args.max_time)
    path = sct.save(args.out)
    state = "satisfied" if report["satisfied"] else "NOT satisfied (time limit)"
    print(
        f"{args.user} corrector on {args.scenario}: {state}; modulation time "
        f"{report['modulation_time_s']:.1f} s, deformation {report['deformation_pct']:.1f} %, "
        f"{report['n_commands']} commands -> {path}"
    )
    if args.report:
        atomic_write_text(args.report, json.dumps(report, indent=1) + "\n")
    return 0
