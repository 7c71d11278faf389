"""The teleop session logic without a browser: pilots, corrections, bad input, files."""

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
from helpers import PILOT, WATCHER, follow_the_arrow, run, teleop_app
from scipy.spatial.transform import Rotation

from sct_sim.demos import DemoSet
from sct_sim.resources import OBJECT_ONLY_SCT, SHIPPED_DEMOS
from sct_sim.sct import SharedControlTemplate
from sct_sim.ui import DEFAULT_SCT, TeleopApp
from sct_sim.ui.page import KNOB_ANCHOR, KNOB_RADIUS, knob_command


@pytest.fixture()
def app():
    return teleop_app(PILOT, WATCHER)


def bend(app, n=350):
    """Correction mode, +z held: ŝ slides along the rising start while the mean bends up (each
    tick of a bend re-solves the KMP: where any correction will do, a short one)."""
    assert app.toggle_correction(PILOT)
    run(app, [0.0, 0.0, 1.0], n)
    app.set_command(PILOT, np.zeros(3))


def test_first_client_is_pilot_and_watchers_are_ignored(app):
    assert app.pilot == PILOT
    p0, t0 = app.runtime.target.copy(), app.sim.time
    assert not app.set_command(WATCHER, [1.0, 0.0, 0.0])
    assert not app.toggle_correction(WATCHER)
    assert not app.trigger(WATCHER)
    assert not app.reset(WATCHER)
    assert not app.hold(WATCHER, 0, +1.0)
    assert not app.hand_over(WATCHER)
    for _ in range(50):
        app.step_once()
    assert app.mode == "teleop" and app.runtime.state.name == "approach"
    np.testing.assert_array_equal(app.runtime.target, p0)  # u = 0 holds the target exactly
    assert app.sim.time > t0


def test_hand_over_and_pilot_disconnect(app):
    app.connect(11)
    assert app.hand_over(PILOT) and app.pilot == WATCHER
    assert not app.set_command(PILOT, [1.0, 0.0, 0.0])
    assert app.set_command(WATCHER, [1.0, 0.0, 0.0])
    app.disconnect(WATCHER)  # the next connected client takes over, the knob is released
    assert app.pilot == PILOT
    p0 = app.runtime.target.copy()
    app.step_once()
    np.testing.assert_array_equal(app.runtime.target, p0)
    app.disconnect(PILOT)
    assert app.pilot == 11
    assert not app.hand_over(11)  # nobody else to hand over to
    app.disconnect(11)
    assert app.pilot is None


def test_hold_moves_the_target_until_released(app):
    z0 = app.runtime.target[2]
    assert app.hold(PILOT, 2, +1.0)
    for _ in range(30):
        app.step_once()
    # 30 ticks · 0.1 m/s · 0.01 s = 3 cm of push; the path there rises at about 40°, so the
    # constraint turns part of it forward.
    assert app.runtime.target[2] - z0 > 0.01
    assert not app.release(WATCHER, 2)
    assert app.release(PILOT, 2)
    p1 = app.runtime.target.copy()
    for _ in range(10):
        app.step_once()
    np.testing.assert_array_equal(app.runtime.target, p1)
    assert app.hold(PILOT, 2, -1.0, lease_s=0.0)  # an expired lease (lost release) moves nothing
    app.step_once()
    np.testing.assert_array_equal(app.runtime.target, p1)


@pytest.mark.slow
def test_pilot_disconnect_mid_correction_discards_it(app):
    before = app.runtime.constraint.centers.copy()
    n_corr = len(app.runtime.state.corrections)
    bend(app)
    assert app.runtime.deformation_pct > 1.0
    assert not np.allclose(app.runtime.preview_constraint.centers, before)
    app.disconnect(PILOT)
    assert app.mode == "teleop" and app.pilot == WATCHER
    assert len(app.runtime.state.corrections) == n_corr
    fresh = SharedControlTemplate.load(DEFAULT_SCT).states[0]
    fresh.situate(app.runtime.state.situation)  # where the runtime entered it
    np.testing.assert_allclose(app.runtime.state.constraint.centers, fresh.constraint.centers)
    np.testing.assert_allclose(app.runtime.constraint.centers, before)


