"""The session's seam end to end (docs/design.md §11): a recorded stream played through
ReplayDevice and DeviceInput, one call per control tick, drives the SCT runtime exactly as the
person who made the recording did."""

import json

import numpy as np
import pytest

from sct_sim.devices import Button, DeviceInput, Profile, ReplayDevice
from sct_sim.resources import DEFAULT_SCT
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sim import load_scenario
from sct_sim.users import Pilot, observe

START = 100.0


def session(seed):
    sim = load_scenario("cup-edge")
    sim.reset(seed=seed)
    return sim, Runtime(sim, SharedControlTemplate.load(DEFAULT_SCT))


@pytest.mark.slow
def test_a_replayed_pick_drives_the_runtime_as_the_person_did(tmp_path):
    sim, rt = session(4)
    pilot = Pilot.from_preset("novice", sim.scenario.grasp_height)
    pilot.reset([4, 1])
    samples = []
    # The approach, the grasp, and a second of the lift.
    while sim.time < 12.0 and not (rt.events and sim.time > rt.events[0][0] + 1.0):
        u, press = pilot(observe(sim, rt.at_end))
        samples.append({"time": len(samples) * sim.control_dt, "command": u.tolist(),
                        "buttons": ["grasp"] if press else []})
        rt.tick(u, press)
    path = tmp_path / "pick.json"
    path.write_text(json.dumps(samples))
    assert sum(bool(s["buttons"]) for s in samples) == 1  # the grasp is in the recording

    sim2, rt2 = session(4)
    clock = [START]
    source = DeviceInput(ReplayDevice.load(path, clock=lambda: clock[0]),
                         Profile(dead_zone=0.0), lambda: clock[0])
    for i in range(len(samples)):
        clock[0] = START + i * sim2.control_dt
        tick = source.tick()
        assert tick.status == "live"
        rt2.tick(tick.command, Button.GRASP in tick.pressed)
    assert rt2.events == rt.events and rt.events  # the same transitions at the same times
    for a, b in zip(sim.tcp_pose(), sim2.tcp_pose()):
        assert np.array_equal(a, b)
