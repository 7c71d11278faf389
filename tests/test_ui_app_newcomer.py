"""The page as a newcomer meets it (issue #32), without a browser: where saves go, the first
result's clock, the notices' lifetime, a hint in every state, recording, playback and the
correction mode's held buttons and stiff places."""

import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import viser
from helpers import PILOT, WATCHER, follow_the_arrow, run, teleop_app

from sct_sim.cli import main
from sct_sim.demos import DemoSet
from sct_sim.resources import SHIPPED_DEMOS
from sct_sim.ui import TeleopApp, TeleopPage
from sct_sim.ui.app import STIFF_NOTICE
from sct_sim.ui.files import DEMO_PATH, LEARNED_SCT_PATH, SCT_SAVE_PATH
from sct_sim.ui.joystick import CORRECTION_HOLD
from sct_sim.ui.page import BrowserPanel, status_markdown
from sct_sim.ui.panel import RECIPE
from sct_sim.ui.session import NOTICE_S

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture()
def app():
    return teleop_app(PILOT)


def record(app, path, side=0.0):
    """Record a short demonstration (forward and down, close, lift) and save it to ``path``."""
    assert app.start_recording(PILOT)
    run(app, [1.0, side, -0.3], 60, release=True)
    assert app.trigger(PILOT)
    run(app, [0.0, 0.0, 0.0], 40, release=True)
    run(app, [0.0, 0.0, 1.0], 60, release=True)
    assert app.stop_recording(PILOT, path), app.notice
    return app.notice


@pytest.fixture()
def panel_of():
    """``panel_of(app, client)``: a browser's panel built on a real viser server (no browser)."""
    servers = []

    def build(app, client):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        servers.append(server)
        page = TeleopPage(server, app)
        page.close()  # no redraw thread: tests draw with page._sync
        fake = SimpleNamespace(client_id=client, gui=server.gui, scene=server.scene)
        return page, BrowserPanel(fake, page)

    yield build
    for server in servers:
        server.stop()


# ------------------------------------------------------------------ 2. where files go
def test_the_pages_saves_go_under_out_and_their_notices_name_the_full_path(
        app, tmp_path, monkeypatch, panel_of):
    monkeypatch.chdir(tmp_path)
    _, panel = panel_of(app, PILOT)
    assert (panel.sct_path.value, panel.demo_path.value) == (SCT_SAVE_PATH, DEMO_PATH)
    assert Path(SCT_SAVE_PATH).parts[0] == Path(DEMO_PATH).parts[0] == "out"
    assert app.save(PILOT, panel.sct_path.value)
    sct = tmp_path / SCT_SAVE_PATH
    assert sct.exists() and app.notice == f"saved the SCT to {sct}"
    notice = record(app, panel.demo_path.value)
    assert notice.startswith(f"saved demonstration 1 to {tmp_path / DEMO_PATH};")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing in the start folder


# ------------------------------------------------------------------ 3. the first result
def test_the_sim_waits_for_a_browser_and_the_result_counts_from_the_first_move():
    app = TeleopApp()
    for _ in range(20):
        assert not app.step_once()
    assert app.sim.time == 0.0  # nobody steers: nothing runs
    app.connect(PILOT)
    run(app, [0.0, 0.0, 0.0], 150, release=True)  # the pilot reads the page for 1.5 s
    first_move = app.sim.time
    assert first_move == pytest.approx(1.5)

    def grasp_at_the_pose(snap):
        if snap.hint == "at the grasp pose: press Grasp":
            app.trigger(PILOT)
        return snap.outcome is not None

    snap = follow_the_arrow(app, PILOT, grasp_at_the_pose, app.step_once)
    assert app.outcome.success
    t = app.outcome.time - first_move
    assert snap.outcome == f"picked: the object is lifted and held, {t:.1f} s after the first move"
    text = status_markdown(snap)
    assert text.count("picked") == 1 and "picked" not in app.notice  # said once


def test_notices_leave_after_a_while_and_do_not_greet_a_new_browser(app, panel_of):
    now = [100.0]
    app.clock = lambda: now[0]
    assert app.reset(PILOT)
    assert app.snapshot().notice == "reset"
    now[0] += NOTICE_S - 0.5
    assert app.snapshot().notice == "reset"
    now[0] += 1.0
    assert app.snapshot().notice == "" and "_reset_" not in status_markdown(app.snapshot())
    assert app.reset(PILOT)  # said again: fresh for the browsers that were there
    now[0] += 1.0
    app.connect(WATCHER)
    _, panel = panel_of(app, WATCHER)
    assert "reset" not in panel.status.content  # not news to a browser that just came
    now[0] += 1.0
    assert app.hand_over(PILOT)
    panel.show(app.snapshot())
    assert "_control handed over to browser 2_" in panel.status.content