@pytest.mark.slow
def test_commit_then_undo(app):
    before = app.runtime.constraint.centers.copy()
    v0 = app.geometry_version
    bend(app)
    assert app.geometry_version > v0  # the page redraws the live cylinder
    assert app.toggle_correction(PILOT)  # leave: commit
    assert len(app.runtime.state.corrections) == 1
    bent = app.runtime.constraint.centers
    assert np.abs(bent - before).max() > 0.01
    assert bent[:, 2].max() > before[:, 2].max()  # pushed up
    assert app.undo(PILOT)
    np.testing.assert_allclose(app.runtime.constraint.centers, before)
    assert not app.undo(PILOT)


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [1.0, 2.0], "up", None])
def test_bad_joystick_input_never_stops_the_sim(app, bad):
    p0, t0 = app.runtime.target.copy(), app.sim.time
    assert app.set_command(PILOT, bad)
    app.hold(PILOT, 0, +1.0)  # a held button on top of garbage must not hide it
    assert app.step_once()
    assert app.notice.startswith("joystick input ignored")
    np.testing.assert_array_equal(app.runtime.target, p0)  # zeros were sent
    assert app.sim.time > t0
    app.step_once()  # the bad value was dropped: the next tick is clean
    run(app, [0.0, 0.0, 1.0], 5)
    assert app.runtime.target[2] > p0[2]


@pytest.mark.slow
def test_save_writes_a_loadable_sct(app, tmp_path):
    bend(app)
    app.toggle_correction(PILOT)
    path = tmp_path / "corrected.json"
    assert app.save(PILOT, str(path))
    back = SharedControlTemplate.load(path)
    assert len(back.states[0].corrections) == 1
    if back.states[0].frames:  # task-parameterised: compared where the runtime entered it
        back.states[0].situate(app.runtime.state.situation)
    np.testing.assert_allclose(back.states[0].constraint.centers,
                               app.runtime.state.constraint.centers, atol=1e-12)
    assert not app.save(WATCHER, str(tmp_path / "other.json"))
    assert not (tmp_path / "other.json").exists()


def test_save_errors_are_one_line_and_keep_the_old_file(app, tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert not app.save(PILOT, str(blocker / "sct.json"))  # parent is a file
    assert app.notice.startswith("could not save the SCT") and "\n" not in app.notice
    assert not app.save(PILOT, "  ")
    old = tmp_path / "old.json"
    app.sct.save(old)  # an SCT file may be replaced, so the write itself is what fails
    old_text = old.read_text()

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("sct_sim.fileio.os.fsync", disk_full)
    assert not app.save(PILOT, str(old))
    assert "No space left on device" in app.notice
    assert old.read_text() == old_text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "old.json"]


def test_recording_produces_a_valid_demo_set(app, tmp_path):
    path = tmp_path / "demos.npz"
    assert app.start_recording(PILOT) and app.mode == "recording"
    run(app, [1.0, 0.0, 0.5], 40)
    assert app.trigger(PILOT)
    run(app, [0.0, 0.0, 0.0], 50)
    run(app, [0.0, 0.0, 1.0], 30)
    assert app.stop_recording(PILOT, str(path)), app.notice
    assert app.mode == "teleop"
    demos = DemoSet.load(path)
    assert (demos.scene, demos.source, len(demos.demos)) == ("cup-edge", "browser", 1)
    d = demos.demos[0]
    assert len(d) == 1 + 40 + 50 + 30
    # Phase 0 up to the tick that closed the gripper, 1 from there on; gripper likewise.
    np.testing.assert_array_equal(d.phase, [0] * 41 + [1] * 80)
    np.testing.assert_array_equal(d.gripper, [0.0] * 41 + [1.0] * 80)
    np.testing.assert_allclose(d.command[1:41], np.tile([1.0, 0.0, 0.5], (40, 1)))
    # Free teleop: target += v_max·u·dt with no constraint, at the fixed approach orientation.
    v = app.sct.v_max * app.sim.control_dt
    np.testing.assert_allclose(d.target_pos[40] - d.target_pos[0], 40 * v * np.array([1, 0, 0.5]))
    # The orientation is the SCT approach's last one (stored x, y, z, w): compare as rotations
    # read by scipy in both conventions, not by re-ordering the numbers the way the code does.
    grasp = Rotation.from_quat(app.sct.states[0].orientations[-1])
    recorded = Rotation.from_quat(d.target_quat[1:], scalar_first=True)
    assert np.max((recorded * grasp.inv()).magnitude()) < 1e-9
    # A second recording is appended to the same browser file.
    app.start_recording(PILOT)
    run(app, [0.0, 1.0, 0.0], 10)
    assert app.stop_recording(PILOT, str(path))
    assert len(DemoSet.load(path).demos) == 2


