"""A device on the session's machine steers the teleop session (docs/design.md §8, §11), and
the page's hold buttons stop on release whatever order the messages arrive in (#27)."""

import sys

import numpy as np
import pytest
from helpers import DT, PILOT, Clock, tick

from sct_sim.devices import Button, DeviceInput, Profile, ReplayDevice
from sct_sim.errors import DeviceError
from sct_sim.ui import TeleopApp
from sct_sim.ui.status import status_markdown


def steered(commands, buttons=None, device_cls=ReplayDevice, scenario="cup-edge"):
    """A session whose local device plays ``commands`` one per control tick."""
    clock = Clock()
    n = len(commands)
    device = device_cls(np.arange(n) * DT, commands, buttons, name="replay", clock=clock)
    app = TeleopApp(scenario, device=DeviceInput(device, Profile(dead_zone=0.0), clock))
    return app, clock


def test_a_device_steers_only_while_a_browser_pilot_is_connected_and_alone():
    up = np.tile([0.0, 0.0, 1.0], (400, 1))
    app, clock = steered(up)
    p0 = app.runtime.target.copy()
    tick(app, clock, 50)  # nobody sees the arm: it does not move
    np.testing.assert_array_equal(app.runtime.target, p0)
    assert "once a browser pilot is connected" in app.snapshot().input_line
    app.connect(PILOT)
    z0 = app.runtime.target[2]
    tick(app, clock, 50)
    assert app.runtime.target[2] - z0 > 0.01  # 50 ticks up at 0.1 m/s: 5 cm of push
    line = app.snapshot().input_line
    assert line.startswith("replay, profile") and "do not steer" in line
    # The page's knob and buttons are not a second source: they change nothing.
    assert app.set_command(PILOT, [0.0, 0.0, -1.0]) and app.hold(PILOT, 0, +1.0)
    before = app.runtime.target.copy()
    tick(app, clock)
    assert app.runtime.target[2] > before[2]  # still the device's +z only
    app.disconnect(PILOT)  # the pilot left: the device no longer steers
    p1 = app.runtime.target.copy()
    tick(app, clock, 30)
    np.testing.assert_array_equal(app.runtime.target, p1)


def test_a_held_button_fires_once_and_each_new_press_again():
    n = 200
    buttons = [frozenset()] * n
    for i in list(range(20, 40)) + list(range(120, 140)):  # two presses, each held 0.2 s
        buttons[i] = frozenset({Button.CORRECT})
    app, clock = steered(np.zeros((n, 3)), buttons)
    app.connect(PILOT)
    tick(app, clock, 60)
    assert app.mode == "correction"  # entered once (twice would have left it again)
    tick(app, clock, 100)
    assert app.mode == "teleop" and "correction left" in app.notice


def test_grasp_mode_and_next_phase_presses_drive_a_drink_recording():
    n = 300
    buttons = [frozenset()] * n
    for i in range(10, 20):
        buttons[i] = frozenset({Button.MODE})
    for i in range(40, 60):
        buttons[i] = frozenset({Button.GRASP})
    for i in range(100, 110):
        buttons[i] = frozenset({Button.NEXT_PHASE})
    app, clock = steered(np.zeros((n, 3)), buttons, scenario="drink")
    app.connect(PILOT)
    assert app.start_recording(PILOT)
    tick(app, clock, 30)
    assert app._direct.mode == "rotation"  # one switch
    tick(app, clock, 60)
    assert app._direct.closed  # one toggle: the approach ended with the grasp
    tick(app, clock, 30)
    assert app.snapshot().recording_phase == "carry"  # lift, then one next phase


def test_outside_recording_the_mode_button_says_why_and_nothing_moves():
    buttons = [frozenset()] * 50
    buttons[5] = frozenset({Button.MODE})
    app, clock = steered(np.zeros((50, 3)), buttons)
    app.connect(PILOT)
    tick(app, clock, 10)
    assert "works while recording" in app.notice


class Unplugged(ReplayDevice):
    """A replay that is unplugged after 60 reads."""

    reads = 0

    def read(self):
        self.reads += 1
        if self.reads > 60:
            raise DeviceError(f"{self.name}: unplugged")
        return super().read()


def test_a_device_unplugged_mid_stroke_gives_zero_and_a_notice_and_the_session_goes_on():
    app, clock = steered(np.tile([1.0, 0.0, 1.0], (400, 1)), device_cls=Unplugged)
    app.connect(PILOT)
    p0 = app.runtime.target.copy()
    tick(app, clock, 60)
    p1 = app.runtime.target.copy()
    assert np.linalg.norm(p1 - p0) > 0.01  # mid-stroke
    tick(app, clock, 40)
    np.testing.assert_array_equal(app.runtime.target, p1)  # zero from the first lost tick
    assert "unplugged" in app.notice and "\n" not in app.notice
    assert "lost" in app.snapshot().input_line
    assert "**input:** replay lost" in status_markdown(app.snapshot())
    t = app.sim.time
    assert app.step_once() and app.sim.time > t  # the session goes on
    assert app.toggle_correction(PILOT)  # the page's buttons still work


