"""The page script's held keys, hold buttons and gamepad (sct_sim/ui/input.js) in real headless
Chromium, at the teleop URL through the gateway: a held key or hold button moves continuously
and stops on its release (also the bend in correction mode), a gamepad (a replaced
``navigator.getGamepads``) drives the arm, a watcher's keys do not."""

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


#: Animation frames a second while a test moves the fake gamepad (helpers.PAGE_FPS otherwise:
#: each frame the arm moves in costs Chromium ~0.1 s of CPU): the page script polls the
#: gamepad in its animation frames, and the calibration's sweep holds each limit for 0.25 s.
#: Keys and hold buttons are sent from their events, not in frames.
GAMEPAD_FPS = 10


@pytest.fixture(scope="module")
def s():
    with session_in_chromium(FAKE_GAMEPAD) as session:
        wait_until(lambda: session.app.inputs.paired(session.pilot), 30, "the input channel")
        yield session


@pytest.fixture
def gamepad_frames(s):
    """The test moves the fake gamepad: the pilot's tab polls it GAMEPAD_FPS times a second."""
    with s.frame_rate(s.tab, GAMEPAD_FPS):
        yield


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
def test_a_held_key_moves_continuously_and_stops_within_a_tick_of_key_up(s, seconds,
                                                                        monkeypatch):
    """The target moves v_max while U is held, never longer than it was held (the session moves
    a held key only for the time the page's messages say it was held), and after the key-up no
    more than the ticks the key-up needs to reach the session (≤ 1 cm, #27; the numbers go
    into the summary). viser's hotkey never sees the key (its lease would move a tap for
    0.3 s)."""
    app = s.app
    hotkeys = []
    hold = app.hold
    monkeypatch.setattr(app, "hold", lambda *a, **k: hotkeys.append(a) or hold(*a, **k))
    s.tab.mouse.click(5, 300)  # focus the page, not a text field
    dt, v_max = app.sim.control_dt, app.runtime.sct.v_max
    for _ in range(3):
        s.reset()
        start = target(app)
        samples, held_s, up_at = hold_key(s, "KeyU", seconds)
        wait_until(lambda: not app.holding, 5.0, "the key-up to arrive")
        run_ticks(app, 0.5)
        end = target(app)
        run_ticks(app, 0.3)
        np.testing.assert_array_equal(target(app), end)  # stopped
        moved = float(np.linalg.norm(up_at - start))
        overrun = float(np.linalg.norm(end - up_at))
        KEY_CM.append((100 * moved, held_s, 100 * overrun))
        assert hotkeys == []
        # Held for at most held_s (timed around the driver's calls), it moved at most that long.
        assert moved + overrun <= v_max * held_s + 1e-4
        assert overrun <= 0.01, (overrun, v_max, dt)
        if seconds >= 1.0:  # held for a second: it moved (a fifth of it at least, however
            # loaded the machine: the sim runs slower than real time then), and all along
            assert moved > 0.2 * v_max * 1.0, (moved, held_s)
            rises = np.diff(samples[len(samples) // 4:])
            assert np.all(rises >= 0) and np.count_nonzero(rises) > len(rises) // 2, samples


def test_a_gamepad_drives_the_arm_and_its_button_grasps(s, gamepad_frames):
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
    ctx, tab, watcher = s.open_tab(drawn=False)  # its keys go to the page's script, not the view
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


#: What the hold-button tests measured, printed at the end of the module (``-s``): (what,
#: moved while held, s between the events' time stamps, s between their handlers, moved after
#: the release, s held as timed around the calls).
BUTTON_CM: list[tuple[str, float, float, float, float, float]] = []

#: Page-side times of the pointer's press and release on any button (performance.now(), ms).
POINTER_TIMES = """
window.__sctPointer = [];
for (const type of ["pointerdown", "pointerup"]) {
  window.addEventListener(type, (e) => window.__sctPointer.push(
    [type, e.timeStamp, performance.now()]), true);
}
"""


@pytest.fixture(scope="module", autouse=True)
def print_buttons():
    yield
    for what, moved, page_s, ran_s, overrun, held_s in BUTTON_CM:
        print(f"teleop page: {what}: moved {moved:.2f} while held (events {page_s:.2f} s "
              f"apart, handled {ran_s:.2f} s apart, the test's calls {held_s:.2f} s), "
              f"{overrun:.2f} after the release (headless Chromium)")


def press_button(s, name, seconds, measure):
    """Press the hold button ``name`` for ``seconds`` with the mouse; ``measure()`` at the
    release (when playwright's ``mouse.up`` returned) and, once the release has reached the
    session and 0.5 s of ticks have run, after it. Returns (at the press, at the release,
    after it, s held as timed around the calls, s between the events' time stamps, s between
    the page running their handlers)."""
    s.point_at(s.tab, name)
    s.tab.evaluate(POINTER_TIMES)
    before = measure()
    began = time.monotonic()
    s.tab.mouse.down()
    time.sleep(max(0.0, seconds - (time.monotonic() - began)))
    s.tab.mouse.up()
    held_s = time.monotonic() - began
    released = measure()
    wait_until(lambda: not s.app.holding, 5.0, "the release to arrive")
    run_ticks(s.app, 0.5)
    after = measure()
    times = {t: (stamp, ran) for t, stamp, ran in s.tab.evaluate("window.__sctPointer")}
    down, up = times["pointerdown"], times["pointerup"]
    return before, released, after, held_s, (up[0] - down[0]) / 1000, (up[1] - down[1]) / 1000


@pytest.mark.parametrize("seconds", [1.0, 0.1])
def test_a_hold_button_moves_while_held_and_stops_within_a_tick_of_its_release(
        s, seconds, monkeypatch):
    """Through the page script, a hold button moves the target v_max for at most as long as
    the page saw it pressed (its events' time stamps; so a 0.1 s tap moves ≤ 1 cm however late
    the page runs the release's handler), and not a tick after its release reaches the session
    (#27 item 0); viser's own hold messages, which come late, move nothing while the script is
    paired."""
    app = s.app
    dt, v_max = app.sim.control_dt, app.runtime.sct.v_max
    moved_by_viser = []
    hold = app.hold

    def counted(*a, **k):
        held = hold(*a, **k)
        if held:
            moved_by_viser.append(a)
        return held

    monkeypatch.setattr(app, "hold", counted)
    for _ in range(3):
        s.reset()
        (start, t0), (up_at, t1), (end, _), held_s, page_s, ran_s = press_button(
            s, "+z up", seconds, lambda: (target(app), app.sim.time))
        run_ticks(app, 0.3)
        np.testing.assert_array_equal(target(app), end)  # stopped
        moved = float(np.linalg.norm(up_at - start))
        overrun = float(np.linalg.norm(end - up_at))
        BUTTON_CM.append((f"+z up pressed {seconds:g} s, cm", 100 * moved, page_s, ran_s,
                          100 * overrun, held_s))
        assert moved_by_viser == []  # viser's hold messages were refused
        # It moved up, or not at all: a tap whose press and release the page ran with no frame
        # or heartbeat between them was never seen held.
        assert end[2] >= start[2]
        # It moved at most as long as the page saw the button held, however late it ran the
        # release's handler.
        assert moved + overrun <= v_max * page_s + 1e-4, (moved, overrun, page_s, ran_s)
        assert overrun <= 0.01, (overrun, v_max, dt)
        if seconds >= 1.0:  # it moved while held: a fifth of the second at least (a loaded
            # machine runs the sim slower than real time and the page's handlers late)
            assert moved > 0.2 * v_max * 1.0, (moved, page_s, t1 - t0)


def test_in_correction_mode_the_bend_stops_growing_on_release(s):
    """A hold button in correction mode bends the path while held (+z slides the red sphere
    along the rising start and bends it up); after the release reaches the session the bend
    does not grow (#27 item 0). The bend: the mean's largest displacement, cm."""
    app = s.app
    s.reset()
    original = app.runtime.constraint.centers.copy()

    def bend():
        with app.lock:
            return 100 * float(np.abs(app.runtime.preview_constraint.centers - original).max())

    assert app.toggle_correction(s.pilot), app.notice
    try:
        for _ in range(2):
            app.undo(s.pilot)  # (nothing bent yet, the first time)
            start, up_at, end, held_s, page_s, ran_s = press_button(s, "+z up", 1.0, bend)
            run_ticks(app, 0.3)
            assert bend() == end  # stopped growing
            assert up_at > start, (start, up_at)  # it bent while held
            BUTTON_CM.append(("correction, +z up pressed 1 s, bend cm", up_at - start,
                              page_s, ran_s, end - up_at, held_s))
            # What grows after the release is the bend of the ticks the release takes to
            # arrive, as the target's overrun above.
            assert end - up_at <= 0.5 * (up_at - start) / held_s, (start, up_at, end)
    finally:
        app.undo(s.pilot)
        app.toggle_correction(s.pilot)


#: A sweep of the fake gamepad to its limits (each held 0.25 s, the page polls every frame),
#: the south button (grasp) pressed on the way, then let go: the rest reading alternates
#: between two values (a stick's noise) until window.__sctRest is cleared.
SWEEP = """async ([limits, rest]) => {
  const wait = (ms) => new Promise((done) => setTimeout(done, ms));
  for (const axes of limits) {
    window.__sctPad.axes = axes.slice();
    await wait(250);
  }
  window.__sctPad.buttons[0] = true;
  await wait(250);
  window.__sctPad.buttons[0] = false;
  let k = 0;
  window.__sctRest = setInterval(() => { window.__sctPad.axes = rest[k++ % 2].slice(); }, 40);
  await wait(1500);
}"""


def test_calibrating_the_browser_gamepad_saves_the_sweeps_profile(s, gamepad_frames, tmp_path,
                                                                  monkeypatch):
    """Calibrate in the page (#27 item 2): the fake gamepad swept to its limits and let go
    gives a saved profile whose ranges, centre and dead zone are the sweep's, named with its
    absolute path in the notice, loaded by load_profile (what --profile reads); the arm holds
    still and the pad's grasp button does nothing meanwhile."""
    from sct_sim.devices import load_profile
    from sct_sim.devices.gamepad import standard_gamepad
    from sct_sim.ui import calibration
    from sct_sim.ui.panel import CALIBRATE_LABEL, FINISH_CALIBRATION_LABEL

    rests = []  # the readings the session took as the stick at rest
    measure = calibration.calibrate
    monkeypatch.setattr(calibration, "calibrate",
                        lambda base, rest, seen: rests.append(rest) or measure(base, rest, seen))

    s.reset()
    app = s.app
    path = tmp_path / "pad.json"
    limits = [[-0.85, 0, 0, 0], [0.9, 0, 0, 0], [0, -0.75, 0, 0], [0, 0.8, 0, 0],
              [0, 0, 0, -0.7], [0, 0, 0, 0.95]]
    rest = [[0.03, -0.02, 0, 0.02], [0.05, -0.02, 0, 0.01]]
    s.open_tab_of(s.tab, "Files")
    try:
        s.page.panels[s.pilot].profile_path.value = str(path)
        s.tab.bring_to_front()
        s.click(s.tab, CALIBRATE_LABEL)
        wait_until(lambda: app.calibrating, 10, "the calibration to start")
        s.button(s.tab, FINISH_CALIBRATION_LABEL).wait_for(timeout=30_000)
        start, state = target(app), app.runtime.state.name
        s.tab.evaluate(SWEEP, [limits, rest])
        np.testing.assert_array_equal(target(app), start)  # the arm held still
        assert app.runtime.state.name == state  # the grasp button did nothing
        s.click(s.tab, FINISH_CALIBRATION_LABEL)
        # (the run ends under the session's lock; the file is written, then said, outside it)
        wait_until(lambda: not app.calibrating and not app.notice.startswith("calibrating "),
                   10, "the calibration to finish")
        s.tab.evaluate("clearInterval(window.__sctRest); window.__sctPad.axes = [0, 0, 0, 0]")
        assert path.exists(), app.notice
        assert f"saved to {path.absolute()}" in app.notice and "dead zone" in app.notice
        saved = load_profile(path)
        assert saved == app.profile  # in use now
        # Independently, in the command's frame (standard_gamepad, as the session reads it).
        seen = np.array([standard_gamepad(a, [False] * 17)[0] for a in limits + rest])
        np.testing.assert_allclose(saved.low, seen.min(axis=0), atol=1e-12)
        np.testing.assert_allclose(saved.high, seen.max(axis=0), atol=1e-12)
        # The rest: the let-go readings, which the session sampled every tick (which of the
        # two it saw depends on the page's frames: a frame that takes 0.5 s shows it one).
        at_rest = np.array([standard_gamepad(a, [False] * 17)[0] for a in rest])
        (sampled,) = rests
        assert all(np.any(np.all(np.isclose(at_rest, r), axis=1)) for r in sampled)
        c = np.asarray(saved.centre)
        np.testing.assert_allclose(c, np.median(sampled, axis=0), atol=1e-12)
        hi, lo = np.asarray(saved.high), np.asarray(saved.low)
        noise = max(float(np.max(np.where(r >= c, (r - c) / (hi - c), (c - r) / (c - lo))))
                    for r in sampled)
        assert saved.dead_zone == pytest.approx(1.5 * noise)
        assert 0.0 <= saved.dead_zone < 0.2
    finally:
        s.tab.evaluate("clearInterval(window.__sctRest); window.__sctPad.axes = [0, 0, 0, 0]")
        if app.calibrating:
            app.finish_calibration(s.pilot, tmp_path / "discarded.json")
        app.profile = None
        s.open_tab_of(s.tab, "Drive")


def test_without_the_page_script_viser_hold_messages_still_steer(s):
    """A browser that cannot load the page script (here refused by the browser itself) has no
    channel: the hold buttons move the arm through viser's hold messages as before, and it
    stops after their release."""
    from sct_sim.ui.headless import TIMEOUT_MS

    s.reset()
    app = s.app
    ctx = s.new_context()
    ctx.route("**/sct_sim/input.js", lambda route: route.abort())
    try:
        tab = ctx.new_page()
        n = len(app.clients)
        tab.goto(s.url)
        tab.get_by_role("button", name="Grasp / next").wait_for(timeout=TIMEOUT_MS)
        wait_until(lambda: len(app.clients) > n, 30, "the client to connect")
        client = app.clients[-1]
        assert app.hand_over(s.pilot) and app.pilot == client
        time.sleep(1.0)
        assert not app.inputs.paired(client)  # no script, no channel
        z0 = target(app)[2]
        s.hold(tab, "+z up", lambda: target(app)[2] > z0 + 0.01)  # waits for the release
        run_ticks(app, 0.1)
        rest = target(app)
        run_ticks(app, 0.3)
        np.testing.assert_array_equal(target(app), rest)
    finally:
        if app.pilot != s.pilot:
            app.hand_over(app.pilot)
        ctx.close()
        wait_until(lambda: app.pilot == s.pilot, 10, "control back with the first browser")


def test_a_move_entry_of_the_command_palette_moves_one_step_while_paired(s):
    """viser's command palette (Ctrl+K) triggers the hotkeys' commands; while the page script
    is paired (it takes the keys, so only the palette triggers them) a *Move* entry moves one
    KEY_LEASE_S step at v_max, then the arm stops."""
    from sct_sim.ui.app import KEY_LEASE_S

    s.reset()
    app = s.app
    v_max, dt = app.runtime.sct.v_max, app.sim.control_dt
    s.tab.mouse.click(5, 300)
    s.tab.keyboard.press("Control+KeyK")
    search = s.tab.get_by_placeholder("Search commands...")
    search.wait_for(timeout=30_000)
    search.fill("Move +z up")
    entry = s.tab.locator(".mantine-Spotlight-action", has_text="Move +z up").first
    entry.wait_for(timeout=30_000)
    start = target(app)
    entry.dispatch_event("click")
    wait_until(lambda: target(app)[2] > start[2] + 0.005, 10, "the step")
    wait_until(lambda: not app.holding, 5, "the step to end")
    run_ticks(app, 0.1)
    end = target(app)
    run_ticks(app, 0.3)
    np.testing.assert_array_equal(target(app), end)
    step = float(np.linalg.norm(end - start))
    assert 0.5 * v_max * KEY_LEASE_S < step <= v_max * (KEY_LEASE_S + 2 * dt) + 1e-4, step
    s.tab.keyboard.press("Escape")