def test_recording_never_overwrites_another_file(app, tmp_path):
    other = tmp_path / "notes.npz"
    other.write_bytes(b"not a demo file")
    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)
    assert not app.stop_recording(PILOT, str(other))
    assert other.read_bytes() == b"not a demo file"
    assert app.stop_recording(PILOT, str(tmp_path / "ok.npz"))  # the kept demo is retried
    assert len(DemoSet.load(tmp_path / "ok.npz").demos[0]) == 6


def test_a_recording_stops_taking_samples_at_its_limit_and_is_kept(tmp_path):
    app = TeleopApp(max_record_s=0.2)
    app.connect(PILOT)
    assert app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 10)
    assert app.notice.startswith("recording:")  # 11 samples of 20: not yet
    run(app, [1.0, 0.0, 0.0], 30)
    assert app.notice == "recording stopped at its 0.2 s limit: Stop & save demo keeps it"
    assert app.mode == "recording" and app.snapshot().recorded_samples == 20
    app.notice = "something else"
    run(app, [1.0, 0.0, 0.0], 5)
    assert app.notice == "something else"  # said once, not every tick
    assert app.stop_recording(PILOT, str(tmp_path / "d.npz")), app.notice
    demo = DemoSet.load(tmp_path / "d.npz").demos[0]
    assert len(demo) == 20 and demo.time[-1] - demo.time[0] == pytest.approx(0.19)


