"""The page script's held keys and gamepad (sct_sim/ui/input.js) in real headless Chromium, at
the teleop URL through the gateway: a held key moves continuously and stops on key-up, a
gamepad (a replaced ``navigator.getGamepads``) drives the arm, a watcher's keys do not."""

import time

import numpy as np
import pytest
from helpers import KEY_CM, browser_tests, run_ticks, session_in_chromium, wait_until

pytestmark = browser_tests()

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
    with session_in_chromium(FAKE_GAMEPAD) as session:
        wait_until(lambda: session.app.inputs.paired(session.pilot), 30, "the input channel")
        yield session


def target(app):
    with app.lock:
        return app.runtime.target.copy()


def hold_key(s, key, seconds, repeat_s=0.033):
    """Hold ``key`` for ``seconds`` with the browser's auto-repeat (key-downs with ``repeat``
    set); the target's z at each repeat, the seconds held (from before the first key-down to
    after the key-up: an upper bound), and the target at the key-up."""
    app = s.app
    if seconds < 0.2:  # a tap: down and up timed inside the browser's driver
        began = time.monotonic()
        s.tab.keyboard.press(key, delay=1000 * seconds)
        return [], time.monotonic() - began, target(app)
    s.tab.keyboard.down(key)
    began, samples = time.monotonic(), []
    while time.monotonic() - began < seconds:
        time.sleep(min(repeat_s, max(0.0, seconds - (time.monotonic() - began))))
        if time.monotonic() - began < seconds:
            s.tab.keyboard.down(key)
        samples.append(target(app)[2])
    s.tab.keyboard.up(key)
    return samples, time.monotonic() - began, target(app)


@pytest.mark.parametrize("seconds", [1.0, 0.1])
def test_a_held_key_moves_continuously_and_stops_within_a_tick_of_key_up(s, seconds):
    """The target moves v_max while U is held, and after the key-up no more than the ticks the
    key-up needs to reach the session (≤ 1 cm, #27; the numbers go into the summary)."""
    app = s.app
    s.tab.mouse.click(5, 300)  # focus the page, not a text field
    dt, v_max = app.sim.control_dt, app.runtime.sct.v_max
    for _ in range(3):
        s.reset()
        start = target(app)
        samples, held_s, up_at = hold_key(s, "KeyU", seconds)
        assert not app.holding  # viser's hotkey lease did not also move the arm
        run_ticks(app, 0.5)
        end = target(app)
        run_ticks(app, 0.3)
        np.testing.assert_array_equal(target(app), end)  # stopped
        moved = float(np.linalg.norm(up_at - start))
        overrun = float(np.linalg.norm(end - up_at))
        KEY_CM.append((100 * moved, held_s, 100 * overrun))
        # The sim runs at most real time: held for held_s, it moved at most that long.
        assert moved + overrun <= v_max * (held_s + 2 * dt) + 1e-4
        assert overrun <= 0.01, (overrun, v_max, dt)
        if seconds >= 1.0:  # held for a second: moved for most of it, and all along
            assert moved > 0.5 * v_max * held_s
            rises = np.diff(samples[len(samples) // 4:])
            assert np.all(rises >= 0) and np.count_nonzero(rises) > len(rises) // 2, samples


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
