"""Smoke test of scripts/soak.py: every event once in a meaningful order, then a short run."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

#: The soak drives the whole teleop session for seconds of simulated time: the slow tier.
pytestmark = pytest.mark.slow

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "soak.py"
spec = importlib.util.spec_from_file_location("soak", SCRIPT)
soak = importlib.util.module_from_spec(spec)
sys.modules["soak"] = soak  # dataclasses look their module up there
spec.loader.exec_module(soak)

#: Each event with the ones it needs before it (record before stop_record before playback...).
SEQUENCE = [
    "joystick", "nan_burst", "hold", "release_hold", "release_knob", "watcher_input",
    "enter_correction", "push", "push", "commit", "enter_correction", "push", "discard",
    "save", "undo", "record", "joystick", "grasp", "stop_record", "playback", "play", "seek",
    "stop_playback", "connect", "hand_over", "enter_correction", "push", "disconnect",
    "scenario", "reset", "grasp",
]


def test_every_event_keeps_the_invariants(tmp_path):
    assert set(SEQUENCE) == set(soak.WEIGHTS)
    res = soak.Result()
    s = soak.HeadlessSoak(3, tmp_path, res)
    for name in SEQUENCE:
        s.event(name)
        soak.check_app(s.app, name, res)
        for _ in range(40):
            s.app.step_once()
        soak.check_app(s.app, f"ticks after {name}", res)
    assert res.crashes == [] and res.violations == []
    assert res.files_checked == 2  # the SCT and the demonstration were saved and read back
    assert len(s.app.runtime.state.corrections) + len(s.app.sct.states[1].corrections) <= 1


def test_the_checks_catch_a_target_outside_the_constraint_and_a_nan(tmp_path):
    res = soak.Result()
    s = soak.HeadlessSoak(0, tmp_path, res)
    s.app.runtime.target = s.app.runtime.target + np.array([0.0, 0.0, 0.5])
    soak.check_app(s.app, "moved out", res)
    assert any("outside the constraint" in v for v in res.violations)
    s.app.runtime.target[0] = np.nan
    soak.check_app(s.app, "nan", res)
    assert any("runtime target is not finite" in v for v in res.violations)


def test_a_short_soak_run_passes(tmp_path):
    res = soak.Result()
    s = soak.HeadlessSoak(1, tmp_path, res)
    s.run(5.0)  # five simulated seconds
    assert sum(res.events.values()) >= 2
    assert res.crashes == [] and res.violations == []
    assert len(res.rss) == sum(res.events.values())
