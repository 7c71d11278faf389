"""The teleop page's 3-D scene (docs/design.md §8): the MuJoCo bodies (mjviser's
:class:`ViserMujocoScene`, its capsules coarser: :func:`coarse_capsules`), the active
constraint's directrix as a line and its generalized cylinder as a translucent mesh, the TCP
target as a small frame with a green arrow along the directrix, the red correction sphere, and
the path of a demonstration played back. :class:`~sct_sim.ui.page.TeleopPage` decides when to
draw (its redraw loop); this draws.
"""

from __future__ import annotations

import contextlib
import functools
import threading
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh
import viser
from mjviser import ViserMujocoScene

from sct_sim.ui.snapshot import Snapshot

if TYPE_CHECKING:
    from sct_sim.ui.app import TeleopApp

#: Tessellation (around, along) of the capsules the page draws. mjviser meshes a capsule with
#: trimesh's default, 4096 triangles for a 1-cm rod of the wheelchair as for an arm link, and
#: software WebGL then spends half of each frame on the arm and chair (README, *Start-up*).
#: 24 × 12 (576 triangles) still looks round from the page's camera.
CAPSULE_COUNT = (24, 12)
#: Colours of the directrix, a played-back demo's path, the cylinder and the arrow.
MEAN_COLOR = (255, 110, 0)
DEMO_PATH_COLOR = (150, 40, 200)
CYLINDER_COLOR = (30, 120, 255)
CYLINDER_OPACITY = 0.35
ARROW_COLOR = (20, 170, 60)
#: Length of the guidance arrow, m, and how far its direction must turn to be resent.
ARROW_LENGTH = 0.08
ARROW_TOLERANCE = 0.02


_capsule_lock = threading.Lock()


@contextlib.contextmanager
def coarse_capsules(count: tuple[int, int] = CAPSULE_COUNT) -> Iterator[None]:
    """Within the block, ``trimesh.creation.capsule`` meshes with ``count`` unless told otherwise.

    mjviser has no tessellation option; it calls ``trimesh.creation.capsule`` without a count,
    so this is how the page's scene gets its capsules' count. The patch is process-wide while
    the block runs: another thread calling ``capsule()`` without a count then gets this one
    too (sct_sim has no such caller). The original function is back when the block ends,
    whatever happens in it; two blocks in different threads wait for each other rather than
    restore each other's patch.
    """
    with _capsule_lock:
        original = trimesh.creation.capsule
        trimesh.creation.capsule = functools.partial(original, count=list(count))
        try:
            yield
        finally:
            trimesh.creation.capsule = original


