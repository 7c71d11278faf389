"""The teleop session on the drinking scenarios, without a browser: the task's SCT, the
hand-coded tilt state on the page, the drink's hints and judge, and recording a drink."""

from types import SimpleNamespace

import numpy as np
import pytest
import viser
from helpers import PILOT, run, teleop_app

from sct_sim.demos import DemoSet
from sct_sim.errors import InvalidInputError
from sct_sim.resources import DEFAULT_SCT
from sct_sim.sct.skills import SKILLS
from sct_sim.sct.tilt import TiltState
from sct_sim.ui import TeleopApp, TeleopPage
from sct_sim.ui.app import tilt_hint
from sct_sim.ui.page import BrowserPanel, status_markdown

TILT_HINT = "tilt: pull back (−x) to tip the cup, push forward to bring it upright"
HAND_CODED = "state 'tilt' is hand-coded: it has no learned constraint to correct"


def started(scenario="drink", sct=None):
    return teleop_app(PILOT, scenario=scenario, sct_path=sct)


@pytest.fixture()
def app():
    return started()


class Drinker:
    """A person who follows the page: the arrow, Grasp at the grasp pose, Next at the end;
    in the tilt, pull back to 35°, hold it 1.3 s, push it upright."""

    def __init__(self, app):
        self.app, self.sipped_at = app, None
        self.hints: dict[str, set] = {}

    def command(self, s):
        if s.state != "tilt":
            return np.zeros(3) if s.travel_direction is None else s.travel_direction
        if self.sipped_at is None and s.tilt_deg >= 35.0:
            self.sipped_at = s.sim_time
        if self.sipped_at is None:
            return np.array([-1.0, 0.0, 0.0])
        return np.zeros(3) if s.sim_time - self.sipped_at < 1.3 else np.array([1.0, 0.0, 0.0])

    def until(self, done, ticks=6000):
        app = self.app
        for _ in range(ticks):
            s = app.snapshot()
            self.hints.setdefault(s.state, set()).add(s.hint)
            if done(s):
                return s
            if s.hint and s.hint.startswith("at the"):  # the grasp pose, the return's end
                app.trigger(PILOT)
            app.set_command(PILOT, self.command(s))
            app.step_once()
        raise AssertionError(f"not reached in {ticks} ticks (notice {app.notice!r})")


def to_tilt(app):
    s = Drinker(app).until(lambda s: s.state == "tilt")
    app.set_command(PILOT, np.zeros(3))
    return s


# ------------------------------------------------------------------ the task's SCT
def test_a_scenario_runs_its_tasks_shipped_sct_by_default():
    from sct_sim.cli import build_parser

    assert build_parser(["teleop"]).parse_args(["teleop", "--scenario", "drink"]).sct is None
    drink, pick = started("drink-head-forward"), started("cup-edge")
    assert drink.sct.name == "drink" and pick.sct.name == "pick"
    assert [s.name for s in drink.runtime.sct.states] == list(SKILLS["drink"].state_names)


