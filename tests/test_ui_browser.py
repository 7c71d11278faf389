"""End-to-end tests of the teleop page in real headless Chromium (playwright, software WebGL).

One server and one browser serve the whole module; every test starts from a reset scene.
Button presses go through the page's DOM; the effects are checked on the server.
"""

import io
import socket
import threading
import time

import numpy as np
import pytest
from helpers import (
    TAP_CM,
    browser_tests,
    follow_the_arrow,
    pixel,
    run_ticks,
    session_in_chromium,
    view_size,
    wait_until,
)

from sct_sim.ui.headless import LARGEST_CANVAS, TIMEOUT_MS, VIEW_POINTS, canvas_drawn, view_pixels

pytestmark = browser_tests()


@pytest.fixture(scope="module")
def s():
    with session_in_chromium() as session:
        yield session


@pytest.fixture(scope="module")
def second(s):
    """A second browser on the page, opened once for the tests that need two (opening a tab
    costs seconds of software WebGL); the last of them closes it mid-correction."""
    ctx, tab, client = s.open_tab()
    yield {"ctx": ctx, "tab": tab, "client": client}
    ctx.close()


def test_page_connects_and_the_scene_renders(s):
    assert s.app.pilot == s.pilot
    s.tab.get_by_text("You steer (browser 1)").wait_for(timeout=TIMEOUT_MS)
    box = s.tab.evaluate(LARGEST_CANVAS)
    assert box["width"] > 300 and box["height"] > 300
    assert canvas_drawn(s.tab)  # open_tab waited for it: a rendered scene, not a blank canvas


def test_the_cup_is_drawn_red_as_sct_sim_render_draws_it(s):
    """The cup's side faces the camera, away from viser's default lights: it drew nearly black
    before the page lit what the camera faces (MuJoCo's headlight does for `sct-sim render`)."""
    from PIL import Image

    s.reset()
    tab = s.tab
    tab.set_viewport_size({"width": 1280, "height": 800})
    try:
        cam = s.server.get_clients()[s.pilot].camera
        wait_until(lambda: view_size(cam) == (1280, 800), what="the camera of the new size")
        with s.app.lock:
            cup = s.app.sim.data.body("object").xpos.copy()
        toward = cam.position - cup
        toward[2] = 0.0
        side = cup + [0.0, 0.0, 0.06] + 0.03 * toward / np.linalg.norm(toward)
        x, y = pixel(cam, side)

        def red_side():
            png = tab.screenshot(clip={"x": x - 3, "y": y - 3, "width": 7, "height": 7},
                                 timeout=TIMEOUT_MS)
            rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
            r, g, b = np.median(rgb, axis=0)
            return r > 110 and r > 2.5 * g and r > 2.5 * b

        wait_until(red_side, 30.0, "the cup's side to be drawn red")
    finally:
        tab.set_viewport_size({"width": 800, "height": 600})


def test_the_software_webgl_notice_leaves_the_task_in_view(s):
    """viser's own notice (software WebGL only, top left, closed with its ×) covers none of
    what the pilot steers by: the gripper, the object, the constraint's path, the joystick."""
    from sct_sim.ui.page import KNOB_ANCHOR

    notice = s.tab.get_by_text("Software WebGL rendering detected")
    notice.wait_for(timeout=TIMEOUT_MS)  # this test is about that notice: it must be there
    box = notice.locator("xpath=ancestor::div[contains(@class, 'Notification-root')]")
    box = box.bounding_box(timeout=TIMEOUT_MS)
    cam = s.server.get_clients()[s.pilot].camera
    wait_until(lambda: cam.image_height > 0, what="the browser's camera")
    assert pixel(cam, cam.look_at) == pytest.approx(np.divide(view_size(cam), 2))
    path = s.app.runtime.constraint.centers
    task = {
        "gripper": s.app.sim.tcp_pose()[0], "object": s.app.sim.object_pose()[0],
        "joystick": KNOB_ANCHOR, **{f"path point {k}": p for k, p in enumerate(path[::5])},
    }
    covered = {
        name: xy for name, xy in ((n, pixel(cam, p)) for n, p in task.items())
        if box["x"] <= xy[0] <= box["x"] + box["width"]
        and box["y"] <= xy[1] <= box["y"] + box["height"]
    }
    assert covered == {}, f"the notice {box} covers {covered}"


