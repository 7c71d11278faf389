"""The page script's held keys and gamepad (sct_sim/ui/input.js) in real headless Chromium, at
the teleop URL through the gateway: a held key moves continuously and stops on key-up, a
gamepad (a replaced ``navigator.getGamepads``) drives the arm, a watcher's keys do not."""

import time

import numpy as np
import pytest
from helpers import KEY_CM
from test_ui_browser import Session, pytestmark, run_ticks, wait_until  # noqa: F401

from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS

#: A standard-layout gamepad the test sets from Python (window.__sctPad); the real
#: navigator.getGamepads is replaced before the page's scripts run.
FAKE_GAMEPAD = """
window.__sctPad = {axes: [0, 0, 0, 0], buttons: Array(17).fill(false)};
navigator.getGamepads = () => [{
  id: "test pad", index: 0, connected: true, mapping: "standard", timestamp: performance.now(),
  axes: window.__sctPad.axes.slice(),
  buttons: window.__sctPad.buttons.map((p) => ({pressed: p, touched: p, value: p ? 1 : 0})),
}];
"""


@pytest.fixture(scope="module")
def s():
    from playwright.sync_api import sync_playwright

    from sct_sim.ui import serve

    served = serve(port=0)
    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
    session = Session(served, browser)
    original = browser.new_context

    def with_fake_gamepad(**kwargs):
        ctx = original(**kwargs)
        ctx.add_init_script(FAKE_GAMEPAD)
        return ctx

    browser.new_context = with_fake_gamepad
    try:
        session.ctx, session.tab, session.pilot = session.open_tab()
        wait_until(lambda: session.app.inputs.paired(session.pilot), 30, "the input channel")
        yield session
    finally:
        browser.close()
        pw.stop()
        served.stop()


def target(app):
    with app.lock:
        return app.runtime.target.copy()


def test_a_held_key_moves_continuously_and_stops_within_a_tick_of_key_up(s):
    s.reset()
    app = s.app
    s.tab.mouse.click(5, 300)  # focus the page, not a text field
    dt, v_max = app.sim.control_dt, app.runtime.sct.v_max
    start = target(app)
    s.tab.keyboard.down("KeyU")
    began, samples = time.monotonic(), []
    while time.monotonic() - began < 1.0:
        time.sleep(0.033)  # the browser's auto-repeat: key-downs with repeat set
        s.tab.keyboard.down("KeyU")
        samples.append(target(app)[2])
    assert not app.holding  # viser's hotkey lease did not also move the arm
    s.tab.keyboard.up("KeyU")
    up_at = target(app)
    held_s = time.monotonic() - began
    run_ticks(app, 0.5)
    end = target(app)
    run_ticks(app, 0.3)
    np.testing.assert_array_equal(target(app), end)  # stopped
    rises = np.diff(samples[len(samples) // 4:])
    assert np.all(rises >= 0) and np.count_nonzero(rises) > len(rises) // 2, samples
    moved = float(np.linalg.norm(up_at - start))
    overrun = float(np.linalg.norm(end - up_at))
    KEY_CM.append((100 * moved, held_s, 100 * overrun))
    assert moved > 0.5 * v_max * 0.5  # moved for most of the second it was held
    assert overrun <= max(0.01, 2 * v_max * dt), (overrun, v_max, dt)


def test_a_gamepad_drives_the_arm_and_its_button_grasps(s):
    s.reset()
    app = s.app
    s.tab.bring_to_front()
    start = target(app)
    s.tab.evaluate("window.__sctPad.axes = [0, -1, 0, 0]")  # left stick pushed forward
    try:
        wait_until(lambda: np.linalg.norm(target(app) - start) > 0.02, 30, "the target moving")
    finally:
        s.tab.evaluate("window.__sctPad.axes = [0, 0, 0, 0]")
    run_ticks(app, 0.3)
    rest = target(app)
    run_ticks(app, 0.3)
    np.testing.assert_array_equal(target(app), rest)  # stick centred: no motion
    state = app.runtime.state.name
    s.tab.evaluate("window.__sctPad.buttons[0] = true")  # A: grasp / next
    try:
        wait_until(lambda: app.runtime.state.name != state, 30, "the grasp button acting")
    finally:
        s.tab.evaluate("window.__sctPad.buttons[0] = false")


def test_a_watchers_keys_do_not_steer(s):
    s.reset()
    app = s.app
    ctx, tab, watcher = s.open_tab()
    try:
        wait_until(lambda: app.inputs.paired(watcher), 30, "the watcher's input channel")
        tab.mouse.click(5, 300)
        start, refused = target(app), app.refused_inputs
        tab.keyboard.down("KeyU")
        began = time.monotonic()
        while time.monotonic() - began < 0.8:
            time.sleep(0.05)
            tab.keyboard.down("KeyU")
        tab.keyboard.up("KeyU")
        run_ticks(app, 0.2)
        np.testing.assert_array_equal(target(app), start)
        assert app.refused_inputs > refused
        assert app.pilot == s.pilot
    finally:
        ctx.close()
