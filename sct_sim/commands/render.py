"""``sct-sim render --scenario S --out frame.png``: a headless picture of a scenario.

MuJoCo chooses its OpenGL backend when it is first imported, so this command asks for EGL
(no display needed) before anything imports it, unless ``MUJOCO_GL`` is already set (e.g.
``MUJOCO_GL=osmesa``).
"""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

os.environ.setdefault("MUJOCO_GL", "egl")

# ruff: noqa: E402
from sct_sim.commands.argtypes import int_in
from sct_sim.sim.scenarios import SCENARIOS

if TYPE_CHECKING:
    from sct_sim.sim import Simulation


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--width", type=int, default=640, help="image width, pixels")
    parser.add_argument("--height", type=int, default=480, help="image height, pixels")
    parser.add_argument(
        "--camera", default="overview", help="named camera: overview, side (drink scenes: drink)"
    )
    parser.add_argument(
        "--at",
        default="rest",
        choices=("rest", "home", "grasp", "drink"),
        help="arm at a keyframe, at the grasp after the scripted approach, or (scenes with a "
        "person) holding the cup tipped at the mouth in the scripted drink (default rest)",
    )
    parser.add_argument(
        "--seed", type=int_in(0), default=0, help="seed of the reset (object and arm jitter)"
    )


def _approach_to_grasp(sim: Simulation) -> None:
    """Run the scripted approach (gripper open) up to the grasp pose and let it settle."""
    from sct_sim.sim.scripted import densify, nominal_approach, run_targets

    start = sim.tcp_pose()
    wps = nominal_approach(sim.object_pose()[0], sim.scenario.grasp_height)
    pos, quat, closed = densify(wps, sim.control_dt, *start)
    run_targets(sim, pos, quat, closed)
    for _ in range(20):
        sim.step(pos[-1], quat[-1], False)


def _drink_to_the_mouth(sim: Simulation) -> None:
    """Run the nominal scripted drink until the cup is tipped at the mouth."""
    from sct_sim.sim.scripted_drink import DrinkVariation, drink_plan

    variation = DrinkVariation()
    pos, quat, closed, phases = drink_plan(sim, variation)
    for i in range(len(pos)):
        sim.step(pos[i], quat[i], bool(closed[i]))
        if phases[i] == "tilt" and sim.tilt_deg() >= variation.tilt_deg - 1.0:
            return


def run(args: argparse.Namespace) -> int:
    # Imported here so that ``--help`` and argument errors cost no MuJoCo.
    from sct_sim.fileio import PNG_FILE, check_outputs
    from sct_sim.sim import load_scenario
    from sct_sim.sim.render import render_frame, save_png

    check_outputs([("--out", args.out, PNG_FILE)])
    sim = load_scenario(args.scenario)
    keyframe = "home" if args.at == "home" else "rest"
    sim.reset(seed=args.seed, keyframe=keyframe, start_jitter=False)
    if args.at == "grasp":
        _approach_to_grasp(sim)
    elif args.at == "drink":
        _drink_to_the_mouth(sim)
    save_png(render_frame(sim, args.width, args.height, args.camera), args.out)
    print(f"wrote {args.out} ({args.width}x{args.height}, {args.scenario}, camera {args.camera})")
    return 0
