"""The page's calibration step (sct_sim/ui/calibration.py, #27 item 2) without a browser: a local
device swept to its limits and let go gives a saved profile whose numbers are the sweep's, the
arm holds still meanwhile, and a run that cannot be measured is refused with a notice."""

import json

import numpy as np
import pytest
from helpers import DT, PILOT, Clock, tick

from sct_sim.devices import Button, DeviceInput, Profile, ReplayDevice, load_profile
from sct_sim.ui import TeleopApp
from sct_sim.ui.calibration import MAX_DEAD_ZONE, REST_S

REST = np.array([0.04, -0.03, 0.0])


def sweep(rest_jitter=0.01, still=True):
    """x out to −0.8 and +0.9, y to −0.7 and +0.6, z not moved (2 s); then let go: the rest
    reading, +``rest_jitter`` on x every other tick, for 3 s (or, not ``still``, y swinging)."""
    out = np.linspace(0, 1, 50)
    x = np.concatenate([-0.8 * out, -0.8 * out[::-1], 0.9 * out, 0.9 * out[::-1]])
    y = np.concatenate([0.6 * out, 0.6 * out[::-1], -0.7 * out, -0.7 * out[::-1]])
    moves = np.stack([x, y, np.zeros_like(x)], axis=1) + REST
    rest = np.tile(REST, (300, 1))
    rest[::2, 0] += rest_jitter
    if not still:
        rest[:, 1] = 0.5 * np.sin(np.arange(300) / 5)
    return np.concatenate([moves, rest])


def calibrating_app(commands, buttons=None):
    clock = Clock()
    device = ReplayDevice(np.arange(len(commands)) * DT, commands, buttons, name="replay",
                          clock=clock)
    app = TeleopApp("cup-edge", device=DeviceInput(device, Profile(dead_zone=0.0), clock))
    app.connect(PILOT)
    return app, clock


def test_a_swept_device_gives_a_saved_profile_of_the_sweeps_numbers(tmp_path):
    readings = sweep()
    grasp = [frozenset({Button.GRASP}) if 230 <= k < 240 else frozenset()
             for k in range(len(readings))]
    app, clock = calibrating_app(readings, grasp)
    tick(app, clock)  # the device's stream starts
    target, state = app.runtime.target.copy(), app.runtime.state.name
    assert app.start_calibration(PILOT), app.notice
    assert app.snapshot().calibrating and "move the stick" in app.notice
    tick(app, clock, 400)  # the sweep, a grasp press and 1 s let go
    np.testing.assert_array_equal(app.runtime.target, target)  # the arm held still
    assert app.runtime.state.name == state  # the press did not grasp
    path = tmp_path / "me.json"
    assert app.finish_calibration(PILOT, path), app.notice
    assert not app.calibrating
    assert str(path.absolute()) in app.notice and "dead zone" in app.notice
    saved = load_profile(path)
    assert saved == app.device.profile  # in use now
    # Independently: the extremes and the median at rest per moved axis; z keeps its default.
    np.testing.assert_allclose(saved.low[:2], [REST[0] - 0.8, REST[1] - 0.7], atol=1e-12)
    np.testing.assert_allclose(saved.high[:2], [REST[0] + 0.9, REST[1] + 0.6],
                               atol=1e-12)
    assert saved.centre[1] == pytest.approx(REST[1])
    assert REST[0] <= saved.centre[0] <= REST[0] + 0.01
    assert (saved.low[2], saved.centre[2], saved.high[2]) == (-1.0, 0.0, 1.0)
    # The dead zone: 1.5 × the largest calibrated deflection at rest (x's jitter).
    c, hi, lo = saved.centre[0], saved.high[0], saved.low[0]
    noise = max((REST[0] + 0.01 - c) / (hi - c), (c - REST[0]) / (c - lo))
    assert saved.dead_zone == pytest.approx(1.5 * noise)
    assert json.loads(path.read_text())["format"] == "sct_sim.profile"
    # The profile steers the device from now on: the rest reading gives no command.
    tick(app, clock, 20)
    np.testing.assert_array_equal(app.runtime.target, target)


def test_a_stick_still_moving_at_the_end_is_refused_and_nothing_is_written(tmp_path):
    app, clock = calibrating_app(sweep(still=False))
    tick(app, clock)
    before = app.device.profile
    assert app.start_calibration(PILOT)
    tick(app, clock, 300)  # ends while y still swings
    path = tmp_path / "me.json"
    assert not app.finish_calibration(PILOT, path)
    assert f"still moved in the last {REST_S:g} s" in app.notice
    assert not path.exists() and app.device.profile is before and not app.calibrating
    assert MAX_DEAD_ZONE < 0.95


def test_no_source_no_run_and_a_watcher_are_refused(tmp_path):
    app = TeleopApp("cup-edge")
    app.connect(PILOT)
    assert not app.start_calibration(PILOT)  # no page script paired, no --device
    assert "input script" in app.notice
    assert not app.finish_calibration(PILOT, tmp_path / "p.json")
    assert "no calibration is running" in app.notice
    app.connect(PILOT + 1)
    assert not app.start_calibration(PILOT + 1)  # a watcher
    assert not (tmp_path / "p.json").exists()


def test_a_file_that_is_not_a_profile_is_not_replaced(tmp_path):
    app, clock = calibrating_app(sweep())
    tick(app, clock)
    assert app.start_calibration(PILOT)
    tick(app, clock, 400)
    other = tmp_path / "notes.json"
    other.write_text('{"mine": 1}')
    assert not app.finish_calibration(PILOT, other)
    assert "could not save the profile" in app.notice and str(other) in app.notice
    assert other.read_text() == '{"mine": 1}'


def test_a_hand_over_or_the_pilot_leaving_discards_the_run(tmp_path):
    app, clock = calibrating_app(sweep())
    tick(app, clock)
    app.connect(PILOT + 1)
    assert app.start_calibration(PILOT)
    tick(app, clock, 100)
    assert app.hand_over(PILOT) and not app.calibrating
    assert "calibration was discarded" in app.notice
    assert app.start_calibration(PILOT + 1)
    app.disconnect(PILOT + 1)
    assert not app.calibrating and "left during a calibration" in app.notice

