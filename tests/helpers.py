"""Helpers the tests import (fixtures are in conftest.py, which no test imports). conftest.py
imports this module in every run: what it needs of sct_sim, viser or playwright is imported
where it is used."""

import contextlib
import http.client
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

#: Seconds from opening the teleop page until its panel is usable (connected, buttons shown)
#: and until its scene is drawn, per tab opened by tests/test_ui_browser.py (headless
#: Chromium, software WebGL); conftest.py prints them in the summary.
PAGE_LOAD_S: dict[str, list[float]] = {"panel usable": [], "scene drawn": []}
#: What a 0.1 s tap on a hold button moved in the browser tests: (target cm, TCP cm, s held as
#: timed around the test's calls).
TAP_CM: list[tuple[float, float, float]] = []
#: A held key in the browser tests (tests/test_ui_browser_input.py): (cm the target moved while
#: held, s held, cm it moved after the key-up).
KEY_CM: list[tuple[float, float, float]] = []

#: The runnable examples (tests/test_examples.py runs each one).
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, *argv: str, cwd: Path) -> str:
    """Run ``examples/NAME --small ARGV`` as a user would (a fresh process, from ``cwd``);
    what it printed."""
    env = dict(os.environ)
    env.setdefault("MUJOCO_GL", "egl")
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--small", *argv],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def check_sweep_example(tmp_path: Path, *argv: str) -> None:
    """examples/04_sweep_ray.py sweeps its two cells, with and without the SCT."""
    out = run_example("04_sweep_ray.py", "--out", str(tmp_path / "sweep"), *argv, cwd=tmp_path)
    assert "none (baseline)" in out and "assets/sct/pick_cup.json" in out
    assert (tmp_path / "sweep" / "summary.json").is_file()


#: Where tests keep the teleop app's two browsers.
PILOT, WATCHER = 7, 9
#: The teleop session's control period, s.
DT = 0.01


class Clock:
    """The session's clock, moved on by each tick (so a test needs no real time)."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def tick(app, clock, n=1):
    """``n`` of the session's control ticks, the clock moved on by each."""
    for _ in range(n):
        app.step_once()
        clock.t += DT


#: A session token of the allowed characters.
TOKEN = "tok-" + "x" * 20


def follow_the_arrow(app, client, until, next_tick, ticks=4000):
    """A user who pushes the way the page's arrow points (the snapshot's direction of travel)
    until ``until(snapshot)``; ``next_tick()`` lets the session run one tick."""
    for _ in range(ticks):
        snap = app.snapshot()
        if until(snap):
            return snap
        u = np.zeros(3) if snap.travel_direction is None else snap.travel_direction
        app.set_command(client, u)
        next_tick()
    raise AssertionError(f"not reached in {ticks} ticks (notice {app.notice!r})")


# ------------------------------------------------------------------- the teleop app, in-process
def teleop_app(*clients, **kwargs):
    """A :class:`TeleopApp` (keyword arguments: its own) with ``clients`` connected,
    the first of them the pilot."""
    from sct_sim.ui import TeleopApp

    app = TeleopApp(**kwargs)
    for client in clients:
        app.connect(client)
    return app


def run(app, u, n, release=False):
    """The pilot holds command ``u`` for ``n`` ticks (and lets go after them if ``release``)."""
    app.set_command(PILOT, np.asarray(u, dtype=float))
    for _ in range(n):
        app.step_once()
    if release:
        app.set_command(PILOT, np.zeros(3))


# -------------------------------------------------------------------- the page in Chromium
def browser_tests():
    """The marks of a module of browser tests: its tier, and a skip without Chromium."""
    from sct_sim.ui.headless import CHROMIUM

    return [
        pytest.mark.browser,
        pytest.mark.skipif(not Path(CHROMIUM).exists(),
                           reason=f"{CHROMIUM} is missing (CI installs the chromium package)"),
    ]