def test_playback_seek_restores_recorded_states_and_pauses(app):
    run(app, [0.0, 0.0, 1.0], 20)
    resume = app.sim.state()
    assert app.load_playback(PILOT, str(SHIPPED_DEMOS), 1)
    assert app.mode == "playback"
    demo = DemoSet.load(SHIPPED_DEMOS).demos[1]
    for k in (len(demo) // 2, 0, len(demo) - 1, 10**6):
        assert app.seek(PILOT, k)
        j = min(k, len(demo) - 1)
        np.testing.assert_allclose(app.sim.data.qpos, demo.qpos[j], atol=1e-12)
        np.testing.assert_allclose(app.sim.tcp_pose()[0], demo.tcp_pos[j], atol=1e-9)
    t = app.sim.time
    assert not app.step_once() and app.sim.time == t  # paused
    assert not app.seek(WATCHER, 0)
    assert app.seek(PILOT, 3) and app.play(PILOT)
    app.step_once()
    app.step_once()
    assert app.snapshot().playback_index == 5
    assert app.stop_playback(PILOT) and app.mode == "teleop"
    np.testing.assert_array_equal(app.sim.state(), resume)


def test_playback_errors_and_scenario_switch(app, tmp_path):
    assert not app.load_playback(PILOT, str(tmp_path / "missing.npz"))
    assert "no such demonstration file" in app.notice
    assert not app.load_playback(PILOT, str(SHIPPED_DEMOS), 99)
    assert app.set_scenario(PILOT, "thermos") and app.scenario == "thermos"
    assert app.load_playback(PILOT, str(SHIPPED_DEMOS), 0)  # recorded on cup-edge: reloaded
    assert app.scenario == "cup-edge"
    assert not app.set_scenario(PILOT, "moon")


def test_the_sim_thread_waits_when_ahead_catches_up_when_a_little_behind_restarts_when_far():
    from sct_sim.ui.app import MAX_LAG_S, pace

    dt = 0.01
    assert pace(0.0, 0.002, dt) == pytest.approx((0.01, 0.008))  # ahead: wait for the deadline
    # A 0.1 s stall (less than MAX_LAG_S): no waiting until the ticks are back on schedule.
    deadline, now, waits = 0.0, 0.1, []
    for _ in range(15):
        deadline, wait = pace(deadline, now, dt)
        waits.append(wait)
        now += 0.001 + wait  # a tick takes 1 ms of wall time
    assert waits[:9] == [0.0] * 9 and waits[-1] > 0.0
    assert deadline == pytest.approx(0.15)  # every tick kept its place in the schedule
    # Further behind than MAX_LAG_S: the schedule restarts now, no race to make up the past.
    assert pace(0.0, 2 * MAX_LAG_S, dt) == (2 * MAX_LAG_S, 0.0)


def test_sim_thread_runs_and_stops():
    app = TeleopApp()
    app.connect(PILOT)
    app.start()
    try:
        t = time.monotonic() + 30.0
        while app.sim.time < 0.05 and time.monotonic() < t:
            time.sleep(0.01)
        assert app.sim.time >= 0.05
    finally:
        app.stop()
    stopped = app.sim.time
    time.sleep(0.05)
    assert app.sim.time == stopped


def test_a_watchers_input_arrives_is_counted_and_changes_nothing(app):
    app.connect(WATCHER)
    refused = app.refused_inputs
    target = app.runtime.target.copy()
    assert not app.set_command(WATCHER, [0.0, 0.0, 1.0])
    assert not app.hold(WATCHER, 2, 1.0)
    assert not app.trigger(WATCHER)
    assert not app.toggle_correction(WATCHER)
    for _ in range(20):
        app.step_once()
    assert app.refused_inputs == refused + 4
    np.testing.assert_array_equal(app.runtime.target, target)
    assert app.mode == "teleop" and not app.holding
    assert app.hold(PILOT, 2, 1.0) and app.holding and app.refused_inputs == refused + 4


def test_status_markdown_says_mode_state_place_and_what_is_going_on(app):
    from sct_sim.ui.page import status_markdown
    from sct_sim.ui.status import NB_HYPHEN, NBSP

    snap = app.snapshot()
    text = status_markdown(snap)
    lines = text.replace(NBSP, " ").replace(NB_HYPHEN, "-").split("  \n")
    assert lines[0] == f"**mode** teleop · **state** approach · **scenario** {app.scenario}"
    assert "**ŝ** – · **deformation** 0.0 % · **modulation time** –" == lines[1]
    tcp = app.sim.tcp_pose()[0]
    assert lines[2] == (f"**sim time** {snap.sim_time:.1f} s · **TCP** "
                        f"({tcp[0]:+.3f}, {tcp[1]:+.3f}, {tcp[2]:+.3f}) m")
    # A value never wraps from its unit, nor a scenario's name at its hyphen.
    assert not re.search(r"\d [%sm]\b|cup-edge", text)
    assert f"cup{NB_HYPHEN}edge" in text and f"{snap.sim_time:.1f}{NBSP}s" in text
    assert app.toggle_correction(PILOT)
    app.step_once()
    lines = status_markdown(app.snapshot()).split("  \n")
    s_hat = app.runtime.correction.s_hat
    assert lines[0].startswith("**mode** correction")
    assert lines[1].startswith(f"**ŝ** {s_hat:.2f}"), lines[1]
    assert lines[-1] == f"_{app.notice}_"
    recording = replace(app.snapshot(), mode="recording", recorded_samples=12, notice="")
    assert status_markdown(recording).split("  \n")[-1] == "**recorded** 12 samples"


def test_knob_command_is_clipped_offset_over_radius():
    np.testing.assert_allclose(knob_command(KNOB_ANCHOR), 0.0)
    np.testing.assert_allclose(
        knob_command(KNOB_ANCHOR + [0.5 * KNOB_RADIUS, -2 * KNOB_RADIUS, 0.0]), [0.5, -1.0, 0.0]
    )
    assert np.isnan(knob_command([np.nan, 0.0, 0.0])[0])  # left for the sim thread to reject


@pytest.mark.slow
def test_cli_on_another_loopback_address_prints_the_url_without_token_or_warning():
    # 127.0.0.0/8 is loopback: only this machine reaches it (tests/test_gateway.py: the
    # network, its token and the warning without one).
    env = dict(os.environ, MUJOCO_GL="egl")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sct_sim.cli", "teleop", "--host", "127.0.0.2", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    try:
        line = ""
        deadline = time.monotonic() + 180  # a loaded machine starts viser slowly
        while "open http://" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
        assert "open http://127.0.0.2:" in line and "token" not in line
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert "warning" not in err
    assert proc.returncode == 0 and "stopped" in out


def test_cli_defaults_bind_loopback_and_reject_a_bad_scenario():
    from sct_sim.cli import build_parser, main

    args = build_parser(["teleop"]).parse_args(["teleop"])
    assert (args.host, args.port, args.scenario) == ("127.0.0.1", 8080, "cup-edge")
    assert args.sct is None  # the scenario's task's shipped SCT (test_ui_drink.py)
    assert main(["teleop", "--scenario", "moon"]) == 2


def test_a_busy_port_is_a_one_line_error_naming_it(capsys):
    from sct_sim.cli import main

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["teleop", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"port {port} on 127.0.0.1 is already in use" in err and "--port 0" in err


@pytest.mark.parametrize(
    ("host", "reason"),
    [
        ("127.0.0.999", "cannot listen on 127.0.0.999: "),  # does not resolve
        ("192.0.2.1", "cannot listen on 192.0.2.1:8080: "),  # TEST-NET-1: not this machine's
    ],
)
def test_an_address_that_cannot_be_bound_is_a_one_line_error(host, reason, capsys):
    from sct_sim.cli import main

    assert main(["teleop", "--host", host]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and reason in err
    assert "warning" not in err  # nothing was served, so nothing is exposed


def test_serve_refuses_a_port_taken_after_its_check(monkeypatch):
    from sct_sim.errors import InvalidInputError
    from sct_sim.ui import cli as teleop_cli

    # The port is taken between the check and the gateway's bind: an error, never another
    # port than the one the user asked for.
    monkeypatch.setattr(teleop_cli, "check_address", lambda host, port: None)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(InvalidInputError, match=f"port {port} on 127.0.0.1 was taken"):
            teleop_cli.serve(port=port)


def test_unknown_sct_file_is_a_one_line_error(tmp_path, capsys):
    from sct_sim.cli import main

    assert main(["teleop", "--sct", str(tmp_path / "none.json"), "--port", "0"]) == 2
    assert "no such SCT file" in capsys.readouterr().err


def test_a_grasp_pressed_around_playback_never_fires_after_it(app):
    assert app.trigger(PILOT)  # pending for the next tick, but playback starts first
    assert app.load_playback(PILOT, str(SHIPPED_DEMOS), 0)
    assert not app.trigger(PILOT) and app.notice == "not possible in playback mode"
    assert app.stop_playback(PILOT)
    for _ in range(3):
        app.step_once()
    assert app.runtime.state.name == "approach" and app.runtime.events == []


def test_sim_unstable_while_recording_drops_the_recording(app, tmp_path, monkeypatch):
    from sct_sim.sim import SimUnstable

    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)

    def blow_up(*args, **kwargs):
        raise SimUnstable("physics diverged (test)")

    monkeypatch.setattr(app.sim, "step", blow_up)
    assert app.step_once()
    assert app.notice == "physics diverged (test); the scene was reset; the recording was dropped"
    snap = app.snapshot()
    assert (snap.mode, snap.recorded_samples, snap.state) == ("teleop", 0, "approach")
    monkeypatch.undo()
    run(app, [0.0, 0.0, 1.0], 3)  # the SCT drives again: no exception every tick
    assert app.notice.endswith("the recording was dropped")
    assert not app.stop_recording(PILOT, str(tmp_path / "d.npz"))
    assert app.notice == "no recorded demonstration to save"
    assert not (tmp_path / "d.npz").exists()


def test_scenario_switch_is_refused_while_recording(app):
    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)
    assert not app.set_scenario(PILOT, "thermos")
    assert app.notice == "not possible in recording mode"
    assert (app.scenario, app.mode, app.snapshot().recorded_samples) == ("cup-edge", "recording", 6)


def test_an_unsaved_demo_survives_a_reload_and_keeps_its_scene(app, tmp_path):
    other = tmp_path / "notes.npz"
    other.write_bytes(b"not a demo file")
    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)
    assert not app.stop_recording(PILOT, str(other))  # kept unsaved
    assert app.set_scenario(PILOT, "thermos")
    assert app.load_playback(PILOT, str(SHIPPED_DEMOS), 0)  # a reload to cup-edge
    assert app.stop_playback(PILOT) and app.set_scenario(PILOT, "thermos")
    assert app.stop_recording(PILOT, str(tmp_path / "ok.npz")), app.notice
    saved = DemoSet.load(tmp_path / "ok.npz")
    assert saved.scene == "cup-edge" and len(saved.demos[0]) == 6