def test_holding_a_joystick_button_moves_the_tcp(s):
    s.reset()
    z0 = s.app.sim.tcp_pose()[0][2]
    s.hold(s.tab, "+z up", lambda: s.app.sim.tcp_pose()[0][2] - z0 > 0.03)
    assert s.app.runtime.state.name == "approach"


def test_a_tap_on_a_hold_button_moves_at_most_as_long_as_it_was_held(s):
    """A 0.1 s tap moves the target v_max for at most as long as the button was held, however
    late the page runs its handlers or viser sends its own (late) hold messages, and not a tick
    after the release reaches the session (#27): the page's script stamps the press and release
    with the page's clock, and the session moves only the time they vouch for."""
    s.reset()
    app = s.app
    v_max = app.runtime.sct.v_max
    for _ in range(3):
        s.point_at(s.tab, "+z up")
        with app.lock:
            target0, tcp0 = app.runtime.target.copy(), app.sim.tcp_pose()[0].copy()
        began = time.monotonic()
        s.tab.mouse.down()
        time.sleep(0.1)
        s.tab.mouse.up()
        held_s = time.monotonic() - began  # an upper bound on the page's interval
        wait_until(lambda: not app.holding, 10.0, "the release")
        run_ticks(app, 0.05)  # the tick after the release has run
        with app.lock:
            target1 = app.runtime.target.copy()
        run_ticks(app, 1.0)  # the arm catches up with its target
        with app.lock:
            target2, tcp2 = app.runtime.target.copy(), app.sim.tcp_pose()[0].copy()
        np.testing.assert_array_equal(target2, target1)  # released: not a tick more
        moved = float(np.linalg.norm(target2 - target0))
        assert moved <= v_max * held_s + 1e-4, (moved, held_s)
        TAP_CM.append((100 * moved, 100 * float(np.linalg.norm(tcp2 - tcp0)), held_s))


def test_hotkeys_move_the_tcp(s):
    s.reset()
    z0 = s.app.sim.tcp_pose()[0][2]
    s.tab.mouse.click(5, 300)  # focus the page, not a text field

    def pressed():
        s.tab.keyboard.press("U", delay=300)  # held 0.3 s: the page sees it held, it moves
        return s.app.sim.tcp_pose()[0][2] - z0 > 0.02

    wait_until(pressed, 30.0, "the TCP to rise on U")


def test_dragging_the_knob_drives_and_releasing_it_springs_back(s):
    from sct_sim.ui.page import KNOB_ANCHOR

    s.reset()
    app = s.app
    z0 = app.sim.tcp_pose()[0][2]
    s.drag_knob_up(s.tab, s.pilot, lambda: app.sim.tcp_pose()[0][2] - z0 > 0.01, "the TCP to rise")
    knob = s.page._knobs[s.pilot]
    wait_until(lambda: np.allclose(knob.position, KNOB_ANCHOR), 10.0, "the knob to spring back")
    run_ticks(app, 0.1)  # the release has reached the sim thread
    with app.lock:
        target = app.runtime.target.copy()
    run_ticks(app, 0.5)
    np.testing.assert_array_equal(app.runtime.target, target)  # released: u = 0 holds still


def test_grasp_moves_the_state_machine(s):
    s.reset()
    assert s.app.runtime.state.name == "approach"
    s.click(s.tab, "Grasp / next")
    wait_until(lambda: s.app.runtime.state.name == "lift", what="the lift state")