def test_an_sct_of_another_skill_is_a_one_line_error_at_start_up(capsys):
    from sct_sim.cli import main

    with pytest.raises(InvalidInputError, match="'pick' skill cannot run the 'drink' task"):
        TeleopApp("drink", DEFAULT_SCT)
    assert main(["teleop", "--scenario", "cup-edge", "--sct", "drink_cup", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert ("an SCT for the 'drink' skill cannot run the 'pick' task of scenario 'cup-edge' "
            "(its shipped SCT: assets/sct/pick_cup.json)") in err


@pytest.mark.slow
def test_a_scenario_of_another_task_loads_its_shipped_sct_and_one_of_the_same_keeps_it():
    app = started("cup-edge")
    pick = app.sct
    assert app.set_scenario(PILOT, "thermos") and app.sct is pick  # same task: kept
    assert app.notice == "loaded scenario thermos"
    assert app.set_scenario(PILOT, "drink")
    assert app.notice == (
        "loaded scenario drink with the shipped drink SCT assets/sct/drink_cup.json")
    assert app.sct.name == "drink" and app.runtime.sct is app.sct
    assert app.runtime.state.name == "approach" and app.runtime.constraint is not None
    assert app.set_scenario(PILOT, "cup-center")
    assert app.sct.name == "pick" and app.sct is not pick  # the shipped one, loaded afresh
    assert app.notice.endswith("with the shipped pick SCT assets/sct/pick_cup.json")


def commit_a_bend(app):
    """Commit a 0.6 s bend: a correction of the SCT, which is all the tests here need (each
    tick of a bend re-solves the KMP: seconds of a full 3.5 s one cost tens of seconds)."""
    assert app.toggle_correction(PILOT)
    run(app, [0.0, 0.0, 1.0], 60, release=True)  # slide along the rising start and bend it up
    assert app.toggle_correction(PILOT) and app.notice.startswith("correction committed")


@pytest.mark.slow
def test_unsaved_corrections_refuse_another_tasks_scenario_until_saved(tmp_path):
    app = started("cup-edge")
    commit_a_bend(app)
    assert app.unsaved_corrections and app.undo(PILOT)
    assert not app.unsaved_corrections  # undone: the SCT is as loaded again
    commit_a_bend(app)
    corrected = app.sct
    assert not app.set_scenario(PILOT, "drink")
    assert app.notice == ("the pick SCT has unsaved corrections: save it (Files, Save SCT) "
                          "before loading drink, which runs the drink SCT")
    assert (app.scenario, app.sct) == ("cup-edge", corrected)
    assert app.set_scenario(PILOT, "cup-center") and app.sct is corrected  # the same task
    assert len(app.runtime.state.corrections) == 1
    assert app.save(PILOT, tmp_path / "corrected.json")
    assert app.set_scenario(PILOT, "drink") and app.sct.name == "drink"
    assert app.set_scenario(PILOT, "cup-edge") and not app.sct.states[0].corrections


@pytest.mark.slow
def test_a_demo_of_another_tasks_scene_plays_back_with_that_tasks_sct():
    from sct_sim.resources import SHIPPED_DEMOS

    app = started("drink")
    assert app.load_playback(PILOT, SHIPPED_DEMOS, 0)
    assert app.scenario == "cup-edge" and app.sct.name == "pick"
    assert app.notice.endswith("; cup-edge runs with the shipped pick SCT assets/sct/pick_cup.json")
    assert app.stop_playback(PILOT)
    run(app, [0.0, 0.0, 1.0], 5, release=True)  # the pick SCT drives the pick scene
    assert app.runtime.state.name == "approach" and app.sim.scenario.name == "cup-edge"


# ------------------------------------------------------------------ the hand-coded state
def test_the_tilt_state_shows_its_angle_no_constraint_no_arrow_and_cannot_be_corrected(app):
    snap = to_tilt(app)
    assert (snap.tilt_deg, snap.has_constraint, snap.travel_direction) == (0.0, False, None)
    assert app.display_constraint()[1] is None
    assert snap.hint == TILT_HINT
    assert "**state** tilt 0° · **scenario** drink" in status_markdown(snap)
    run(app, [-1.0, 0.0, 0.0], 77, release=True)  # 0.77 s of pull at 30°/s
    snap = app.snapshot()
    assert snap.tilt_deg == pytest.approx(23.0, abs=0.5)
    assert status_markdown(snap).startswith("**mode** teleop · **state** tilt 23° ·")
    version, target = app.geometry_version, app.runtime.target.copy()
    assert not app.toggle_correction(PILOT)
    assert app.notice == HAND_CODED and app.mode == "teleop" and app.runtime.correction is None
    assert app.geometry_version == version
    np.testing.assert_array_equal(app.runtime.target, target)
    assert not app.undo(PILOT) and app.notice == "no correction to undo"
    run(app, [1.0, 0.0, 0.0], 10, release=True)  # push forward: back toward upright
    assert app.snapshot().tilt_deg == pytest.approx(20.0, abs=0.5)


@pytest.mark.slow
def test_nothing_held_to_tilt_is_the_hint_and_the_angle_stays(app, monkeypatch):
    to_tilt(app)
    monkeypatch.setattr(app.sim, "grasped", lambda: False)
    run(app, [-1.0, 0.0, 0.0], 20, release=True)
    snap = app.snapshot()
    assert snap.hint == "nothing held to tilt" and snap.tilt_deg == 0.0


def test_the_tilt_hint_speaks_the_states_own_mapping():
    assert tilt_hint(TiltState("tilt")) == TILT_HINT
    assert tilt_hint(TiltState("pour", axis=2, direction=1.0)) == (
        "pour: push up (+z) to tip the cup, push down to bring it upright")


@pytest.mark.slow
def test_the_page_hides_the_constraint_in_the_tilt_and_shows_the_next_one():
    app = started()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        page = TeleopPage(server, app)
        page.close()  # no redraw thread: the test drives _sync itself
        assert page.cylinder.visible and page.mean.visible
        to_tilt(app)
        page._sync(force=True)
        assert not page.cylinder.visible and not page.mean.visible and not page.arrow.visible
        assert page.drawn_geometry == app.geometry_version
        meshes = page.mesh_updates
        Drinker(app).until(lambda s: s.state == "return" and s.travel_direction is not None)
        page._sync(force=True)
        assert page.cylinder.visible and page.mean.visible and page.arrow.visible
        assert page.mesh_updates == meshes + 1  # the return's constraint was drawn
        centers = app.runtime.constraint.centers
        np.testing.assert_allclose(page.mean.points[:, 0], centers[:-1], atol=1e-6)
    finally:
        server.stop()


# ------------------------------------------------------------------ hints and the judge
def test_a_drink_on_the_page_gets_a_hint_per_state_and_is_judged_drunk(app):
    drinker = Drinker(app)
    snap = drinker.until(lambda s: s.outcome is not None)
    assert app.outcome.success and app.notice != snap.outcome  # said once, as the result
    t = app.outcome.time  # timed from the first command, at the first tick (sim time 0)
    assert snap.outcome == f"drunk and brought back in {t:.1f} s"
    assert [e[2] for e in app.runtime.events] == ["lift", "carry", "tilt", "return"]
    entering = "the arm is outside the constraint: push along the arrow to join it"
    seen = {state: hints - {entering} for state, hints in drinker.hints.items()}
    assert seen["approach"] == {"approach: push along the green arrow to the grasp pose",
                                "at the grasp pose: press Grasp"}
    assert seen["lift"] == {"lift: push up"}
    assert seen["carry"] - {"at the end of the carry: hold still, it goes on by itself"} == {
        "carry: push along the arrow toward your mouth"}  # (the end: the mouth is reached)
    assert seen["tilt"] == {TILT_HINT}
    assert seen["return"] == {"return: push along the arrow, press Next at its end"}
    assert "closed on nothing" not in app.notice


@pytest.mark.parametrize(("fake", "notice"), [
    ({"person_force": 6.0},
     "pressed on the face: more than 5 N at {t:.1f} s; press Reset to try again"),
    ({"grasped": True, "lift_height": 0.05, "tilt_deg": 25.0},
     "spilled: the cup tipped beyond 20° farther than 5 cm from the mouth at {t:.1f} s; "
     "press Reset to try again"),
])
def test_a_drinks_failures_have_their_own_notice(app, monkeypatch, fake, notice):
    for name, value in fake.items():
        monkeypatch.setattr(app.sim, name, lambda value=value: value)
    app.step_once()
    assert app.outcome is not None and not app.outcome.success
    # (No command yet: timed from the load.) Said once, on the result line, not as a notice.
    assert app.snapshot().outcome == notice.format(t=app.outcome.time) != app.notice


def test_the_grasp_check_runs_only_when_the_gripper_closes(app):
    snap = Drinker(app).until(lambda s: s.state == "carry")
    assert "closed on nothing" not in app.notice
    monkeypatch = pytest.MonkeyPatch()
    try:  # the cup "slips" as the carry begins: no grasp check there (nothing closed)
        monkeypatch.setattr(app.sim, "grasped", lambda: False)
        run(app, np.zeros(3), int(app.runtime.close_time / app.sim.control_dt) + 2, release=True)
    finally:
        monkeypatch.undo()
    assert "closed on nothing" not in app.notice, snap
    assert app.reset(PILOT) and app.trigger(PILOT)  # far from the cup: closes on nothing
    run(app, np.zeros(3), int(app.runtime.close_time / app.sim.control_dt) + 2, release=True)
    assert app.notice.startswith("the gripper closed on nothing")


# ------------------------------------------------------------------ recording a drink
def test_recording_a_drink_labels_its_phases_and_switches_the_sticks_mode(app, tmp_path):
    assert not app.switch_mode(PILOT) and "while recording" in app.notice
    assert not app.next_phase(PILOT) and "while recording" in app.notice
    assert app.start_recording(PILOT)
    assert app.notice == "recording: drive freely, grasp toggles the gripper, Next phase moves on"
    snap = app.snapshot()
    assert (snap.recording_phase, snap.stick_mode) == ("approach", "translation")
    run(app, [0.0, 0.0, 1.0], 10, release=True)
    assert not app.next_phase(PILOT)
    assert app.notice == "the approach ends with the grasp: close the gripper (Grasp / next) first"
    assert app.trigger(PILOT)
    run(app, np.zeros(3), 5, release=True)
    assert app.snapshot().recording_phase == "lift"
    assert app.switch_mode(PILOT)
    pos, quat = app.snapshot().target, app.snapshot().target_quat
    # rotation mode: the stick turns the gripper, moves nothing
    run(app, [0.0, 1.0, 0.0], 30, release=True)
    snap = app.snapshot()
    assert snap.stick_mode == "rotation"
    np.testing.assert_array_equal(snap.target, pos)
    assert abs(float(np.dot(snap.target_quat, quat))) < np.cos(np.radians(4.0))  # 9° turned
    assert "**phase** lift · **stick** rotation" in status_markdown(snap)
    assert app.switch_mode(PILOT)
    run(app, [1.0, 0.0, 0.0], 5, release=True)
    assert app.snapshot().stick_mode == "translation"
    for phase in ("carry", "tilt", "return"):
        assert app.next_phase(PILOT) and app.notice == f"recording the {phase} phase"
        run(app, [0.0, 0.0, 0.5], 5, release=True)
    assert not app.next_phase(PILOT)
    assert app.notice == "return is the last phase: Stop & save demo ends it"
    mouth = app.sim.site_pos("mouth").copy()
    path = tmp_path / "drinks.npz"
    assert app.stop_recording(PILOT, path) and app.notice == (
        f"saved demonstration 1 to {path}; record at least one more to learn an SCT from them")
    demos = DemoSet.load(path)
    assert demos.state_names == SKILLS["drink"].state_names and demos.site_names == ("mouth",)
    (demo,) = demos.demos
    assert list(np.unique(demo.phase)) == [0, 1, 2, 3, 4] and np.all(np.diff(demo.phase) >= 0)
    np.testing.assert_allclose(demo.site(demos.site_names, "mouth")[-1], mouth)
    assert demo.command[:, 1].max() == 1.0  # the rotation's commands are recorded too


def test_a_drink_recording_is_leashed_and_a_short_one_names_its_missing_phases(app, tmp_path):
    assert app.start_recording(PILOT)
    run(app, [0.0, 0.0, 1.0], 200, release=True)  # 2 s of push: 20 cm for the target alone
    assert np.linalg.norm(app.snapshot().target - app.sim.tcp_pose()[0]) <= 0.03 + 1e-9
    path = tmp_path / "short.npz"
    assert app.stop_recording(PILOT, path)
    assert app.notice.startswith(f"saved demonstration 1 to {path} (phases not recorded: lift, "
                                 "carry, tilt, return);")
    pick = started("cup-edge")
    assert pick.start_recording(PILOT) and pick.snapshot().recording_phase == "approach"
    assert pick.trigger(PILOT)
    run(pick, np.zeros(3), 3)
    assert not pick.next_phase(PILOT) and pick.notice.startswith("lift is the last phase")
    assert not pick.stop_recording(PILOT, path)  # a pick demo is not appended to drinks
    assert "holds browser demos of drink (approach, lift, carry, tilt, return)" in pick.notice
    other = tmp_path / "pick.npz"
    assert pick.stop_recording(PILOT, other)  # kept, saved elsewhere
    loaded = DemoSet.load(other)
    assert loaded.state_names == ("approach", "lift") and loaded.site_names == ()


def test_the_panel_enables_the_recording_buttons_and_labels_the_mode(app):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        page = TeleopPage(server, app)
        page.close()
        client = SimpleNamespace(client_id=PILOT, gui=server.gui, scene=server.scene)
        panel = BrowserPanel(client, page)
        panel.show(app.snapshot())
        assert panel.grasp.label == "Grasp / next" and not panel.grasp.disabled
        assert panel.stick_mode.disabled and panel.next_phase.disabled
        assert app.start_recording(PILOT) and app.switch_mode(PILOT)
        app.step_once()
        panel.show(app.snapshot())
        assert not panel.stick_mode.disabled and not panel.next_phase.disabled
        assert panel.stick_mode.label == "Mode: rotation"
    finally:
        server.stop()

