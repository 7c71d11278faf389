"""The viser page of the teleop session: a thin layer over :class:`~sct_sim.ui.app.TeleopApp`.

What is drawn (DESIGN §7): the MuJoCo scene (mjviser's :class:`ViserMujocoScene`), the active
constraint's directrix (the KMP mean) as a line and its generalized cylinder as a translucent
mesh, the TCP target as a small frame, and in correction mode the red sphere at μ(ŝ) with the
live bent mean and cylinder. Body poses are sent at ~30 Hz; the cylinder only when the app's
``geometry_version`` changes, at most every :data:`MESH_PERIOD_S`.

The joystick: every browser gets its own transform-controls knob (translation only). Its offset
from the anchor divided by :data:`KNOB_RADIUS` (clipped to [−1, 1]) is the command; on release
it springs back and the command is zero. Hold-to-move buttons (viser ``on_hold``) and
command-palette hotkeys deflect one axis each; viser has no key-up events, so a key press
deflects its axis for :data:`~sct_sim.ui.app.KEY_LEASE_S` and the browser's key repeat
renews it.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import viser
from mjviser import ViserMujocoScene

from sct_sim.sim import SCENARIOS
from sct_sim.ui.app import KEY_LEASE_S, Snapshot, TeleopApp

#: Where the joystick knob rests (world, m): right of the chair, in front of its wheel; from the
#: initial camera it stays left of the GUI panel in 4:3 and 16:9 windows.
KNOB_ANCHOR = np.array([0.30, -1.05, 0.70])
#: Size of the knob's gizmo (its arrows' length), m.
KNOB_SCALE = 0.12
#: Knob offset giving full deflection, m.
KNOB_RADIUS = 0.10
#: Seconds between redraws of the pose stream (~30 Hz).
FRAME_PERIOD_S = 1.0 / 30.0
#: Body motions smaller than these are not sent: 0.1 mm, and 1e-3 in a rotation-matrix entry
#: (0.06°; a cup resting on the table chatters by ~5e-5 per frame).
POSE_TOLERANCE_M = 1e-4
POSE_TOLERANCE_ROT = 1e-3
#: Minimum seconds between two cylinder mesh uploads (correction ticks change it each tick).
MESH_PERIOD_S = 0.1
#: Seconds between status panel refreshes.
STATUS_PERIOD_S = 0.2
#: Initial camera: behind and right of the chair, looking at the table.
CAMERA_POSITION = (0.42, -1.40, 0.98)
CAMERA_LOOK_AT = (0.66, -0.58, 0.68)

MEAN_COLOR = (255, 110, 0)
CYLINDER_COLOR = (30, 120, 255)
CYLINDER_OPACITY = 0.35

#: (label, axis, sign, hotkey) of the hold buttons and hotkeys; +x is forward, +y left.
AXES = (
    ("+x forward", 0, +1.0, "I"),
    ("-x back", 0, -1.0, "K"),
    ("+y left", 1, +1.0, "J"),
    ("-y right", 1, -1.0, "L"),
    ("+z up", 2, +1.0, "U"),
    ("-z down", 2, -1.0, "O"),
)


def knob_command(position: np.ndarray, anchor: np.ndarray = KNOB_ANCHOR,
                 radius: float = KNOB_RADIUS) -> np.ndarray:
    """Joystick command of a knob at ``position``: offset from the anchor / radius, clipped.

    NaN stays NaN (the sim thread rejects it with a notice), so nothing is hidden here.
    """
    offset = np.asarray(position, dtype=float) - anchor
    return np.clip(offset / radius, -1.0, 1.0)


def _fmt(x: float | None, unit: str = "", digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}{unit}"


def status_markdown(s: Snapshot) -> str:
    """The status panel's text."""
    tcp = ", ".join(f"{v:+.3f}" for v in s.tcp_pos)
    lines = [
        f"**mode** {s.mode} · **state** {s.state} · **scenario** {s.scenario}",
        f"**ŝ** {_fmt(s.s_hat)} · **deformation** {s.deformation_pct:.1f} % · "
        f"**modulation time** {_fmt(s.modulation_time_s, ' s', 1)}",
        f"**sim time** {s.sim_time:.1f} s · **TCP** ({tcp}) m",
    ]
    if s.mode == "recording":
        lines.append(f"**recorded** {s.recorded_samples} samples")
    if s.mode == "playback":
        lines.append(f"**sample** {s.playback_index + 1} / {s.playback_length}")
    if s.notice:
        lines.append(f"_{s.notice}_")
    return "  \n".join(lines)