def test_correction_bends_the_mean_updates_the_mesh_and_undo_restores(s):
    s.reset()
    app, page = s.app, s.page
    before = app.runtime.constraint.centers.copy()
    meshes, vertices = page.mesh_updates, np.array(page.cylinder.vertices)
    s.click(s.tab, "Enter correction mode")
    wait_until(lambda: app.mode == "correction", what="correction mode")
    wait_until(lambda: page.sphere.visible, 5.0, "the red sphere")
    # +z slides ŝ along the rising start and bends it up at the same time (the path rises at
    # about 40° there: across enough for the nullify rule to let the bend through).
    s.hold(s.tab, "+z up", lambda: app.runtime.deformation_pct > 2.0)
    with app.lock:
        bent = app.runtime.preview_constraint.centers
    assert (bent - before)[:, 2].max() > 0.005  # the mean rose where it was pushed
    wait_until(lambda: page.mesh_updates > meshes, 5.0, "a cylinder upload")
    wait_until(lambda: not np.allclose(page.cylinder.vertices, vertices), 5.0, "new vertices")
    s.click(s.tab, "Leave correction mode")
    wait_until(lambda: app.mode == "teleop", what="teleop mode")
    with app.lock:
        assert len(app.runtime.state.corrections) == 1
    wait_until(lambda: not page.sphere.visible, 5.0, "the red sphere to hide")
    s.click(s.tab, "Undo correction")
    wait_until(lambda: not app.runtime.state.corrections, what="the undo")
    with app.lock:  # the undo pops, then rebuilds under the lock: wait for all of it
        np.testing.assert_allclose(app.runtime.constraint.centers, before, atol=1e-12)
    wait_until(lambda: np.allclose(page.cylinder.vertices, vertices, atol=1e-6), 5.0,
               "the cylinder to be redrawn as before")


def test_server_listens_on_loopback_only(s):
    # The gateway where the user asked (127.0.0.1 by default), viser behind it on loopback.
    assert s.served.gateway.host == "127.0.0.1" and s.server.get_host() == "127.0.0.1"
    for port in (s.served.gateway.get_port(), s.server.get_port()):
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
        # 127.0.0.2 reaches this machine too, but the socket is bound to 127.0.0.1 only.
        with pytest.raises(OSError):
            socket.create_connection(("127.0.0.2", port), timeout=5).close()


def test_record_and_play_back_a_demo_from_the_page(s, tmp_path):
    from sct_sim.demos import DemoSet

    s.reset()
    app = s.app
    path = tmp_path / "browser.npz"
    panel = s.page.panels[s.pilot]
    # Recording is driven and stopped on the Drive tab: no tab switch between.
    selected = s.tab.get_by_role("tab", name="Drive")
    s.click(s.tab, "Record demo")
    wait_until(lambda: app.mode == "recording", what="recording mode")
    wait_until(lambda: not s.page.cylinder.visible and not s.page.mean.visible, 5.0,
               "the constraint to be hidden while recording")
    z0 = app.sim.tcp_pose()[0][2]
    s.hold(s.tab, "+z up", lambda: app.sim.tcp_pose()[0][2] - z0 > 0.02)
    panel.demo_path.value = str(tmp_path)  # a folder: the save fails, the demo is kept
    s.click(s.tab, "Stop & save demo")
    s.tab.get_by_text("the demonstration is kept").wait_for(timeout=TIMEOUT_MS)
    panel.demo_path.value = str(path)
    s.click(s.tab, "Stop & save demo")
    wait_until(path.exists, what="the demo file")
    assert selected.get_attribute("aria-selected") == "true"
    assert app.mode == "teleop"
    (demo,) = DemoSet.load(path).demos
    assert demo.tcp_pos[-1, 2] - demo.tcp_pos[0, 2] > 0.02
    assert demo.command[:, 2].max() == 1.0

    s.open_tab_of(s.tab, "Files")
    s.click(s.tab, "Play back file")
    try:
        wait_until(lambda: app.mode == "playback", 45.0, "playback mode")
    except AssertionError as exc:
        raise AssertionError(f"{exc} (mode {app.mode}, notice {app.notice!r})") from None
    s.tab.get_by_text(f"playback of demo 1 of 1 from {path}").wait_for(timeout=TIMEOUT_MS)
    wait_until(lambda: s.page.demo_path is not None and s.page.demo_path.visible
               and not s.page.cylinder.visible, 5.0, "the demo's own path instead of the tube")
    slider = s.tab.get_by_role("slider").first

    def at_the_end():  # retried: the slider is enabled and sized a moment after the mode change
        slider.press("End")  # the timeline's last sample
        return app.snapshot().playback_index == len(demo) - 1

    wait_until(at_the_end, 30.0, "the seek to the last sample")
    np.testing.assert_allclose(app.sim.data.qpos, demo.qpos[-1], atol=1e-12)
    s.click(s.tab, "Stop playback")
    wait_until(lambda: app.mode == "teleop", what="teleop mode")
    wait_until(lambda: s.page.cylinder.visible, 5.0, "the constraint to be drawn again")
    s.open_tab_of(s.tab, "Drive")


