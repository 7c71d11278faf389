"""Headless pictures of a scenario: ``sct-sim render --scenario S --out frame.png``.

Rendering uses MuJoCo's offscreen renderer; without a display it needs EGL (``MUJOCO_GL=egl``,
the default that :mod:`sct_sim.sim` sets) or OSMesa (``MUJOCO_GL=osmesa``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError, SctSimError
from sct_sim.sim.scenarios import SCENARIOS
from sct_sim.sim.simulation import Simulation, load_scenario


def render_frame(
    sim: Simulation, width: int = 640, height: int = 480, camera: str = "overview"
) -> np.ndarray:
    """Render the current state as an RGB image (height, width, 3), uint8.

    Raises:
        InvalidInputError: On an unknown camera or a size beyond the offscreen buffer.
        SctSimError: When no OpenGL context can be made (no EGL / OSMesa).
    """
    m = sim.model
    cameras = [m.camera(i).name for i in range(m.ncam)]
    if camera not in cameras:
        raise InvalidInputError(f"unknown camera {camera!r}; valid cameras: {', '.join(cameras)}")
    if not (0 < width <= m.vis.global_.offwidth and 0 < height <= m.vis.global_.offheight):
        raise InvalidInputError(
            f"image size must be within {m.vis.global_.offwidth}x{m.vis.global_.offheight}, "
            f"got {width}x{height}"
        )
    try:
        renderer = mujoco.Renderer(m, height=height, width=width)
    except Exception as exc:  # the GL backends raise assorted types
        raise SctSimError(
            f"cannot create an OpenGL context ({exc}); install libegl1 and set MUJOCO_GL=egl, "
            "or use MUJOCO_GL=osmesa"
        ) from exc
    try:
        renderer.update_scene(sim.data, camera=camera)
        return renderer.render().copy()
    finally:
        renderer.close()


def save_png(image: np.ndarray, path: str | Path) -> None:
    """Write an RGB image as PNG atomically (temp file + rename)."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        Image.fromarray(image).save(tmp, format="PNG", optimize=True)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a picture is meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--width", type=int, default=640, help="image width, pixels")
    parser.add_argument("--height", type=int, default=480, help="image height, pixels")
    parser.add_argument("--camera", default="overview", help="named camera (overview, side)")
    parser.add_argument(
        "--at",
        default="rest",
        choices=("rest", "home", "grasp"),
        help="arm at a keyframe, or at the grasp after the scripted approach (default rest)",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the reset (object and arm jitter)"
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


def run(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {args.seed}")
    sim = load_scenario(args.scenario)
    keyframe = "home" if args.at == "home" else "rest"
    sim.reset(seed=args.seed, keyframe=keyframe, start_jitter=False)
    if args.at == "grasp":
        _approach_to_grasp(sim)
    save_png(render_frame(sim, args.width, args.height, args.camera), args.out)
    print(f"wrote {args.out} ({args.width}x{args.height}, {args.scenario}, camera {args.camera})")
    return 0