def wait_until(cond, timeout=15.0, what="condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def view_size(cam):
    """The 3-D view's size (CSS px) from the client's camera, whose image is the canvas's
    drawing buffer: PAGE_DPR device px per CSS px in the tests' browsers."""
    return cam.image_width / PAGE_DPR, cam.image_height / PAGE_DPR


def pixel(cam, p):
    """Where world point ``p`` appears in the browser (CSS px), from the client's camera
    (viser cameras: OpenCV convention, vertical field of view)."""
    import viser.transforms as vtf

    width, height = view_size(cam)
    pc = vtf.SO3(cam.wxyz).as_matrix().T @ (np.asarray(p) - cam.position)
    f = height / 2 / np.tan(cam.fov / 2)
    return width / 2 + f * pc[0] / pc[2], height / 2 + f * pc[1] / pc[2]


def run_ticks(app, seconds=0.3):
    """Wait until the sim thread has run ``seconds`` of simulated time (ticks happened)."""
    t0 = app.sim.time
    wait_until(lambda: app.sim.time >= t0 + seconds, 30.0, f"{seconds} s of ticks")


#: What drawing the page costs the browser tests. Software WebGL (SwiftShader, on the CPU) took
#: 100–330 ms of the GPU process's CPU per frame of the teleop scene in an 800 × 600 tab, and
#: the page draws while anything in the scene moves, as often as it can: a tab took a core
#: whenever the arm moved. Measured 2026-12-24 (docs/notes.md, *Test suite*): viser's
#: ``fixedDpr=0.5`` (a quarter of the pixels) cut that to ~100 ms, and a cap on the page's
#: animation frames (PAGE_FPS, unless a module asks for more) bounds how many it draws. What
#: the tests look at is unchanged: the layout is the CSS pixels' (the viewport), screenshots
#: are of CSS pixels, the scene is upscaled.
PAGE_DPR = 0.5
PAGE_FPS = 5
#: An init script: ``requestAnimationFrame`` callbacks run at most ``window.__sctFps`` times a
#: second (all those due together, as the browser runs them; a test may change the rate, see
#: :meth:`Session.frame_rate`). viser draws, and applies the messages it receives, in
#: animation frames; the page script polls the gamepad in them.
FRAME_CAP = """(() => {
  window.__sctFps = %s;
  const raf = window.requestAnimationFrame.bind(window);
  let due = new Map(), next = 1, scheduled = false, last = -Infinity;
  const run = (t) => {
    scheduled = false;
    last = performance.now();
    const callbacks = due;
    due = new Map();
    for (const callback of callbacks.values()) callback(t);
  };
  window.requestAnimationFrame = (callback) => {
    due.set(next, callback);
    if (!scheduled) {
      scheduled = true;
      const wait = last + 1000 / window.__sctFps - performance.now();
      if (wait > 0) setTimeout(() => raf(run), wait); else raf(run);
    }
    return next++;
  };
  window.cancelAnimationFrame = (id) => { due.delete(id); };
})();"""


class Session:
    """A served session, headless Chromium, and how a user's hands reach the page in it."""

    def __init__(self, served, browser, init_script=None, fps=PAGE_FPS):
        from sct_sim.ui.headless import TIMEOUT_MS

        self.timeout_ms = TIMEOUT_MS
        self.served, self.browser, self.init_script, self.fps = served, browser, init_script, fps
        self.server, self.app, self.page = served.server, served.app, served.page
        # The gateway's address (the page is tested as users reach it), asking viser's client
        # for a fixed canvas resolution (PAGE_DPR).
        self.url = served.url.rstrip("/") + ("&" if "?" in served.url else "/?") + \
            f"fixedDpr={PAGE_DPR}"

    def new_context(self, width=800, height=600):
        """A new browser (a playwright context: its own cookies and cache) whose pages draw
        at most ``fps`` frames a second and run the module's init script."""
        ctx = self.browser.new_context(viewport={"width": width, "height": height})
        ctx.add_init_script(FRAME_CAP % self.fps)
        if self.init_script is not None:  # run in every page before the page's own scripts
            ctx.add_init_script(self.init_script)
        return ctx

    @contextlib.contextmanager
    def frame_rate(self, tab, fps):
        """Within the block ``tab`` runs its animation frames (draws, and polls a gamepad) up to
        ``fps`` times a second, then the session's rate again."""
        tab.evaluate(f"window.__sctFps = {float(fps)}")
        try:
            yield
        finally:
            tab.evaluate(f"window.__sctFps = {float(self.fps)}")

    def open_tab(self, width=800, height=600, drawn=True):
        """A new browser on the page, once it is usable: connected, its panel and (if
        ``drawn``) the scene's bodies drawn (the times it takes go into the test summary)."""
        from sct_sim.ui.headless import canvas_drawn

        ctx = self.new_context(width, height)
        tab = ctx.new_page()
        n = len(self.app.clients)
        start = time.monotonic()
        tab.goto(self.url)
        tab.get_by_role("button", name="Grasp / next").wait_for(timeout=self.timeout_ms)
        wait_until(lambda: len(self.app.clients) > n, what="the client to connect")
        PAGE_LOAD_S["panel usable"].append(time.monotonic() - start)
        if drawn:
            wait_until(lambda: canvas_drawn(tab), self.timeout_ms / 1000, "the scene to be drawn")
            PAGE_LOAD_S["scene drawn"].append(time.monotonic() - start)
        return ctx, tab, self.app.clients[-1]

    def open_tab_of(self, tab, name):
        """Open one of the panel's tabs. The click skips playwright's wait for the tab to be
        "stable" over animation frames (software WebGL hands them out slowly); whether it took
        is checked on the tab itself, and the click repeated if something was in the way."""
        handle = tab.get_by_role("tab", name=name)
        for _ in range(10):
            handle.click(timeout=self.timeout_ms, force=True)
            try:
                wait_until(lambda: handle.get_attribute("aria-selected") == "true", 5.0)
                return
            except AssertionError:
                continue
        raise AssertionError(f"the {name!r} tab does not open")

    def button(self, tab, name):
        return tab.get_by_role("button", name=name, exact=True)

    def point_at(self, tab, name):
        """Move the mouse onto a button without playwright's actionability wait (which needs
        animation frames, slow under software WebGL)."""
        button = self.button(tab, name)
        button.wait_for(timeout=self.timeout_ms)
        for _ in range(50):  # until the button itself is under the pointer (no scroll running)
            button.scroll_into_view_if_needed(timeout=self.timeout_ms)
            box = button.bounding_box()
            x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            hit = tab.evaluate(
                "([x, y]) => document.elementFromPoint(x, y)?.closest('button')?.textContent",
                [x, y],
            )
            if hit is not None and hit.strip() == name:
                break
            time.sleep(0.2)
        else:
            raise AssertionError(f"button {name!r} stays covered or moving")
        tab.mouse.move(x, y)

    def click(self, tab, name):
        """Click a button the user can see and reach. The click goes to the button element
        itself: the panel's status can gain a line between aiming and pressing, which shifts
        the buttons under a pointer click (a disabled button receives no click either way)."""
        self.point_at(tab, name)
        self.button(tab, name).dispatch_event("click", timeout=self.timeout_ms)

    def hold(self, tab, name, until, timeout=40.0, what="the effect of holding"):
        """Hold a button until ``until()`` holds: a loaded machine runs the sim slower."""
        self.point_at(tab, name)
        tab.mouse.down()
        try:
            wait_until(until, timeout, what)
        except AssertionError as exc:
            app = self.app
            raise AssertionError(
                f"{exc} (mode {app.mode}, pilot {app.pilot}, clients {app.clients}, "
                f"notice {app.notice!r}, input script paired {app.inputs.paired(app.pilot)}, "
                f"holding {app.holding})"
            ) from None
        finally:
            tab.mouse.up()
        wait_until(lambda: not self.app.holding, 10.0, "the button's release to arrive")

    def drag_knob_up(self, tab, client, until, what):
        """Drag ``client``'s joystick knob upward by its z arrow until ``until()`` holds."""
        from sct_sim.ui.page import KNOB_ANCHOR, KNOB_SCALE

        cam = self.server.get_clients()[client].camera
        wait_until(lambda: cam.image_height > 0, what="the browser's camera")
        x, y = pixel(cam, KNOB_ANCHOR + [0.0, 0.0, 0.7 * KNOB_SCALE])  # on the knob's z arrow
        tab.mouse.move(x, y)
        tab.mouse.down()
        try:
            for k in range(8):
                tab.mouse.move(x, y - 8 * (k + 1))
            wait_until(until, 30.0, what)
        finally:
            tab.mouse.up()

    def reset(self):
        if self.tab.get_by_role("tab", name="Drive").get_attribute("aria-selected") != "true":
            self.open_tab_of(self.tab, "Drive")  # a test that failed may have left Files open
        assert self.app.reset(self.pilot), self.app.notice
        wait_until(lambda: self.page.drawn_geometry == self.app.geometry_version, 5.0,
                   "the page to draw the reset constraint")


@contextlib.contextmanager
def session_in_chromium(init_script=None, fps=PAGE_FPS):
    """A served session and headless Chromium with one tab open on it (the pilot's)."""
    from playwright.sync_api import sync_playwright

    from sct_sim.ui import serve
    from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS

    served = serve(port=0)
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
    session = Session(served, browser, init_script, fps)
    try:
        session.ctx, session.tab, session.pilot = session.open_tab()
        yield session
    finally:
        browser.close()
        pw.stop()
        served.stop()


# ----------------------------------------------------- the gateway, as a browser's requests
def viser_protocol():
    """The websocket subprotocol viser's client asks for."""
    import viser

    return f"viser-v{viser.__version__}"


def get(port, path="/", headers=None, host="127.0.0.1"):
    """One GET without following redirects: (status, headers, body)."""
    conn = http.client.HTTPConnection(host, port, timeout=30)
    try:
        conn.request("GET", path, headers=headers or {})
        response = conn.getresponse()
        return response.status, response.headers, response.read()
    finally:
        conn.close()


def ws(port, path="/", **kwargs):
    """A websocket to the gateway as viser's client opens it (its subprotocol)."""
    from websockets.sync.client import connect

    return connect(f"ws://127.0.0.1:{port}{path}", subprotocols=[viser_protocol()], open_timeout=30,
                   **kwargs)


def refused_with(status, port, path="/", **kwargs):
    from websockets.exceptions import InvalidStatus

    with pytest.raises(InvalidStatus) as info:
        ws(port, path, **kwargs).close()
    assert info.value.response.status_code == status
    return info.value.response


def connect_pilot(session):
    """A websocket client that viser and the page take for a browser: (connection, its id,
    its knob's name), with a thread reading what viser sends."""
    before = set(session.app.clients)
    conn = ws(session.gateway.get_port())
    conn.send(camera_message())
    threading.Thread(target=_drain, args=(conn,), daemon=True).start()
    deadline = time.monotonic() + 30
    while not (set(session.app.clients) - before) and time.monotonic() < deadline:
        time.sleep(0.05)
    (cid,) = set(session.app.clients) - before
    while cid not in session.page._knobs and time.monotonic() < deadline:
        time.sleep(0.05)
    return conn, cid, session.page._knobs[cid].name


def _drain(conn):
    from websockets.exceptions import ConnectionClosed

    try:
        for _ in conn:
            pass
    except ConnectionClosed:
        pass


def encode(message):
    """A message as viser's client sends it (msgpack, its type's name in ``type``)."""
    import msgspec

    return msgspec.msgpack.encode({"type": type(message).__name__,
                                   **message.as_serializable_dict()})


def camera_message():
    """viser takes a websocket for a browser once it has sent its camera."""
    from viser import _messages as messages

    return encode(messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 1.0), fov=1.0, near=0.01, far=100.0,
        image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0)))