def test_scenario_reload_rebuilds_the_scene(s):
    app, page = s.app, s.page
    assert app.set_scenario(s.pilot, "thermos")
    wait_until(lambda: page.drawn_scene == app.scene_version, what="the new scene")
    wait_until(lambda: page.drawn_geometry == app.geometry_version, what="the new constraint")
    assert s.server.scene.get_handle_by_name("/bodies/object") is not None
    assert not app.notice.startswith("page error")
    assert app.set_scenario(s.pilot, "cup-edge")
    wait_until(lambda: page.drawn_scene == app.scene_version, what="the cup scene")


def test_the_drinks_tilt_shows_its_angle_and_no_constraint(s):
    """The drink scenario runs the drink SCT; its hand-coded tilt has no cylinder, mean or
    arrow, and the status names the state with its angle as the pilot pulls the stick."""
    import re

    s.reset()
    app, page = s.app, s.page
    assert app.set_scenario(s.pilot, "drink"), app.notice
    try:
        wait_until(lambda: page.drawn_scene == app.scene_version, 60.0, "the drink scene")
        s.tab.get_by_text("with the shipped drink SCT").wait_for(timeout=TIMEOUT_MS)
        wait_until(lambda: page.cylinder.visible, 5.0, "the approach's constraint")

        def grasp_then_tilt(snap):
            if snap.hint == "at the grasp pose: press Grasp":
                app.trigger(app.pilot)
            return snap.state == "tilt"

        with app.lock:  # faster than real time: the sim thread waits meanwhile
            follow_the_arrow(app, app.pilot, grasp_then_tilt, app.step_once)
            app.set_command(app.pilot, np.zeros(3))
        s.tab.get_by_text("tilt: pull back (−x) to tip the cup").wait_for(timeout=TIMEOUT_MS)
        wait_until(lambda: not page.cylinder.visible and not page.mean.visible, 5.0,
                   "the constraint to be hidden in the tilt")
        assert not page.arrow.visible
        s.hold(s.tab, "-x back", lambda: app.runtime.tilt_deg > 15.0)
        shown = app.runtime.tilt_deg
        assert app.runtime.state.name == "tilt" and 15.0 < shown <= 60.0
        s.tab.get_by_text(re.compile(f"state tilt {shown:.0f}°")).first.wait_for(
            timeout=TIMEOUT_MS)
        assert not page.cylinder.visible and not page.mean.visible
    finally:
        app.set_command(app.pilot, np.zeros(3))
        assert app.set_scenario(s.pilot, "cup-edge"), app.notice
        wait_until(lambda: page.drawn_scene == app.scene_version, 60.0, "the cup scene")
        wait_until(lambda: page.cylinder.visible, 5.0, "the pick's constraint")