class SceneDrawing:
    """The page's drawing of the scene; :class:`~sct_sim.ui.page.TeleopPage` sets these
    attributes up (see its docstring) and calls the methods from its redraw loop."""

    server: viser.ViserServer
    app: TeleopApp
    mesh_updates: int
    cylinder: viser.MeshHandle | None
    mean: viser.LineSegmentsHandle | None
    demo_path: viser.LineSegmentsHandle | None
    target: viser.FrameHandle
    arrow: viser.ArrowsHandle
    sphere: viser.IcosphereHandle
    _mj: ViserMujocoScene | None
    _drawn: dict[str, Any]
    _last_mesh: float
    _last_xpos: np.ndarray | None
    _arrow_from: np.ndarray | None

    @property
    def drawn_scene(self) -> int:
        """The app's ``scene_version`` the MuJoCo scene on the page was built from."""
        return self._drawn["scene"]

    @property
    def drawn_geometry(self) -> int:
        """The app's ``geometry_version`` the cylinder on the page was drawn from."""
        return self._drawn["geometry"]

    def _build_scene(self) -> None:
        for name in ("/bodies", "/fixed_bodies"):
            self.server.scene.remove_by_name(name)
        with coarse_capsules():
            self._mj = ViserMujocoScene(self.server, self.app.sim.model, num_envs=1)
        self._mj.camera_tracking_enabled = False  # keep world coordinates for the overlays
        # mjviser turns on an HDR environment map: it arrives after the first frames, which are
        # then lit differently (a washed-out first frame). The default lights alone light the
        # scene the same way from the first frame on.
        self.server.scene.configure_environment_map(None)
        self._last_xpos = None

    def _build_overlays(self) -> None:
        sc = self.server.scene
        self.target = sc.add_frame(
            "/sct/target", axes_length=0.05, axes_radius=0.004, origin_radius=0.008
        )
        self.arrow = sc.add_arrows(
            "/sct/direction", np.zeros((1, 2, 3)), ARROW_COLOR, shaft_radius=0.005,
            head_radius=0.012, head_length=0.025, visible=False,
        )
        self.sphere = sc.add_icosphere(
            "/sct/correction_point", radius=0.022, color=(230, 20, 20), visible=False
        )

    def _draw_demo_path(self) -> None:
        """The path of the demonstration being played back (its own TCP path, not the
        SCT's tube), hidden when none is."""
        path = self.app.display_demo_path()
        if path is None:
            if self.demo_path is not None and self.demo_path.visible:
                self.demo_path.visible = False
            return
        points = np.stack([path[:-1], path[1:]], axis=1).astype(np.float32)
        self.demo_path = self.server.scene.add_line_segments(
            "/demo/path", points, DEMO_PATH_COLOR, thickness=0.008)

    def _draw_constraint(self) -> None:
        self._draw_demo_path()
        version, cyl = self.app.display_constraint()
        self._drawn["has_constraint"] = cyl is not None
        if cyl is None:  # a hand-coded state: nothing to draw (_show_constraint hides it)
            self._drawn["geometry"] = version
            self._last_mesh = time.monotonic()
            return
        mesh = cyl.to_trimesh(n_around=24)
        vertices = np.asarray(mesh.vertices, dtype=np.float32)
        faces = np.asarray(mesh.faces, dtype=np.uint32)
        points = np.stack([cyl.centers[:-1], cyl.centers[1:]], axis=1).astype(np.float32)
        sc = self.server.scene
        visible = self._drawn["constraint_visible"]
        with self.server.atomic():
            if self.cylinder is None or self.cylinder.faces.shape != faces.shape:
                self.cylinder = sc.add_mesh_simple(
                    "/sct/cylinder", vertices, faces, color=CYLINDER_COLOR,
                    opacity=CYLINDER_OPACITY, cast_shadow=False, receive_shadow=False,
                    visible=visible,
                )
            else:
                self.cylinder.vertices = vertices
            if self.mean is None or self.mean.points.shape != points.shape:
                self.mean = sc.add_line_segments(
                    "/sct/mean", points, MEAN_COLOR, thickness=0.008, visible=visible
                )
            else:
                self.mean.points = points
        self._drawn["geometry"] = version
        self.mesh_updates += 1
        self._last_mesh = time.monotonic()

    def _show_constraint(self, visible: bool) -> None:
        """Recording mode turns the constraint off, and a hand-coded state has none, so the
        page does not draw it then."""
        if visible == self._drawn["constraint_visible"]:
            return
        self._drawn["constraint_visible"] = visible
        for handle in (self.cylinder, self.mean):
            if handle is not None:
                handle.visible = visible

    def _draw_arrow(self, s: Snapshot) -> None:
        """The green arrow: from the target along the directrix, while it goes on."""
        if s.travel_direction is None:
            if self.arrow.visible:
                self.arrow.visible = False
            self._arrow_from = None
            return
        tip = s.target + ARROW_LENGTH * s.travel_direction
        shown = self._arrow_from
        if shown is None or np.abs(np.concatenate([s.target, tip]) - shown).max() > (
            ARROW_TOLERANCE * ARROW_LENGTH
        ):
            self.arrow.points = np.stack([s.target, tip])[None].astype(np.float32)
            self._arrow_from = np.concatenate([s.target, tip])
        if not self.arrow.visible:
            self.arrow.visible = True
