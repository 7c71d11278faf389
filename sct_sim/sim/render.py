"""Headless pictures of a scenario (the command is :mod:`sct_sim.commands.render`).

Rendering uses MuJoCo's offscreen renderer; without a display it needs EGL or OSMesa, chosen
with ``MUJOCO_GL=egl`` / ``MUJOCO_GL=osmesa`` *before* mujoco is first imported (the render
command sets EGL unless told otherwise).
"""

from __future__ import annotations

import io
from pathlib import Path

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError, SctSimError
from sct_sim.fileio import atomic_write_bytes
from sct_sim.sim.simulation import Simulation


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
    renderer = make_renderer(m, width, height)
    try:
        renderer.update_scene(sim.data, camera=camera)
        return renderer.render().copy()
    finally:
        renderer.close()


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """MuJoCo's offscreen renderer of ``width`` x ``height`` pixels.

    Raises:
        SctSimError: When no OpenGL context can be made, saying in one line how to get one.
    """
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # the GL backends raise assorted types
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SctSimError(
            f"cannot create an offscreen OpenGL context ({reason}); set MUJOCO_GL=egl with the "
            "Debian packages libegl1 libgl1 installed, or MUJOCO_GL=osmesa"
        ) from exc


def check_offscreen_gl() -> None:
    """Make (and drop) a tiny offscreen context, before any work that will need one.

    Raises:
        SctSimError: Without a working offscreen OpenGL, saying in one line how to get one.
    """
    import warnings

    with warnings.catch_warnings():  # GLFW warns before failing without a display
        warnings.simplefilter("ignore")
        make_renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16).close()


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an RGB image as PNG atomically (encoded in memory, then
    :func:`~sct_sim.fileio.atomic_write_bytes`)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG", optimize=True)
    return atomic_write_bytes(path, buf.getvalue())