def drive_along_the_arrow(app, until):
    """Steer as a person following the page's arrow would (through the app, for speed)."""

    def next_tick():
        t0, end = app.sim.time, time.monotonic() + 30.0
        while app.sim.time == t0 and time.monotonic() < end:
            time.sleep(0.001)

    return follow_the_arrow(app, app.pilot, until, next_tick)


def test_the_page_shows_the_way_the_grasp_pose_and_the_pick(s):
    s.reset()
    app, page = s.app, s.page
    wait_until(lambda: page.arrow.visible, 5.0, "the guidance arrow")
    with app.lock:
        target, direction = app.runtime.target.copy(), app.runtime.travel_direction
    start, tip = np.asarray(page.arrow.points[0], dtype=float)
    np.testing.assert_allclose(start, target, atol=2e-3)
    np.testing.assert_allclose((tip - start) / np.linalg.norm(tip - start), direction, atol=0.05)
    assert direction[2] > 0.5  # from rest the path rises first: the arrow says "up"
    drive_along_the_arrow(app, lambda snap: snap.hint == "at the grasp pose: press Grasp")
    s.tab.get_by_text("at the grasp pose: press Grasp").wait_for(timeout=TIMEOUT_MS)
    wait_until(lambda: not page.arrow.visible, 5.0, "the arrow to hide at the end")
    s.click(s.tab, "Grasp / next")
    wait_until(lambda: app.runtime.state.name == "lift", what="the lift state")
    drive_along_the_arrow(app, lambda snap: snap.outcome is not None)
    app.set_command(app.pilot, np.zeros(3))
    assert app.outcome.success
    s.tab.get_by_text("picked: the object is lifted and held").first.wait_for(timeout=TIMEOUT_MS)


def test_each_browser_has_its_own_fields_and_a_watcher_cannot_act(s, second, tmp_path):
    s.reset()
    app = s.app
    tab2, watcher = second["tab"], second["client"]
    try:
        mine, theirs = tmp_path / "pilot.json", tmp_path / "watcher.json"
        watcher_name = app.name(watcher)
        tab2.get_by_text(f"You are watching ({watcher_name})").wait_for(timeout=TIMEOUT_MS)
        s.open_tab_of(tab2, "Files")
        field = tab2.get_by_role("textbox").first  # the Files tab's first field: SCT path
        field.fill(str(theirs), timeout=TIMEOUT_MS)
        field.press("Enter")
        panel2 = s.page.panels[watcher]
        wait_until(lambda: panel2.sct_path.value == str(theirs), what="the watcher's text")
        assert tab2.get_by_role("button", name="Save SCT").is_disabled()
        s.open_tab_of(tab2, "Drive")
        assert tab2.get_by_role("button", name="Reset").is_disabled()

        s.page.panels[s.pilot].sct_path.value = str(mine)
        s.open_tab_of(s.tab, "Files")
        s.click(s.tab, "Save SCT")
        wait_until(mine.exists, what="the pilot's save")
        assert not theirs.exists()  # the watcher's typing changed nothing for the pilot
        # (The hand-over button itself is clicked in test_second_page_watches_...)
        assert app.hand_over(s.pilot) and app.pilot == watcher
        s.tab.get_by_text(f"control handed over to {watcher_name}").wait_for(timeout=TIMEOUT_MS)
        tab2.get_by_text(f"You steer ({watcher_name})").wait_for(timeout=TIMEOUT_MS)
        s.open_tab_of(tab2, "Files")
        s.click(tab2, "Save SCT")
        wait_until(theirs.exists, what="the new pilot's save to its own path")
        assert app.hand_over(watcher) and app.pilot == s.pilot
        s.open_tab_of(tab2, "Drive")
    finally:
        s.open_tab_of(s.tab, "Drive")


