"""The viser page of the teleop session: a thin layer over :class:`~sct_sim.ui.app.TeleopApp`.

What is drawn (docs/design.md §8; :mod:`sct_sim.ui.scene` draws it): the MuJoCo scene (mjviser's
:class:`ViserMujocoScene`), the active constraint's directrix (the KMP mean) as a line and its
generalized cylinder as a translucent mesh, the TCP target as a small frame with a green arrow
along the directrix (the way the constraint lets the user move on), and in correction mode the red
sphere at μ(ŝ) with the live bent mean and cylinder. Recording mode draws no constraint: it is off
then; nor does a hand-coded state (the drink's tilt), which has none. Body poses are sent at ~30
Hz; the cylinder only when the app's ``geometry_version`` changes, at most every
:data:`MESH_PERIOD_S`. A new browser draws its panel first and is shown the 3-D scene once it has
drawn a frame (:meth:`TeleopPage._show_scene_when_drawn`): software WebGL would otherwise spend its
first seconds on the scene's shaders before painting the panel (README, *Start-up*).

Every browser gets its own panel (:class:`BrowserPanel`, built with viser's per-client GUI):
its status, its buttons and its own text fields, so what a watcher types never changes what
the pilot's buttons do, and a watcher's buttons are disabled. The status sits above the tabs,
so it stays in view whichever tab is open.

The joystick: every browser gets its own transform-controls knob (translation only). Its offset
from the anchor divided by :data:`KNOB_RADIUS` (clipped to [−1, 1]) is the command; on release
it springs back and the command is zero. Hold-to-move buttons (viser ``on_hold``) and
command-palette hotkeys deflect one axis each. viser has no key-up events and its buttons'
release comes late on a busy page, so the page's own script (:mod:`sct_sim.ui.input_channel`)
sends held keys, the hold buttons' real press and release, and the gamepad; it takes the move
keys before viser's hotkeys see them, and while it is paired the session ignores viser's hold
messages. Without it a hold button moves from its first hold message to its release, and a
hotkey press deflects its axis for :data:`~sct_sim.ui.app.KEY_LEASE_S` and the browser's key
repeat renews it; picked in the command palette, a *Move* entry moves that one step. With a
device on the session's machine steering (``--device``) none of them steers and the knob's
label says so (:func:`knob_label`).

Threads. viser runs connect/disconnect and most widget callbacks in its thread pool, async
ones on its event loop, and calls ``on_update`` callbacks *synchronously* in whichever thread
sets a widget's value. The redraw thread (:meth:`TeleopPage._loop`) sets values to follow the
app (the scenario dropdown, the timeline, the Play checkbox), which makes viser call those
callbacks with ``client_id=None``: the panel drops such events (and counts them), so only a
browser's input reaches the app. The panels and knobs are shared between the pool and the
redraw thread and guarded by ``TeleopPage._clients_lock``, never held while calling the app or
viser. What a panel shows is remembered by the panel itself, written only by the thread that
shows it, so a browser connecting during a redraw cannot lose its role line.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import viser
from mjviser import ViserMujocoScene

from sct_sim.errors import one_line
from sct_sim.ui.app import KEY_LEASE_S, STOP_TIMEOUT_S, ErrorLog, TeleopApp
from sct_sim.ui.panel import AXES, GRASP_LABEL, BrowserPanel
from sct_sim.ui.scene import SceneDrawing
from sct_sim.ui.status import role_markdown as role_markdown
from sct_sim.ui.status import status_markdown as status_markdown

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

#: A new browser is shown the 3-D scene once it answers a render request this small (pixels a
#: side) or after this many seconds without an answer (:meth:`TeleopPage._show_scene_when_drawn`).
FIRST_FRAME_PX = 8
FIRST_FRAME_TIMEOUT_S = 30.0

#: The light from behind the initial camera (:meth:`TeleopPage.__init__`).
HEADLIGHT_INTENSITY = 1.5


def knob_command(position: np.ndarray, anchor: np.ndarray = KNOB_ANCHOR,
                 radius: float = KNOB_RADIUS) -> np.ndarray:
    """Joystick command of a knob at ``position``: offset from the anchor / radius, clipped.

    NaN stays NaN (the sim thread rejects it with a notice), so nothing is hidden here.
    """
    offset = np.asarray(position, dtype=float) - anchor
    return np.clip(offset / radius, -1.0, 1.0)


def knob_label(app: TeleopApp) -> str:
    """The words over the knob: drag it, or (a local device steers) it is off."""
    if app.device is None:
        return "joystick: drag the knob"
    return f"joystick off: {app.device.device.name} steers"


class TeleopPage(SceneDrawing):
    """Builds the page on ``server`` and keeps it in sync with ``app``.

    Args:
        server: A running viser server (bind it to loopback unless exposure is intended).
        app: The session logic.

    Attributes:
        mesh_updates: How many times the cylinder mesh was uploaded (tests read it).
        programmatic_updates: Widget callbacks dropped because the server itself set the
            value (``client_id=None``).
        redraw_errors: The page's errors, from the redraw loop and the browsers' first-frame
            handshakes (first traceback of a kind, then rate-limited).
        cylinder: The cylinder's mesh handle.
        mean: The directrix line handle.
        arrow: The guidance arrow's handle.
        demo_path: The line of the demonstration played back (None before the first).
        panels: Each connected browser's :class:`BrowserPanel`, by client id.
    """

    def __init__(
        self, server: viser.ViserServer, app: TeleopApp
    ) -> None:
        self.server, self.app = server, app
        self.mesh_updates = 0
        self.programmatic_updates = 0
        self.redraw_errors = ErrorLog("page error")
        self.cylinder: viser.MeshHandle | None = None
        self.mean: viser.LineSegmentsHandle | None = None
        self.demo_path: viser.LineSegmentsHandle | None = None
        self._mj: ViserMujocoScene | None = None
        self._drawn: dict[str, Any] = {
            "scene": -1, "geometry": -1, "constraint_visible": True, "has_constraint": True,
        }
        self._last_mesh = 0.0
        self._last_status = 0.0
        self._last_xpos: np.ndarray | None = None
        self._last_xmat: np.ndarray | None = None
        self._arrow_from: np.ndarray | None = None
        # viser runs connect/disconnect callbacks in its thread pool while the redraw thread
        # reads the panels and knobs: both go through this lock.
        self._clients_lock = threading.Lock()
        self._knobs: dict[int, viser.TransformControlsHandle] = {}
        # (client, axis) -> (the number of its last press, held): only viser's event loop
        # touches it (bind_axis).
        self._presses: dict[tuple[int, int], tuple[int, bool]] = {}
        self.panels: dict[int, BrowserPanel] = {}
        self._stop = threading.Event()

        cam = server.initial_camera
        cam.position, cam.look_at, cam.up = CAMERA_POSITION, CAMERA_LOOK_AT, (0.0, 0.0, 1.0)
        server.scene.set_up_direction("+z")
        server.gui.configure_theme(control_width="large", show_share_button=False)
        # Start-up is bound by the browser's first frames (WebGL shader builds and draws), not
        # by the server (a panel is built in ~0.2 s). viser's key light renders three cascaded
        # shadow maps every frame; from this camera they shade nothing a pilot uses, and
        # software WebGL draws the page sooner without them (README, *Start-up*).
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        # viser's default lights shine from above and below only, and (without mjviser's
        # environment map, see _build_scene) nothing lit a face turned from them: the cup's
        # side and the table's legs drew black (an ambient light does not reach viser's mesh
        # materials). A light from behind the initial camera lights what the pilot faces, as
        # MuJoCo's headlight does for `sct-sim render`.
        server.scene.add_light_directional(
            "/lights/head", intensity=HEADLIGHT_INTENSITY,
            position=tuple(np.subtract(CAMERA_POSITION, CAMERA_LOOK_AT)))
        # viser sends a new browser the shared scene as soon as it connects, but its panel
        # (per-browser GUI) only after the browser's first camera message; software WebGL
        # then builds the scene's shaders first and paints the panel a second later. So the
        # scene is hidden for everyone and shown to each browser once it has drawn a frame
        # (_show_scene_when_drawn): the panel comes first, the scene right after.
        server.scene.set_global_visibility(False)
        self._build_overlays()
        self._build_knob()
        self._build_commands()
        self._sync(force=True)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self._thread = threading.Thread(target=self._loop, name="sct-sim-page", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the redraw thread."""
        self._stop.set()
        self._thread.join(timeout=STOP_TIMEOUT_S)

    # ------------------------------------------------------------------ scene
    # ------------------------------------------------------------------ controls
    def _build_knob(self) -> None:
        """The knob's range (a faint sphere) and the words over it; each browser gets a knob of
        its own (:meth:`_on_connect`)."""
        sc = self.server.scene
        sc.add_icosphere(
            "/joystick/range", radius=KNOB_RADIUS, color=(200, 200, 200), opacity=0.15,
            position=KNOB_ANCHOR, cast_shadow=False, receive_shadow=False,
        )
        sc.add_label("/joystick/label", knob_label(self.app),
                     position=KNOB_ANCHOR + [0, 0, KNOB_RADIUS + 0.04])

    def _build_commands(self) -> None:
        """Hotkeys (and viser's command palette); they act for the pilot only.

        A *Move* entry picked in the palette moves one step, :data:`KEY_LEASE_S` at full
        deflection, as one press of its hotkey does without the page's input script (which,
        when paired, takes the keys, so viser's hotkeys never fire and the palette's entry is
        the only way to trigger the command).
        """
        gui, app = self.server.gui, self.app
        for label, axis, sign, key in AXES:
            gui.add_command(
                f"Move {label}", hotkey=key,
                description=f"a {KEY_LEASE_S:g} s step; hold {key} or the button to go on",
            ).on_trigger(lambda e, a=axis, s=sign: app.hold(e.client_id, a, s, KEY_LEASE_S))
        gui.add_command(GRASP_LABEL, hotkey="G").on_trigger(lambda e: app.trigger(e.client_id))
        gui.add_command("Mode: translation / rotation (recording)", hotkey="M").on_trigger(
            lambda e: app.switch_mode(e.client_id)
        )
        gui.add_command("Next phase (recording)", hotkey="N").on_trigger(
            lambda e: app.next_phase(e.client_id)
        )
        gui.add_command("Toggle correction mode", hotkey="C").on_trigger(
            lambda e: app.toggle_correction(e.client_id)
        )

    def bind_axis(self, button: viser.GuiButtonHandle, axis: int, sign: float) -> Any:
        """Pressing deflects the axis, releasing (the button's click) ends it.

        Async callbacks run in order on viser's event loop, in the order the browser sent
        them, so here each browser's presses of an axis are numbered exactly (a hold after a
        release starts the next press) and the app is given the number: a release then ends
        its press in the app whatever order the two calls reach it in
        (:meth:`~sct_sim.ui.app.TeleopApp.hold`).
        """
        app = self.app

        async def pressed(event: Any) -> None:
            press = self._presses.get((event.client_id, axis), (0, False))
            if not press[1]:  # the first hold since a release: a new press
                press = (press[0] + 1, True)
                self._presses[(event.client_id, axis)] = press
            app.hold(event.client_id, axis, sign, press=press[0])

        async def released(event: Any) -> None:
            number, _ = self._presses.get((event.client_id, axis), (0, False))
            self._presses[(event.client_id, axis)] = (number, False)
            app.release(event.client_id, axis, press=number or None)

        button.on_hold(pressed, callback_hz=20.0)
        button.on_click(released)
        return button

    # ------------------------------------------------------------------ clients
    def _on_connect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        self.app.connect(cid)
        panel = BrowserPanel(client, self)
        knob = client.scene.add_transform_controls(
            "/joystick/knob", scale=KNOB_SCALE, disable_rotations=True, depth_test=False,
            position=KNOB_ANCHOR,
        )

        async def on_knob(event: Any) -> None:  # async: drag phases are handled in order
            self._on_knob(cid, event)

        knob.on_update(on_knob)
        panel.show(self.app.snapshot())
        with self._clients_lock:
            self.panels[cid] = panel
            self._knobs[cid] = knob
        threading.Thread(
            target=self._show_scene_when_drawn, args=(client,), name=f"sct-sim-show-{cid}",
            daemon=True,
        ).start()

    def _show_scene_when_drawn(self, client: viser.ClientHandle) -> None:
        """Show ``client`` the scene once it has drawn a frame since its panel was sent.

        The browser answers a render request from its render loop, after the messages queued
        before it (the panel) are committed, so the answer means the panel is on its way to
        the screen. A browser that does not answer within :data:`FIRST_FRAME_TIMEOUT_S` is
        shown the scene anyway, as is one whose capture fails; one that has left is not. Any
        other error is logged and shown as a page error, and the scene is shown all the same:
        a failed handshake must not leave a browser without its view.
        """
        try:
            client.get_render(FIRST_FRAME_PX, FIRST_FRAME_PX, timeout=FIRST_FRAME_TIMEOUT_S)
        except (TimeoutError, RuntimeError):  # no answer in time, a failed capture, or gone
            pass
        except Exception as exc:
            self._report(exc)
        if client.client_id in self.server.get_clients():
            client.scene.set_global_visibility(True)

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        with self._clients_lock:
            self.panels.pop(cid, None)
            self._knobs.pop(cid, None)
        self.app.disconnect(cid)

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
            self._sync_safely()

    def _sync_safely(self) -> None:
        """One redraw; an error is logged (its first traceback, then rate-limited) and shown."""
        try:
            self._sync()
        except Exception as exc:  # a drawing error must not end the page
            self._report(exc)

    def _report(self, exc: Exception) -> None:
        """Log a page error (first traceback of a kind, then rate-limited) and show it."""
        self.redraw_errors.report(exc)
        reason = one_line(exc)
        with self.app.lock:
            self.app.notice = f"page error: {reason}"

    def _sync(self, force: bool = False) -> None:
        snap = self.app.snapshot()
        now = time.monotonic()
        if snap.scene_version != self._drawn["scene"]:
            # One batch: the old bodies go, the new ones come already in place, so a browser
            # never draws a frame with the arm and object missing (or at the origin).
            with self.server.atomic():
                self._build_scene()
                assert self._mj is not None
                self._mj.update_from_arrays(
                    snap.body_xpos[None], snap.body_xmat.reshape(1, -1, 3, 3))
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
        self._draw_arrow(snap)
        point = snap.correction_point
        if point is not None and not np.array_equal(point, self.sphere.position):
            self.sphere.position = point
        if self.sphere.visible != (point is not None):
            self.sphere.visible = point is not None
        if snap.geometry_version != self._drawn["geometry"] and (
            force or now - self._last_mesh >= MESH_PERIOD_S
        ):
            self._draw_constraint()
        # Recording turns the constraint off; playback shows the demo's own path instead.
        self._show_constraint(snap.mode not in ("recording", "playback")
                              and self._drawn["has_constraint"])
        if force or now - self._last_status >= STATUS_PERIOD_S:
            with self._clients_lock:
                panels = list(self.panels.values())
            for panel in panels:
                panel.show(snap)
            self._last_status = now