class TeleopPage:
    """Builds the page on ``server`` and keeps it in sync with ``app``.

    Args:
        server: A running viser server (bind it to loopback unless exposure is intended).
        app: The session logic.
        environment_map: Use viser's default HDR lighting; tests pass False because software
            WebGL spends seconds on it.

    Attributes:
        mesh_updates: How many times the cylinder mesh was uploaded (tests read it).
        cylinder: The cylinder's mesh handle.
        mean: The directrix line handle.
    """

    def __init__(
        self, server: viser.ViserServer, app: TeleopApp, *, environment_map: bool = True
    ) -> None:
        self.server, self.app = server, app
        self.environment_map = environment_map
        self.mesh_updates = 0
        self.cylinder: viser.MeshHandle | None = None
        self.mean: viser.LineSegmentsHandle | None = None
        self._mj: ViserMujocoScene | None = None
        self._drawn: dict[str, Any] = {"scene": -1, "geometry": -1, "pilot": "?"}
        self._last_mesh = 0.0
        self._last_status = 0.0
        self._last_xpos: np.ndarray | None = None
        self._last_xmat: np.ndarray | None = None
        self._knobs: dict[int, viser.TransformControlsHandle] = {}
        self._roles: dict[int, viser.GuiMarkdownHandle] = {}
        self._stop = threading.Event()

        cam = server.initial_camera
        cam.position, cam.look_at, cam.up = CAMERA_POSITION, CAMERA_LOOK_AT, (0.0, 0.0, 1.0)
        server.scene.set_up_direction("+z")
        self._build_overlays()
        self._build_gui()
        self._sync(force=True)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self._thread = threading.Thread(target=self._loop, name="sct-sim-page", daemon=True)
        self._thread.start()

    @property
    def drawn_scene(self) -> int:
        """The app's ``scene_version`` the MuJoCo scene on the page was built from."""
        return self._drawn["scene"]

    @property
    def drawn_geometry(self) -> int:
        """The app's ``geometry_version`` the cylinder on the page was drawn from."""
        return self._drawn["geometry"]

    def close(self) -> None:
        """Stop the redraw thread."""
        self._stop.set()
        self._thread.join(timeout=5.0)

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> None:
        for name in ("/bodies", "/fixed_bodies"):
            self.server.scene.remove_by_name(name)
        self._mj = ViserMujocoScene(self.server, self.app.sim.model, num_envs=1)
        self._mj.camera_tracking_enabled = False  # keep world coordinates for the overlays
        if not self.environment_map:
            self.server.scene.configure_environment_map(None)
        self._last_xpos = None

    def _build_overlays(self) -> None:
        sc = self.server.scene
        self.target = sc.add_frame(
            "/sct/target", axes_length=0.05, axes_radius=0.004, origin_radius=0.008
        )
        self.sphere = sc.add_icosphere(
            "/sct/correction_point", radius=0.022, color=(230, 20, 20), visible=False
        )
        sc.add_icosphere(
            "/joystick/range", radius=KNOB_RADIUS, color=(200, 200, 200), opacity=0.15,
            position=KNOB_ANCHOR, cast_shadow=False, receive_shadow=False,
        )
        sc.add_label("/joystick/label", "joystick: drag the knob",
                     position=KNOB_ANCHOR + [0, 0, KNOB_RADIUS + 0.04])

    def _draw_constraint(self) -> None:
        version, cyl = self.app.display_constraint()
        mesh = cyl.to_trimesh(n_around=24)
        vertices = np.asarray(mesh.vertices, dtype=np.float32)
        faces = np.asarray(mesh.faces, dtype=np.uint32)
        points = np.stack([cyl.centers[:-1], cyl.centers[1:]], axis=1).astype(np.float32)
        sc = self.server.scene
        with self.server.atomic():
            if self.cylinder is None or self.cylinder.faces.shape != faces.shape:
                self.cylinder = sc.add_mesh_simple(
                    "/sct/cylinder", vertices, faces, color=CYLINDER_COLOR,
                    opacity=CYLINDER_OPACITY, cast_shadow=False, receive_shadow=False,
                )
            else:
                self.cylinder.vertices = vertices
            if self.mean is None or self.mean.points.shape != points.shape:
                self.mean = sc.add_line_segments(
                    "/sct/mean", points, MEAN_COLOR, thickness=0.008
                )
            else:
                self.mean.points = points
        self._drawn["geometry"] = version
        self.mesh_updates += 1
        self._last_mesh = time.monotonic()

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui, app = self.server.gui, self.app
        gui.configure_theme(control_width="large", show_share_button=False)
        with gui.add_folder("Status"):
            self.status = gui.add_markdown("starting…")
        with gui.add_folder("Joystick (hold)"):
            for label, axis, sign, _key in AXES:
                self._bind_axis(gui.add_button(label), axis, sign)
        with gui.add_folder("Shared control"):
            self.grasp = gui.add_button("Grasp / next state", color="green")
            self.grasp.on_click(lambda e: app.trigger(e.client_id))
            self.correct = gui.add_button("Enter correction mode", color="red")
            self.correct.on_click(lambda e: app.toggle_correction(e.client_id))
            gui.add_button("Undo correction").on_click(lambda e: app.undo(e.client_id))
            gui.add_button("Reset").on_click(lambda e: app.reset(e.client_id))
            self.sct_path = gui.add_text("SCT path", "pick_cup_corrected.json")
            gui.add_button("Save SCT").on_click(
                lambda e: app.save(e.client_id, self.sct_path.value)
            )
            self.scenario = gui.add_dropdown(
                "Scenario", tuple(SCENARIOS), initial_value=app.scenario
            )
            self.scenario.on_update(lambda e: app.set_scenario(e.client_id, e.target.value))
            gui.add_button("Hand over control").on_click(lambda e: app.hand_over(e.client_id))
        with gui.add_folder("Demonstrations", expand_by_default=False):
            self.demo_path = gui.add_text("Demo file", "browser_demos.npz")
            gui.add_button("Record demo").on_click(lambda e: app.start_recording(e.client_id))
            gui.add_button("Stop & save demo").on_click(
                lambda e: app.stop_recording(e.client_id, self.demo_path.value)
            )
            self.demo_index = gui.add_number("Demo index", 0, min=0, step=1)
            gui.add_button("Play back file").on_click(
                lambda e: app.load_playback(
                    e.client_id, self.demo_path.value, int(self.demo_index.value)
                )
            )
            self.timeline = gui.add_slider("Timeline", 0, 1, 1, 0, disabled=True)
            self.timeline.on_update(lambda e: app.seek(e.client_id, int(e.target.value)))
            self.playing = gui.add_checkbox("Play", False)
            self.playing.on_update(lambda e: app.play(e.client_id, bool(e.target.value)))
            gui.add_button("Stop playback").on_click(lambda e: app.stop_playback(e.client_id))
        for label, axis, sign, key in AXES:
            gui.add_command(f"Move {label}", hotkey=key).on_trigger(
                lambda e, a=axis, s=sign: app.hold(e.client_id, a, s, KEY_LEASE_S)
            )
        gui.add_command("Grasp / next state", hotkey="G").on_trigger(
            lambda e: app.trigger(e.client_id)
        )
        gui.add_command("Toggle correction mode", hotkey="C").on_trigger(
            lambda e: app.toggle_correction(e.client_id)
        )

    def _bind_axis(self, button: viser.GuiButtonHandle, axis: int, sign: float) -> None:
        """Pressing deflects the axis, releasing (the button's click) ends it.

        Async callbacks run in order on viser's event loop, so a release is never overtaken
        by a late hold message (thread-pool callbacks may run out of order).
        """
        app = self.app

        async def pressed(event: Any) -> None:
            app.hold(event.client_id, axis, sign)

        async def released(event: Any) -> None:
            app.release(event.client_id, axis)

        button.on_hold(pressed, callback_hz=20.0)
        button.on_click(released)

    # ------------------------------------------------------------------ clients
    def _on_connect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        self.app.connect(cid)
        self._roles[cid] = client.gui.add_markdown("", order=-100.0)
        knob = client.scene.add_transform_controls(
            "/joystick/knob", scale=KNOB_SCALE, disable_rotations=True, depth_test=False,
            position=KNOB_ANCHOR,
        )

        async def on_knob(event: Any) -> None:  # async: drag phases are handled in order
            self._on_knob(cid, event)

        knob.on_update(on_knob)
        self._knobs[cid] = knob
        self._drawn["pilot"] = "?"  # refresh every role line

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        self._roles.pop(cid, None)
        self._knobs.pop(cid, None)
        self.app.disconnect(cid)
        self._drawn["pilot"] = "?"

    def _on_knob(self, cid: int, event: Any) -> None:
        knob = event.target
        if event.phase == "end":  # spring back: no command while the knob is released
            knob.position = KNOB_ANCHOR
            self.app.set_command(cid, np.zeros(3))
            return
        self.app.set_command(cid, knob_command(knob.position))

    # ------------------------------------------------------------------ redraw
    def _loop(self) -> None:
        while not self._stop.wait(FRAME_PERIOD_S):
            try:
                self._sync()
            except Exception as exc:  # a drawing error must not end the page
                with self.app.lock:
                    self.app.notice = f"page error: {exc}"

    def _sync(self, force: bool = False) -> None:
        snap = self.app.snapshot()
        now = time.monotonic()
        if snap.scene_version != self._drawn["scene"]:
            self._build_scene()
            self._drawn["scene"] = snap.scene_version
            force = True
        assert self._mj is not None
        # The browser renders on demand: sending nothing while the arm rests keeps it idle.
        moved = self._last_xpos is None or not np.allclose(
            snap.body_xpos, self._last_xpos, rtol=0.0, atol=POSE_TOLERANCE_M
        ) or not np.allclose(snap.body_xmat, self._last_xmat, rtol=0.0, atol=POSE_TOLERANCE_ROT)
        if force or moved:
            with self.server.atomic():
                self._mj.update_from_arrays(
                    snap.body_xpos[None], snap.body_xmat.reshape(1, -1, 3, 3)
                )
                self.target.position = snap.target
                self.target.wxyz = snap.target_quat
            self._last_xpos, self._last_xmat = snap.body_xpos, snap.body_xmat
        point = snap.correction_point
        if point is not None and not np.array_equal(point, self.sphere.position):
            self.sphere.position = point
        if self.sphere.visible != (point is not None):
            self.sphere.visible = point is not None
        if snap.geometry_version != self._drawn["geometry"] and (
            force or now - self._last_mesh >= MESH_PERIOD_S
        ):
            self._draw_constraint()
        if force or now - self._last_status >= STATUS_PERIOD_S:
            self._update_panel(snap)
            self._last_status = now

    def _update_panel(self, snap: Snapshot) -> None:
        self.status.content = status_markdown(snap)
        correcting = snap.mode == "correction"
        self.correct.label = "Leave correction mode" if correcting else "Enter correction mode"
        self.grasp.disabled = snap.mode in ("correction", "playback", "done")
        if self.scenario.value != snap.scenario:
            self.scenario.value = snap.scenario  # undo a watcher's choice; follow a reload
        playback = snap.mode == "playback"
        self.timeline.disabled = not playback
        if playback:
            if self.timeline.max != snap.playback_length - 1:
                self.timeline.max = max(1, snap.playback_length - 1)
            if self.timeline.value != snap.playback_index:
                self.timeline.value = snap.playback_index
        if self.playing.value != snap.playing:
            self.playing.value = snap.playing
        if snap.pilot != self._drawn["pilot"]:
            for cid, role in list(self._roles.items()):
                role.content = (
                    "**You steer** (pilot)." if cid == snap.pilot else
                    "**You are watching**: the controls act only for the pilot."
                )
            self._drawn["pilot"] = snap.pilot