# ------------------------------------------------------------------ 4. a hint in every state
def test_every_state_and_mode_of_a_pick_says_what_to_do_next(app, tmp_path):
    hints = {}

    def look(snap):
        hints.setdefault(snap.state, set()).add(snap.hint)
        assert snap.hint, f"no hint in {snap.mode} {snap.state}"
        if snap.hint == "at the grasp pose: press Grasp":
            app.trigger(PILOT)
        return snap.mode == "done"

    snap = follow_the_arrow(app, PILOT, look, app.step_once)
    assert hints["approach"] == {"approach: push along the green arrow to the grasp pose",
                                 "at the grasp pose: press Grasp"}
    assert "lift: push up" in hints["lift"]
    assert snap.hint == "the SCT has run to its end: press Reset to go again"
    assert app.reset(PILOT) and app.toggle_correction(PILOT)
    assert app.snapshot().hint.startswith("slide the red sphere along the path")
    assert app.toggle_correction(PILOT) and app.start_recording(PILOT)
    assert app.snapshot().hint.startswith("approach: drive the open gripper around the object")
    assert app.trigger(PILOT)
    app.step_once()
    assert app.snapshot().hint == "lift: drive on; Stop & save demo ends the demonstration"
    assert app.stop_recording(PILOT, tmp_path / "d.npz")
    assert app.load_playback(PILOT, SHIPPED_DEMOS, 0)
    assert app.snapshot().hint.startswith("drag the Timeline or tick Play")


# ------------------------------------------------------------------ 5. recording
def test_a_recording_is_judged_as_it_goes(app):
    assert app.start_recording(PILOT)
    for _ in range(400):  # straight forward from rest: the fingers run into the table's edge
        run(app, [1.0, 0.0, 0.0], 1, release=True)
        if app.snapshot().outcome is not None:
            break
    snap = app.snapshot()
    assert snap.mode == "recording"
    assert snap.outcome is not None and snap.outcome.startswith("a finger touched the table")
    assert "**result** a finger touched the table" in status_markdown(snap)


def test_demos_are_numbered_alike_when_saved_and_played_and_the_recipe_works(
        app, tmp_path, monkeypatch, panel_of):
    monkeypatch.chdir(tmp_path)
    first = record(app, DEMO_PATH, side=0.3)
    assert first.endswith("record at least one more to learn an SCT from them")
    second = record(app, DEMO_PATH, side=-0.3)
    demos = tmp_path / DEMO_PATH
    learn = f"sct-sim learn {demos} --out {LEARNED_SCT_PATH}"
    assert second == f"saved demonstration 2 to {demos}; learn an SCT from them: {learn}"
    assert app.load_playback(PILOT, DEMO_PATH, 1)
    assert app.notice.startswith(f"playback of demo 2 of 2 from {demos}:")
    assert not app.load_playback(PILOT, DEMO_PATH, 2)
    assert app.notice == f"{demos} has 2 demos; there is no demo 3"
    assert app.stop_playback(PILOT)
    page, panel = panel_of(app, PILOT)
    assert panel.demo_number.value == 1  # the first demo, as the saves count
    # The recipe the page and the README give: learn from the browser demos, then teleop it.
    assert learn.replace(str(demos), DEMO_PATH) in RECIPE
    assert f"sct-sim teleop --sct {LEARNED_SCT_PATH}" in RECIPE
    readme = " ".join(README.read_text(encoding="utf-8").split())
    assert f"sct-sim learn {DEMO_PATH} --out {LEARNED_SCT_PATH}" in readme
    assert f"sct-sim teleop --sct {LEARNED_SCT_PATH}" in readme
    assert main(["learn", DEMO_PATH, "--out", LEARNED_SCT_PATH]) == 0
    learned = TeleopApp(sct_path=LEARNED_SCT_PATH)
    assert learned.sct.name == "pick" and len(learned.sct.states) == 2


