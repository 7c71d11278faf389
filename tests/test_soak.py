"""Smoke test of scripts/soak.py: every event once in a meaningful order, then a short run."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

#: The soak drives the whole teleop session for seconds of simulated time: the slow tier.
pytestmark = pytest.mark.slow

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "soak.py"
sys.path.insert(0, str(SCRIPT.parent))  # as running the script does: its checks' module
spec = importlib.util.spec_from_file_location("soak", SCRIPT)
soak = importlib.util.module_from_spec(spec)
sys.modules["soak"] = soak  # dataclasses look their module up there
spec.loader.exec_module(soak)
from soak_checks import Result, check_app  # noqa: E402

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
    res = Result()
    s = soak.HeadlessSoak(3, tmp_path, res)
    for name in SEQUENCE:
        s.event(name)
        check_app(s.app, name, res)
        for _ in range(40):
            s.app.step_once()
        check_app(s.app, f"ticks after {name}", res)
    assert res.crashes == [] and res.violations == []
    assert res.files_checked == 2  # the SCT and the demonstration were saved and read back
    assert len(s.app.runtime.state.corrections) + len(s.app.sct.states[1].corrections) <= 1


def test_the_checks_catch_a_target_outside_the_constraint_and_a_nan(tmp_path):
    res = Result()
    s = soak.HeadlessSoak(0, tmp_path, res)
    s.app.runtime.target = s.app.runtime.target + np.array([0.0, 0.0, 0.5])
    check_app(s.app, "moved out", res)
    assert any("outside the constraint" in v for v in res.violations)
    s.app.runtime.target[0] = np.nan
    check_app(s.app, "nan", res)
    assert any("runtime target is not finite" in v for v in res.violations)


def test_a_short_soak_run_passes(tmp_path):
    res = Result()
    s = soak.HeadlessSoak(1, tmp_path, res)
    s.run(5.0)  # five simulated seconds
    assert sum(res.events.values()) >= 2
    assert res.crashes == [] and res.violations == []
    assert len(res.rss) == sum(res.events.values())


def test_demos_go_to_their_scene_s_file_across_scenario_switches(tmp_path):
    """A demo file holds one scene's demos (the page refuses to append another's): after a
    switch the soak records into the new scenario's file, and checks each save."""
    from sct_sim.demos import DemoSet

    res = Result()
    s = soak.HeadlessSoak(2, tmp_path, res)
    for scenario in ("cup-edge", "drink", "cup-edge"):
        if s.app.scenario != scenario:
            assert s.app.set_scenario(s.pilot, scenario), s.app.notice
        s.event("record")
        assert s.app.mode == "recording"
        s.app.set_command(s.pilot, [0.5, 0.0, 0.0])
        s.tick(50)
        s.event("stop_record")
    assert res.violations == []
    files = sorted(tmp_path.glob("demos_*.npz"))
    assert [f.name for f in files] == ["demos_cup-edge_0.npz", "demos_drink_0.npz"]
    assert [(DemoSet.load(f).scene, len(DemoSet.load(f).demos)) for f in files] == [
        ("cup-edge", 2), ("drink", 1)]
    assert res.files_checked == 3


def test_a_save_that_fails_is_a_violation(tmp_path):
    res = Result()
    s = soak.HeadlessSoak(2, tmp_path, res)
    (tmp_path / "sct.json").mkdir()  # the SCT's file cannot be written
    s.save_sct(s.pilot)
    assert any("the SCT was not saved" in v for v in res.violations)