@pytest.mark.slow
def test_a_scenario_switch_says_it_discarded_the_open_correction(app):
    bend(app, 60)  # any correction will do: a short one
    assert app.set_scenario(PILOT, "thermos")
    assert app.notice == "loaded scenario thermos; the open correction was discarded"
    assert app.mode == "teleop" and app.sct.states[0].corrections == []
    assert app.set_scenario(PILOT, "cup-edge") and app.notice == "loaded scenario cup-edge"


@pytest.mark.slow
def test_save_sct_never_replaces_a_file_that_is_not_an_sct(app, tmp_path):
    notes = tmp_path / "notes.json"
    notes.write_text('{"my": "notes"}')
    assert not app.save(PILOT, str(notes))
    assert app.notice == f"{notes} is not an SCT file; not overwritten"
    assert notes.read_text() == '{"my": "notes"}'
    assert not app.save(PILOT, str(tmp_path))  # a directory is no SCT either
    bend(app, 60)  # any correction will do: a short one
    app.toggle_correction(PILOT)
    sct = tmp_path / "sct.json"
    SharedControlTemplate.load(DEFAULT_SCT).save(sct)
    assert app.save(PILOT, str(sct))  # an SCT is replaced: the corrected one is written
    assert len(SharedControlTemplate.load(sct).states[0].corrections) == 1