# ------------------------------------------------------------------ 6. playback
def test_playback_draws_the_demos_own_path_and_names_its_phase(app, panel_of):
    page, _ = panel_of(app, PILOT)
    page._sync(force=True)
    assert page.cylinder.visible and page.demo_path is None
    assert app.load_playback(PILOT, SHIPPED_DEMOS, 1)
    demo = DemoSet.load(SHIPPED_DEMOS).demos[1]
    page._sync(force=True)
    assert not page.cylinder.visible and not page.mean.visible
    assert page.demo_path.visible
    drawn = np.asarray(page.demo_path.points, dtype=float)
    np.testing.assert_allclose(drawn[:, 0], demo.tcp_pos[:-1], atol=1e-6)
    np.testing.assert_allclose(drawn[-1, 1], demo.tcp_pos[-1], atol=1e-6)
    names = DemoSet.load(SHIPPED_DEMOS).state_names
    for k in (0, len(demo) - 1):
        assert app.seek(PILOT, k)
        assert app.snapshot().state == names[demo.phase[k]]
    assert {app.snapshot().state, names[demo.phase[0]]} == {"lift", "approach"}
    assert app.stop_playback(PILOT)
    page._sync(force=True)
    assert page.cylinder.visible and not page.demo_path.visible


# ------------------------------------------------------------------ 7. correction mode
def test_a_held_button_slides_the_sphere_slower_than_the_full_knob(app):
    """(A held push that bends keeps full deflection: test_ui_browser.py's correction test.)"""
    assert app.toggle_correction(PILOT)
    corr = app.runtime.correction
    axis = int(np.argmax(np.abs(corr.tangent())))
    sign = float(np.sign(corr.tangent()[axis]))
    s0 = corr.s_hat
    for _ in range(50):
        app.hold(PILOT, axis, sign)
        app.step_once()
    app.release(PILOT, axis)
    held = corr.s_hat - s0
    u = np.zeros(3)
    u[axis] = sign
    s1 = corr.s_hat
    run(app, u, 50, release=True)
    knob = corr.s_hat - s1
    assert knob > 0.05 and held == pytest.approx(CORRECTION_HOLD * knob, rel=0.2)


def test_a_stiff_place_is_named_and_a_soft_one_is_not(app):
    assert app.toggle_correction(PILOT)
    corr = app.runtime.correction
    assert corr.s_hat < 0.01  # at rest: where every demonstration starts alike

    def push_across(seconds):
        t = corr.tangent()
        across = np.cross(t, [0.0, 1.0, 0.0])
        run(app, across / np.linalg.norm(across), int(seconds / app.sim.control_dt), release=True)

    push_across(1.5)
    assert app.notice == STIFF_NOTICE
    assert re.match(r"the path barely moves here: the demonstrations agree closely", STIFF_NOTICE)
    assert app.undo(PILOT)
    corr = app.runtime.correction
    run(app, corr.tangent(), 120, release=True)  # slide on to where the demonstrations differ
    assert corr.s_hat > 0.2
    before = corr.mean.copy()
    push_across(1.5)
    assert app.notice != STIFF_NOTICE
    assert np.max(np.linalg.norm(corr.mean - before, axis=1)) > 0.03


# ------------------------------------------------------------------ 8. looks
def test_a_panel_is_built_with_its_text_so_it_does_not_jump_when_filled(app, panel_of):
    _, panel = panel_of(app, PILOT)  # not shown yet: what a browser gets first
    assert panel.role.content == "**You steer** (browser 1)."
    assert panel.status.content == status_markdown(app.snapshot())


def test_a_scenario_switch_sends_the_new_bodies_already_in_place(app, panel_of, monkeypatch):
    import contextlib

    from mjviser import ViserMujocoScene

    page, _ = panel_of(app, PILOT)
    events, depth = [], [0]
    atomic = page.server.atomic

    @contextlib.contextmanager
    def counted():
        depth[0] += 1
        try:
            with atomic():
                yield
        finally:
            depth[0] -= 1
            if depth[0] == 0:
                events.append("sent")

    build, pose = page._build_scene, ViserMujocoScene.update_from_arrays
    monkeypatch.setattr(page.server, "atomic", counted)
    monkeypatch.setattr(page, "_build_scene", lambda: (events.append("build"), build())[1])
    monkeypatch.setattr(ViserMujocoScene, "update_from_arrays",
                        lambda self, *a, **k: (events.append("pose"), pose(self, *a, **k))[1])
    assert app.set_scenario(PILOT, "thermos")
    page._sync()
    first = events.index("build")
    assert events[first + 1] == "pose"  # posed before anything is sent
