"""MP4 videos of a simulation: MuJoCo's offscreen renderer, H.264 through PyAV.

A video is encoded in memory and written atomically when it is finished, so a trial that
breaks off leaves no half-written file. The camera follows the gripper and the object: it looks
at the point between them from a fixed direction, from just far enough away to keep both in
the picture, and it moves smoothly (a first-order filter), so the video does not shake with
every tick.
"""

from __future__ import annotations

import io
import weakref

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError, MissingExtraError
from sct_sim.fileio import FileKind, read_head
from sct_sim.sim.render import make_renderer
from sct_sim.sim.simulation import Simulation

#: Frames per second of the videos: 25 (every fourth tick at the 100 Hz control rate).
FPS = 25
#: H.264 quality, lower is better: 28 keeps a 10 s trial at 640 x 480 well under 1 MB.
CRF = 28
#: Direction the camera looks in, degrees (azimuth about z, elevation): across the approach
#: (which runs along +x, away from the chair), from above the table, so that the fingers and
#: the object stand side by side and neither hides the other.
VIEW_AZIMUTH, VIEW_ELEVATION = 100.0, -28.0
#: Camera distance: this factor times the span of the gripper and the object plus a margin,
#: m, within bounds.
VIEW_SPAN, VIEW_MARGIN_M, VIEW_MIN_M, VIEW_MAX_M = 1.3, 0.5, 0.7, 2.0
#: How far the camera moves toward its goal each frame (first-order filter, per frame).
VIEW_SMOOTHING = 0.25


def _is_mp4(path) -> bool:
    head = read_head(path, 12)
    return len(head) == 12 and head[4:8] == b"ftyp"


#: What a video output may replace (:func:`sct_sim.fileio.check_outputs`).
MP4_FILE = FileKind("an MP4 video", _is_mp4)


#: One renderer per simulation and frame size, kept while the simulation lives: making an
#: OpenGL context costs about a second on software OpenGL, as much as a short trial.
_RENDERERS: weakref.WeakKeyDictionary[Simulation, dict[tuple[int, int], mujoco.Renderer]] = (
    weakref.WeakKeyDictionary())


def _renderer(sim: Simulation, width: int, height: int) -> mujoco.Renderer:
    kept = _RENDERERS.setdefault(sim, {})
    if (width, height) not in kept:
        # Software OpenGL (no GPU) spends most of a frame on multisampling, shadows and
        # reflections: without them a frame takes a third of the time (docs/design.md §7.5).
        quality = sim.model.vis.quality
        samples, quality.offsamples = quality.offsamples, 0  # read when the context is made
        try:
            renderer = make_renderer(sim.model, width, height)
        finally:
            quality.offsamples = samples
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            renderer.scene.flags[flag] = 0
        kept[(width, height)] = renderer
    return kept[(width, height)]


def _import_av():
    try:
        import av
    except ImportError:  # declared in pyproject; a partial install lacks it
        raise MissingExtraError("videos need PyAV: pip install av") from None
    return av


class VideoRecorder:
    """Renders frames of ``sim`` into an MP4 kept in memory.

    Args:
        sim: The simulation to film.
        width, height: Frame size, pixels (even numbers, for H.264's 4:2:0 chroma).
        fps: Frame rate; a frame is taken every round(1 / (fps · control_dt)) ticks.

    Raises:
        InvalidInputError: On an odd or too large size.
        SctSimError: Without a working offscreen OpenGL (the message says how to get one).
    """

    def __init__(self, sim: Simulation, width: int = 640, height: int = 480,
                 fps: int = FPS) -> None:
        g = sim.model.vis.global_
        if width % 2 or height % 2 or not (0 < width <= g.offwidth and 0 < height <= g.offheight):
            raise InvalidInputError(f"video size must be even and within {g.offwidth}x"
                                    f"{g.offheight}, got {width}x{height}")
        av = _import_av()
        self.sim = sim
        self.every = max(1, round(1.0 / (fps * sim.control_dt)))
        self._renderer = _renderer(sim, width, height)
        self._buf = io.BytesIO()
        self._out = av.open(self._buf, "w", format="mp4")
        self._stream = self._out.add_stream("libx264", rate=fps)
        self._stream.width, self._stream.height = width, height
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(CRF), "preset": "veryfast"}
        self._frame_type = av.VideoFrame
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = VIEW_AZIMUTH, VIEW_ELEVATION
        self._goal_seen = False
        self.frames = 0
        self._ticks = 0

    def _aim(self) -> None:
        tcp, obj = self.sim.tcp_pose()[0], self.sim.object_pose()[0]
        lookat = 0.5 * (tcp + obj)
        span = VIEW_SPAN * float(np.linalg.norm(tcp - obj)) + VIEW_MARGIN_M
        distance = float(np.clip(span, VIEW_MIN_M, VIEW_MAX_M))
        if not self._goal_seen:
            self.camera.lookat[:], self.camera.distance = lookat, distance
            self._goal_seen = True
            return
        a = VIEW_SMOOTHING
        self.camera.lookat[:] = (1 - a) * self.camera.lookat + a * lookat
        self.camera.distance = (1 - a) * self.camera.distance + a * distance

    def render(self) -> np.ndarray:
        """The current state through the following camera, (height, width, 3) uint8."""
        self._aim()
        self._renderer.update_scene(self.sim.data, camera=self.camera)
        return self._renderer.render()

    def encode(self, image: np.ndarray) -> None:
        """Append ``image`` to the video as its next frame."""
        for packet in self._stream.encode(self._frame_type.from_ndarray(image, format="rgb24")):
            self._out.mux(packet)
        self.frames += 1

    def frame(self) -> None:
        """Render and encode the current state as the next frame."""
        self.encode(self.render())

    def tick(self) -> None:
        """Call once per control tick: takes every :attr:`every`-th tick as a frame."""
        if self._ticks % self.every == 0:
            self.frame()
        self._ticks += 1

    def finish(self) -> bytes:
        """Flush the encoder; the MP4 file's bytes. The recorder is closed afterwards (the
        renderer is kept for the simulation's next video)."""
        if self.frames == 0:
            self.frame()
        for packet in self._stream.encode():
            self._out.mux(packet)
        self._out.close()
        return self._buf.getvalue()

    def close(self) -> None:
        """Release the encoder without a file (an aborted recording)."""
        self._out.close()


__all__ = ["FPS", "MP4_FILE", "VideoRecorder"]