@pytest.mark.parametrize("bad", ["~no_such_user_sct_sim/x.npz", "a\0b.npz"])
def test_unusable_paths_are_one_line_notices(app, tmp_path, monkeypatch, bad):
    monkeypatch.chdir(tmp_path)
    assert not app.save(PILOT, bad)
    assert app.notice.startswith("could not save the SCT to ") and "\n" not in app.notice
    assert not app.load_playback(PILOT, bad)
    assert app.notice.startswith("could not load the demonstrations")
    assert "\n" not in app.notice and app.mode == "teleop"
    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)
    assert not app.stop_recording(PILOT, bad)
    assert app.notice.startswith("could not save the demonstration to ")
    assert "\n" not in app.notice
    assert app.notice.endswith("the demonstration is kept: give another path and save again")
    assert app.stop_recording(PILOT, "ok.npz")  # the demo was kept for a retry
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.npz"]


@pytest.mark.slow
def test_undo_shows_the_modulation_time_of_the_correction_before(app):
    bend(app)
    assert app.toggle_correction(PILOT)
    first = app.snapshot().modulation_time_s
    assert app.toggle_correction(PILOT)
    run(app, [0.0, 0.0, 0.0], 100)  # idle time in correction mode is not modulation time
    run(app, [0.0, 0.0, 1.0], 450)
    assert app.toggle_correction(PILOT)
    assert len(app.sct.states[0].corrections) == 2
    assert app.snapshot().modulation_time_s == pytest.approx(first + 1.0)
    assert app.set_scenario(PILOT, "cup-edge")  # a reload keeps the SCT and its records
    assert app.snapshot().modulation_time_s == pytest.approx(first + 1.0)
    assert app.undo(PILOT)
    assert app.snapshot().modulation_time_s == pytest.approx(first)
    assert app.undo(PILOT)
    assert app.snapshot().modulation_time_s is None


@pytest.mark.slow
def test_undo_in_correction_mode_discards_only_the_open_bend(app):
    bend(app)
    assert app.toggle_correction(PILOT)
    committed = app.runtime.constraint.centers.copy()
    bend(app)
    assert np.abs(app.runtime.preview_constraint.centers - committed).max() > 0.01
    v = app.geometry_version
    assert app.undo(PILOT) and app.notice == "the open bend was discarded"
    assert app.mode == "correction" and app.geometry_version > v
    np.testing.assert_allclose(app.runtime.preview_constraint.centers, committed)
    assert not app.undo(PILOT) and app.notice == "nothing bent yet"
    assert app.toggle_correction(PILOT) and app.notice == "correction left without changes"
    assert len(app.sct.states[0].corrections) == 1


@pytest.mark.slow
def test_a_watcher_changes_nothing(app, tmp_path):
    bend(app, 60)  # any correction will do: a short one
    app.toggle_correction(PILOT)
    centers = app.runtime.constraint.centers.copy()
    assert not app.undo(WATCHER)
    assert not app.set_scenario(WATCHER, "thermos")
    assert not app.start_recording(WATCHER)
    assert not app.load_playback(WATCHER, str(SHIPPED_DEMOS), 0)
    assert (app.mode, app.scenario, len(app.sct.states[0].corrections)) == ("teleop", "cup-edge", 1)
    np.testing.assert_array_equal(app.runtime.constraint.centers, centers)
    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)
    assert not app.stop_recording(WATCHER, str(tmp_path / "w.npz"))
    assert app.mode == "recording" and not (tmp_path / "w.npz").exists()
    assert app.stop_recording(PILOT, str(tmp_path / "p.npz"))
    assert app.load_playback(PILOT, str(SHIPPED_DEMOS), 0)
    assert not app.play(WATCHER) and not app.snapshot().playing
    assert not app.stop_playback(WATCHER) and app.mode == "playback"
    assert app.snapshot().playback_index == 0