def test_the_status_stays_in_view_whichever_tab_is_open(s):
    tab = s.tab
    tab.set_viewport_size({"width": 1280, "height": 800})
    try:
        status = tab.get_by_text("sim time").first
        for name in ("Files", "Drive"):
            s.open_tab_of(tab, name)
            box = status.bounding_box()
            assert box is not None and 0 <= box["y"] and box["y"] + box["height"] <= 800, name
    finally:
        tab.set_viewport_size({"width": 800, "height": 600})


def test_second_page_watches_until_handed_over_and_its_disconnect_discards(s, second):
    """Runs last of the tests that use the second browser: it closes it."""
    s.reset()
    app = s.app
    ctx2, tab2, watcher = second["ctx"], second["tab"], second["client"]
    try:
        tab2.get_by_text("You are watching").wait_for(timeout=TIMEOUT_MS)
        target = app.runtime.target.copy()
        for name in ("+z up", "Enter correction mode", "Grasp / next"):
            assert s.button(tab2, name).is_disabled(), name  # a watcher's buttons send nothing
        # Its knob still sends: the app receives the command and ignores it.
        n = app.refused_inputs
        s.drag_knob_up(tab2, watcher, lambda: app.refused_inputs > n,
                       "the watcher's knob to arrive and be ignored")
        run_ticks(app)
        np.testing.assert_array_equal(app.runtime.target, target)
        assert app.mode == "teleop" and app.runtime.state.name == "approach"

        before = app.runtime.constraint.centers.copy()
        s.click(s.tab, "Hand over control")
        wait_until(lambda: app.pilot == watcher, what="the hand-over")
        tab2.get_by_text("You steer").wait_for(timeout=TIMEOUT_MS)
        s.click(tab2, "Enter correction mode")
        wait_until(lambda: app.mode == "correction", what="correction mode")
        s.hold(tab2, "+z up", lambda: app.runtime.deformation_pct > 1.0)
    finally:
        ctx2.close()  # the new pilot leaves in the middle of its correction
    wait_until(lambda: app.pilot == s.pilot, what="the first page to steer again")
    with app.lock:
        assert app.mode == "teleop"
        assert not app.runtime.state.corrections
        np.testing.assert_allclose(app.runtime.constraint.centers, before, atol=1e-12)


def test_a_new_browser_is_shown_the_scene_once_it_has_drawn_its_panel(s, monkeypatch):
    """A browser's first frame is its panel; the scene follows once the browser answers the
    page's render request (README, *Start-up*). Here the request is held back on the server:
    the panel and its status are there, the 3-D view stays blank, and the scene comes once the
    request goes out and is answered, lit in its first frame as it stays."""
    import viser

    release = threading.Event()
    render = viser.ClientHandle.get_render

    def held_back(self, *args, **kwargs):
        release.wait(TIMEOUT_MS / 1000)
        return render(self, *args, **kwargs)

    monkeypatch.setattr(viser.ClientHandle, "get_render", held_back)
    ctx = s.new_context()
    try:
        tab = ctx.new_page()
        tab.goto(s.url)
        tab.get_by_role("button", name="Grasp / next").wait_for(timeout=TIMEOUT_MS)
        tab.get_by_text("You are watching").wait_for(timeout=TIMEOUT_MS)
        assert not canvas_drawn(tab)
        release.set()
        wait_until(lambda: canvas_drawn(tab), TIMEOUT_MS / 1000, "the scene to be drawn")
        view = tab.evaluate(VIEW_POINTS, 7)  # the same points in both screenshots
        first = view_pixels(tab, view)
        time.sleep(3.0)  # what arrives late (an environment map did) has arrived by now
        settled = view_pixels(tab, view)
        # The scene is lit the same from the first frame it is drawn in: no washed-out start.
        assert np.abs(settled - first).mean() < 4.0, np.abs(settled - first).mean()
    finally:
        release.set()
        ctx.close()