def test_a_stalled_device_stops_the_arm_and_the_input_line_says_so():
    times = np.r_[np.arange(50) * DT, 2.0 + np.arange(50) * DT]  # a 1.5 s gap
    clock = Clock()
    device = ReplayDevice(times, np.tile([0.0, 0.0, 1.0], (100, 1)), name="pad", clock=clock)
    app = TeleopApp(device=DeviceInput(device, Profile(dead_zone=0.0), clock))
    app.connect(PILOT)
    tick(app, clock, 110)  # 0.5 s into the gap the command is zero
    p1 = app.runtime.target.copy()
    tick(app, clock, 50)
    np.testing.assert_array_equal(app.runtime.target, p1)
    assert "no input for over 0.5 s" in app.snapshot().input_line


# ---------------------------------------------------------------------- the page's holds
@pytest.fixture()
def app():
    a = TeleopApp()
    a.connect(PILOT)
    return a


def steps(app, n):
    for _ in range(n):
        app.step_once()


def test_a_release_ends_its_press_whatever_order_the_messages_arrive_in(app):
    z = app.runtime.target.copy()
    assert app.release(PILOT, 2, press=1)  # the release overtook its hold
    assert not app.hold(PILOT, 2, +1.0, press=1)  # the late hold is void
    steps(app, 5)
    np.testing.assert_array_equal(app.runtime.target, z)
    assert app.hold(PILOT, 2, +1.0, press=2)  # the next press moves
    steps(app, 20)
    assert app.runtime.target[2] > z[2] + 0.005
    assert app.hold(PILOT, 2, +1.0, press=3)  # the next press held before press 2's release
    assert app.release(PILOT, 2, press=2)  # arrives: press 3 goes on
    p = app.runtime.target.copy()
    steps(app, 5)
    assert app.runtime.target[2] > p[2]
    assert app.release(PILOT, 2, press=3)
    app.step_once()  # the tick the release reaches
    p = app.runtime.target.copy()
    steps(app, 20)
    np.testing.assert_array_equal(app.runtime.target, p)  # stopped on the next tick
    assert not app.hold(PILOT, 2, +1.0, press=3)  # its stragglers are void too
    steps(app, 5)
    np.testing.assert_array_equal(app.runtime.target, p)
    assert not app.holding


@pytest.mark.slow
def test_in_correction_mode_the_bend_stops_growing_on_release(app):
    assert app.toggle_correction(PILOT)
    axis = 2  # up: the red sphere slides along the rising start while the mean bends up
    assert app.hold(PILOT, axis, +1.0, lease_s=60.0, press=1)  # (a lease a slow machine keeps)
    steps(app, 300)
    grown = app.runtime.deformation_pct
    assert abs(grown) > 0.5
    assert app.release(PILOT, axis, press=1)
    app.hold(PILOT, axis, +1.0, press=1)  # a hold of the released press, arriving late
    app.step_once()
    after = app.runtime.deformation_pct
    steps(app, 100)
    assert app.runtime.deformation_pct == after
    assert after == pytest.approx(grown, abs=0.05)


# ---------------------------------------------------------------------- the flags
@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--device", "gamepad"], "gamepad"),
        (["--device", "spacemouse"], "SpaceMouse"),
        (["--profile", "nope"], "nope: no such input profile"),
        (["--device", "pedal"], "invalid choice: 'pedal'"),
    ],
)
def test_device_and_profile_errors_are_one_line_before_the_server(argv, says, capsys,
                                                                  monkeypatch):
    from sct_sim.cli import main
    from sct_sim.ui import cli as teleop_cli

    def no_server(*a, **k):
        raise AssertionError("the server must not start")

    monkeypatch.setattr(teleop_cli, "check_address", no_server)
    monkeypatch.setitem(sys.modules, "hid", None)  # the devices extra missing, or no device
    monkeypatch.setitem(sys.modules, "evdev", None)
    try:
        code = main(["teleop", "--port", "0", *argv])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err


def test_a_malformed_profile_file_names_its_entry(tmp_path, capsys):
    from sct_sim.cli import main

    bad = tmp_path / "me.json"
    bad.write_text('{"dead_zone": 2}')
    assert main(["teleop", "--port", "0", "--profile", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "dead_zone" in err and "me.json" in err


def test_a_browser_profile_shapes_the_page_command():
    from sct_sim.devices import PRESETS

    plain, shaped = TeleopApp(), TeleopApp(profile=PRESETS["low-bandwidth"])
    for a in (plain, shaped):
        a.connect(PILOT)
        a.set_command(PILOT, [0.0, 0.0, 0.3])
    z0 = plain.runtime.target[2]
    steps(plain, 30)
    steps(shaped, 30)
    moved = plain.runtime.target[2] - z0, shaped.runtime.target[2] - z0
    assert "profile low-bandwidth" in shaped.snapshot().input_line
    assert shaped.snapshot().input_line.startswith("the page's knob")
    # 0.3 is under the low-bandwidth preset's quantisation threshold: it counts as none.
    assert moved[0] > 0.002 and moved[1] == 0.0


def test_the_knob_label_says_which_input_steers():
    from sct_sim.ui.page import knob_label

    app, _ = steered(np.zeros((10, 3)))
    assert knob_label(app) == "joystick off: replay steers"
    assert knob_label(TeleopApp()) == "joystick: drag the knob"