def test_file_io_runs_without_holding_the_lock(app, tmp_path, monkeypatch):
    """The sim thread must be able to tick while a save or a load waits for the disk."""
    import sct_sim.fileio

    seen = []

    def lock_is_free():
        def other_thread():  # as the sim thread would: take the lock, tick, let go
            got = app.lock.acquire(timeout=2.0)
            if got:
                app.lock.release()
            seen.append(got)

        t = threading.Thread(target=other_thread)
        t.start()
        t.join()

    real_fsync, real_load = sct_sim.fileio.os.fsync, DemoSet.load

    def slow_fsync(fd):
        lock_is_free()
        real_fsync(fd)

    def slow_load(path):
        lock_is_free()
        return real_load(path)

    monkeypatch.setattr("sct_sim.fileio.os.fsync", slow_fsync)
    assert app.save(PILOT, str(tmp_path / "sct.json"))
    app.start_recording(PILOT)
    run(app, [1.0, 0.0, 0.0], 5)
    assert app.stop_recording(PILOT, str(tmp_path / "d.npz"))
    monkeypatch.setattr(DemoSet, "load", staticmethod(slow_load))
    assert app.load_playback(PILOT, str(SHIPPED_DEMOS), 0)
    assert seen and all(seen), seen


def follow_the_constraint(app, until):
    return follow_the_arrow(app, PILOT, until, app.step_once)


def test_the_page_guides_to_the_grasp_and_reports_the_pick_with_its_time(app):
    snap = app.snapshot()
    assert snap.hint == "approach: push along the green arrow to the grasp pose"
    assert snap.outcome is None
    assert snap.travel_direction is not None and snap.travel_direction[2] > 0.5  # rise first
    snap = follow_the_constraint(app, lambda s: s.hint == "at the grasp pose: press Grasp")
    assert snap.travel_direction is None
    assert app.trigger(PILOT)
    follow_the_constraint(app, lambda s: s.state == "lift" and s.travel_direction is not None)
    snap = follow_the_constraint(app, lambda s: s.outcome is not None)
    assert app.notice != snap.outcome  # the result line says it (test_ui_app_newcomer.py)
    t = app.outcome.time  # timed from the first command, at the first tick (sim time 0)
    assert snap.outcome == f"picked: the object is lifted and held, {t:.1f} s after the " \
        "first move"
    assert app.sim.lift_height() >= 0.10 and app.sim.grasped()
    assert "gripper closed on nothing" not in app.notice
    app.reset(PILOT)
    assert app.snapshot().outcome is None  # a new attempt is judged afresh


def test_a_grasp_on_nothing_is_reported_once_the_gripper_has_closed(app):
    assert app.trigger(PILOT)  # at rest, far from the cup
    app.step_once()
    assert app.runtime.state.name == "lift" and "nothing" not in app.notice
    for _ in range(int(app.runtime.close_time / app.sim.control_dt) + 1):
        app.step_once()
    assert app.notice.startswith("the gripper closed on nothing")


def test_the_trials_judge_names_a_finger_on_the_table():
    # The paper's object-only SCT, unadapted, leads the fingers into the table here.
    app = TeleopApp("cup-center", OBJECT_ONLY_SCT)
    app.connect(PILOT)
    at_end = "at the grasp pose: press Grasp"  # (the entry stage's hint comes first)
    snap = follow_the_constraint(app, lambda s: s.outcome is not None or s.hint == at_end)
    assert snap.outcome is not None and snap.outcome.startswith("a finger touched the table")


def test_browsers_have_names_in_order_of_arrival_never_reused(app):
    assert (app.name(PILOT), app.name(WATCHER)) == ("browser 1", "browser 2")
    assert app.hand_over(PILOT) and app.notice == "control handed over to browser 2"
    app.disconnect(PILOT)
    app.connect(PILOT)  # the same tab reconnecting is a new arrival
    assert app.name(PILOT) == "browser 3" and app.snapshot().names == {
        WATCHER: "browser 2", PILOT: "browser 3"}
