"""Input devices without hardware (docs/design.md §11): the SpaceMouse and evdev decoders on
reports built from their documented layouts, the backends on recorded report streams that end
in an unplug, the replay device, the staleness and dead-man rules and the button edges of
DeviceInput, and the optional extra's one-line errors."""

import errno
import json
import struct
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from sct_sim.cli import main
from sct_sim.demos import DemoSet
from sct_sim.devices import (
    PRESETS,
    STALE_AFTER_S,
    Button,
    DeviceInput,
    Profile,
    Reading,
    RemoteDevice,
    ReplayDevice,
    apply_profile,
    find_devices,
    is_stale,
    open_device,
)
from sct_sim.devices import gamepad as gp
from sct_sim.devices import spacemouse as sm
from sct_sim.errors import DeviceError, FileFormatError, InvalidInputError, MissingExtraError
from sct_sim.resources import find_shipped


class Clock:
    """The session's clock, moved by hand."""

    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


# ---------------------------------------------------------------------- SpaceMouse
def hid_report(rid, *values, fmt="h"):
    """A report as the descriptor lays it out: the id, then little-endian fields."""
    return list(bytes([rid]) + struct.pack("<" + fmt * len(values), *values))


def test_spacemouse_reports_decode_by_their_layout():
    s = sm.SpaceMouseState()
    s = sm.decode_report(s, hid_report(1, 350, -175, 35))  # SpaceNavigator: translation
    assert s.translation == (350, -175, 35)
    s = sm.decode_report(s, hid_report(2, -1, 2, -300))  # and rotation in its own report
    assert s.rotation == (-1, 2, -300) and s.translation == (350, -175, 35)
    # Forward is −Y (HID +Y is toward the person), left is −X, up is −Z (HID +Z is pressed down).
    assert sm.spacemouse_command(s) == pytest.approx([0.5, -1.0, -0.1])
    s = sm.decode_report(s, hid_report(1, -350, 350, -350, 10, 20, 30))  # newer: six in one
    assert s.translation == (-350, 350, -350) and s.rotation == (10, 20, 30)
    assert sm.spacemouse_command(s) == pytest.approx([-1.0, 1.0, 1.0])
    s = sm.decode_report(s, hid_report(1, 32767, -32768, 0))  # beyond the logical range
    assert sm.spacemouse_command(s) == pytest.approx([1.0, -1.0, 0.0])
    s = sm.decode_report(s, [3, 0b10, 0])
    assert s.buttons == 2 and sm.spacemouse_buttons(s.buttons) == {Button.CORRECT}
    assert sm.spacemouse_buttons(0b11) == {Button.GRASP, Button.CORRECT}


@pytest.mark.parametrize("report", [[], [1], [1, 5, 0, 7], [2, 1, 2, 3], [0x17, 100, 1, 0],
                                    [4, 1]])
def test_short_and_other_reports_leave_the_state(report):
    s = sm.SpaceMouseState((10, 20, 30), (1, 2, 3), 1)
    assert sm.decode_report(s, report) == s


def test_spacemice_are_found_by_vendor_product_and_usage():
    def entry(vid, pid, page=1, usage=8):
        return {"vendor_id": vid, "product_id": pid, "usage_page": page, "usage": usage}

    assert sm.is_spacemouse(entry(0x046D, 0xC626))  # SpaceNavigator
    assert sm.is_spacemouse(entry(0x256F, 0xC635))  # SpaceMouse Compact
    assert sm.is_spacemouse(entry(0x256F, 0xC652, 0, 0))  # a platform that gives no usage
    assert not sm.is_spacemouse(entry(0x046D, 0xC077, 1, 2))  # a Logitech mouse
    assert not sm.is_spacemouse(entry(0x046D, 0xC077))  # Logitech, not a 3Dconnexion product
    assert not sm.is_spacemouse(entry(0x256F, 0xC652, 1, 2))  # the receiver's mouse interface
    assert not sm.is_spacemouse(entry(0x045E, 0xC626))


class RecordedHid:
    """A non-blocking hid.device playing recorded polls, each a list of reports; a poll of
    None is the device unplugged (hidapi raises on every read from then on)."""

    def __init__(self, polls):
        self.polls, self.queue, self.closed, self.unplugged = list(polls), [], False, False

    def next_poll(self):
        poll = self.polls.pop(0)
        self.unplugged = poll is None
        self.queue = [] if poll is None else list(poll)

    def read(self, max_length):
        if self.unplugged:
            raise OSError("read error")
        return self.queue.pop(0) if self.queue else []

    def close(self):
        self.closed = True


def test_spacemouse_drains_each_poll_and_a_tap_between_polls_counts():
    handle = RecordedHid([
        [hid_report(1, 0, -350, 0), hid_report(1, 0, -175, 0)],  # pushed away, then half way
        [[3, 1, 0], [3, 0, 0]],  # pressed and released between two polls
        [],
    ])
    clock = Clock()
    mouse = sm.SpaceMouse(handle, "SpaceNavigator", clock)
    handle.next_poll()
    r = mouse.read()
    assert r.command == pytest.approx([0.5, 0.0, 0.0]) and r.time == clock.t
    handle.next_poll()
    assert mouse.read().buttons == {Button.GRASP}
    handle.next_poll()
    assert mouse.read().buttons == frozenset()


def test_a_spacemouse_unplugged_mid_stroke_gives_zero_and_one_notice():
    handle = RecordedHid([[hid_report(1, 0, -350, 0)], None])
    clock = Clock()
    source = DeviceInput(sm.SpaceMouse(handle, "SpaceMouse Compact", clock),
                         Profile(dead_zone=0.0), clock)
    handle.next_poll()
    assert source.tick().command == pytest.approx([1.0, 0.0, 0.0])
    clock.t += 0.02
    handle.next_poll()  # the cable is out
    lost = source.tick()
    assert lost.status == "lost" and np.array_equal(lost.command, np.zeros(3))
    assert "SpaceMouse Compact stopped answering" in lost.notice and "\n" not in lost.notice
    assert handle.closed
    clock.t += 0.02
    again = source.tick()
    assert again.status == "lost" and again.notice is None and not again.command.any()


# ---------------------------------------------------------------------- gamepad (evdev)
XBOX = {gp.ABS_X: (-32768, 32767), gp.ABS_Y: (-32768, 32767), gp.ABS_RY: (-32768, 32767),
        gp.ABS_Z: (0, 1023)}
PLAYSTATION = {gp.ABS_X: (0, 255), gp.ABS_Y: (0, 255), gp.ABS_RY: (0, 255)}


def abs_event(code, value):
    return (gp.EV_ABS, code, value)


def key(code, value):
    return (gp.EV_KEY, code, value)


SYN = (gp.EV_SYN, gp.SYN_REPORT, 0)


@pytest.mark.parametrize("ranges", [XBOX, PLAYSTATION])
def test_gamepad_sticks_normalise_by_their_declared_ranges(ranges):
    d = gp.GamepadDecoder(ranges)
    assert d.command() == pytest.approx(np.zeros(3), abs=0.01)  # centred until an event
    (xlo, xhi), (ylo, _), (_, rhi) = ranges[gp.ABS_X], ranges[gp.ABS_Y], ranges[gp.ABS_RY]
    # Left stick full right and full up (Y grows downward), right stick full down: forward,
    # right (−y), down.
    d.feed([abs_event(gp.ABS_X, xhi), abs_event(gp.ABS_Y, ylo), abs_event(gp.ABS_RY, rhi), SYN])
    assert d.command() == pytest.approx([1.0, -1.0, -1.0])
    d.feed([abs_event(gp.ABS_X, xlo + (xhi - xlo) / 4), SYN])  # a quarter of the way from left
    assert d.command()[1] == pytest.approx(0.5)


def test_gamepad_without_a_right_stick_gives_no_z():
    d = gp.GamepadDecoder({gp.ABS_X: (0, 255), gp.ABS_Y: (0, 255)})
    d.feed([abs_event(gp.ABS_RY, 0), SYN])  # an axis it did not declare: ignored
    assert d.command()[2] == 0.0


def test_gamepad_buttons_and_a_tap_between_polls():
    d = gp.GamepadDecoder(XBOX)
    d.feed([key(gp.BTN_SOUTH, 1), SYN, key(gp.BTN_SOUTH, 0), SYN])
    assert d.take_pressed() == {Button.GRASP}  # tapped since the last poll
    assert d.take_pressed() == frozenset()
    d.feed([key(gp.BTN_TR, 1), key(gp.BTN_EAST, 1), SYN, key(gp.BTN_EAST, 2), SYN])  # 2: repeat
    assert d.take_pressed() == {Button.DEAD_MAN, Button.CORRECT}
    assert d.take_pressed() == {Button.DEAD_MAN, Button.CORRECT}  # still held
    d.feed([key(gp.BTN_WEST, 1), key(gp.BTN_NORTH, 1), key(0x13C, 1), SYN])  # 0x13C: BTN_MODE
    assert d.take_pressed() == {Button.DEAD_MAN, Button.CORRECT, Button.MODE, Button.NEXT_PHASE}


def test_a_dropped_packet_is_ignored_until_the_state_is_read_again():
    d = gp.GamepadDecoder(XBOX)
    d.feed([abs_event(gp.ABS_X, 32767), (gp.EV_SYN, gp.SYN_DROPPED, 0),
            abs_event(gp.ABS_X, -32768), key(gp.BTN_SOUTH, 1)])
    assert d.resync and d.command()[1] == pytest.approx(-1.0) and not d.keys
    d.feed([SYN, abs_event(gp.ABS_Y, -32768), SYN])  # after the next report: applied again
    assert d.command()[0] == pytest.approx(1.0)
    d.set_state({gp.ABS_X: 0, gp.ABS_Y: 0}, [gp.BTN_SOUTH])
    assert not d.resync and d.command()[:2] == pytest.approx([0.0, 0.0], abs=1e-4)
    assert d.take_pressed() == {Button.GRASP}


def test_gamepads_are_told_from_3d_mice_by_their_buttons():
    info = SimpleNamespace(value=0, min=-32768, max=32767)
    pad = {gp.EV_ABS: [(gp.ABS_X, info), (gp.ABS_Y, info)], gp.EV_KEY: [gp.BTN_SOUTH]}
    assert gp.is_gamepad(pad)
    assert gp.is_gamepad({gp.EV_ABS: [gp.ABS_X, gp.ABS_Y], gp.EV_KEY: [0x120]})  # a joystick
    spacemouse = {gp.EV_ABS: [(c, info) for c in range(6)], gp.EV_KEY: [0x100, 0x101]}
    assert not gp.is_gamepad(spacemouse)  # the kernel's view of a SpaceMouse: BTN_0, BTN_1
    assert not gp.is_gamepad({gp.EV_KEY: [gp.BTN_SOUTH]})


def test_a_browser_gamepad_does_what_an_evdev_one_does():
    d = gp.GamepadDecoder(PLAYSTATION)
    d.feed([abs_event(gp.ABS_X, 0), abs_event(gp.ABS_Y, 255), abs_event(gp.ABS_RY, 0),
            key(gp.BTN_EAST, 1), key(gp.BTN_TR, 1), SYN])  # left, back, up; correct, dead-man
    # The same controls in the W3C standard layout (y down; buttons 1 right, 5 right shoulder).
    command, held = gp.standard_gamepad([-1.0, 1.0, 0.0, -1.0],
                                        [False, True, False, False, False, True, False])
    assert command == pytest.approx(d.command()) and command == pytest.approx([-1.0, 1.0, 1.0])
    assert held == d.take_pressed() == {Button.CORRECT, Button.DEAD_MAN}
    assert gp.standard_gamepad([0.5, 0.0], [True])[0] == pytest.approx([0.0, -0.5, 0.0])
    assert gp.standard_gamepad([0, 0, 0, 0], [True])[1] == {Button.GRASP}
    with pytest.raises(InvalidInputError, match="gamepad axes"):
        gp.standard_gamepad([0.0, float("nan")], [])
    with pytest.raises(InvalidInputError, match="gamepad buttons"):
        gp.standard_gamepad([0.0, 0.0], [1])


def test_event_codes_are_the_kernels():
    ecodes = pytest.importorskip("evdev").ecodes
    for name in ("EV_SYN", "EV_KEY", "EV_ABS", "SYN_REPORT", "SYN_DROPPED", "ABS_X", "ABS_Y",
                 "ABS_Z", "ABS_RX", "ABS_RY", "ABS_RZ", "BTN_SOUTH", "BTN_EAST", "BTN_NORTH",
                 "BTN_WEST", "BTN_TL", "BTN_TR"):
        assert getattr(gp, name) == getattr(ecodes, name), name
    assert gp.JOYSTICK_KEYS[0] == ecodes.BTN_JOYSTICK and gp.JOYSTICK_KEYS[-1] == ecodes.BTN_THUMBR


class RecordedEvdev:
    """An evdev.InputDevice playing recorded events, then unplugged (ENODEV)."""

    name = "Xbox Wireless Controller"

    def __init__(self, events):
        self.events = [SimpleNamespace(type=t, code=c, value=v) for t, c, v in events]
        self.closed = False

    def capabilities(self):
        infos = [(c, SimpleNamespace(value=(lo + hi) // 2, min=lo, max=hi))
                 for c, (lo, hi) in XBOX.items()]
        return {gp.EV_ABS: infos, gp.EV_KEY: [gp.BTN_SOUTH, gp.BTN_TL]}

    def absinfo(self, code):
        return dict(self.capabilities()[gp.EV_ABS])[code]

    def active_keys(self):
        return []

    def read_one(self):
        if self.events and self.events[0] is None:
            raise OSError(errno.ENODEV, "No such device")
        return self.events.pop(0) if self.events else None

    def close(self):
        self.closed = True


def test_a_gamepad_unplugged_mid_stroke_gives_zero_and_one_notice():
    device = RecordedEvdev([abs_event(gp.ABS_Y, -32768), SYN])
    clock = Clock()
    source = DeviceInput(gp.Gamepad(device, clock), Profile(dead_zone=0.0), clock)
    assert source.tick().command == pytest.approx([1.0, 0.0, 0.0], abs=1e-4)  # stick pushed away
    device.events.append(None)
    lost = source.tick()
    assert (lost.status, lost.command.any()) == ("lost", False)
    assert lost.notice.startswith("Xbox Wireless Controller stopped answering (No such device")
    assert device.closed and source.tick().notice is None


# ---------------------------------------------------------------------- readings and staleness
def test_a_reading_is_three_numbers_in_the_unit_cube():
    assert Reading([0.5, -1, 1]).command.dtype == float
    for bad in ([0, 0, 1.01], [np.nan, 0, 0], [0, 0], "up", None):
        with pytest.raises(InvalidInputError, match="device command"):
            Reading(bad)


def test_stale_means_older_than_half_a_second():
    r = Reading(np.ones(3), time=10.0)
    assert not is_stale(r, 10.0 + STALE_AFTER_S) and is_stale(r, 10.0 + STALE_AFTER_S + 1e-9)


def test_a_remote_device_goes_stale_when_its_sender_falls_silent():
    clock = Clock()
    remote = RemoteDevice("gamepad in the browser", clock)
    source = DeviceInput(remote, Profile(dead_zone=0.0), clock)
    first = source.tick()
    assert first.status == "stale" and "no input" in first.notice  # nothing heard yet
    remote.push([0.0, 0.0, 1.0], ["grasp"])
    tick = source.tick()
    assert tick.status == "live" and tick.command == pytest.approx([0, 0, 1])
    clock.t += 0.4
    assert source.tick().command == pytest.approx([0, 0, 1])  # 0.4 s old: still steering
    clock.t += 0.2
    stalled = source.tick()
    assert stalled.status == "stale" and not stalled.command.any() and not stalled.held
    with pytest.raises(InvalidInputError, match="unknown button 'jump'"):
        remote.push([0, 0, 0], ["jump"])
    with pytest.raises(InvalidInputError, match="device command"):
        remote.push([0, 0, float("inf")])
    assert source.tick().status == "stale"  # the bad messages changed nothing


# ---------------------------------------------------------------------- replay
def stream(tmp_path, samples):
    path = tmp_path / "stream.json"
    path.write_text(json.dumps(samples))
    return path


def test_replay_holds_each_sample_and_ends(tmp_path):
    clock = Clock()
    path = stream(tmp_path, [
        {"time": 0.0, "command": [1, 0, 0]},
        {"time": 0.1, "command": [0, 1, 0], "buttons": ["grasp"]},
        {"time": 0.2, "command": [0, 0, -1]},
    ])
    replay = ReplayDevice.load(path, clock=clock)
    start = clock.t
    r = replay.read()
    assert r.command == pytest.approx([1, 0, 0]) and r.time == start
    clock.t = start + 0.15
    r = replay.read()
    assert r.command == pytest.approx([0, 1, 0]) and r.buttons == {Button.GRASP}
    assert r.time == pytest.approx(start + 0.1)
    clock.t = start + 0.25
    assert replay.read().command == pytest.approx([0, 0, -1]) and not replay.finished
    clock.t = start + 0.31  # one sample period after the last sample: let go
    r = replay.read()
    assert replay.finished and not r.command.any() and r.time == clock.t


def test_a_one_sample_press_survives_a_late_poll(tmp_path):
    clock = Clock()
    path = stream(tmp_path, [{"time": 0.02 * k, "command": [0, 0, 0],
                              "buttons": ["correct"] if k == 3 else []} for k in range(10)])
    source = DeviceInput(ReplayDevice.load(path, clock=clock), clock=clock)
    presses = []
    for t in (0.0, 0.05, 0.1, 0.15):  # polls slower than the stream: sample 3 falls between
        clock.t = 100.0 + t
        presses.append(source.tick().pressed)
    assert presses == [frozenset(), frozenset(), {Button.CORRECT}, frozenset()]


def test_a_gap_in_a_recording_plays_as_a_stall(tmp_path):
    clock = Clock()
    path = stream(tmp_path, [{"time": 0.0, "command": [0.8, 0, 0]},
                             {"time": 1.0, "command": [0.8, 0, 0]}])
    source = DeviceInput(ReplayDevice.load(path, clock=clock), Profile(dead_zone=0.0), clock)
    seen = []
    for k in range(60):
        clock.t = 100.0 + 0.02 * k
        seen.append(source.tick().status)
    assert seen[: int(STALE_AFTER_S / 0.02)] == ["live"] * int(STALE_AFTER_S / 0.02)
    assert set(seen[27:50]) == {"stale"} and set(seen[50:]) == {"live"}


def test_replay_of_a_demonstration_file(tmp_path):
    demos = DemoSet.load(find_shipped("pick_cup", "demos"))
    demo = demos.demos[0]
    rng = np.random.default_rng(0)
    demo.command = rng.uniform(-1, 1, size=demo.command.shape)  # scripted demos record zeros
    path = demos.save(tmp_path / "recorded.npz")
    clock = Clock()
    replay = ReplayDevice.from_demos(path, 0, clock)
    assert np.array_equal(replay.commands, demo.command)
    assert np.allclose(replay.times, demo.time - demo.time[0])
    closes = np.flatnonzero(np.diff(demo.gripper) != 0) + 1
    assert len(closes) >= 1
    assert [i for i, b in enumerate(replay.buttons) if b] == list(closes)
    k = len(demo.time) // 2
    clock.t += replay.times[k] + 1e-9
    replay.read()  # the stream starts at the first read
    clock.t += replay.times[k] + 1e-9
    assert replay.read().command == pytest.approx(demo.command[k])
    with pytest.raises(FileFormatError, match="no demonstration 99"):
        ReplayDevice.from_demos(path, 99)


@pytest.mark.parametrize("samples, words", [
    ({"time": 0}, "non-empty list"),
    ([{"time": 0.0}], "sample 0: expected an object with 'time' and 'command'"),
    ([{"time": 0.0, "command": [0, 0]}], "sample 0.command"),
    ([{"time": 0.0, "command": [0, 0, 2]}], r"sample 0.command: \[0, 0, 2\] is not in"),
    ([{"time": 0.1, "command": [0, 0, 0]}, {"time": 0.1, "command": [0, 0, 0]}],
     "sample 1.time"),
    ([{"time": "0", "command": [0, 0, 0]}], "sample 0.time: expected a number"),
    ([{"time": 0, "command": [0, 0, 0], "buttons": ["fire"]}], "sample 0.buttons"),
])
def test_a_malformed_stream_is_one_line_naming_the_sample(tmp_path, samples, words):
    with pytest.raises(FileFormatError, match=words) as info:
        ReplayDevice.load(stream(tmp_path, samples))
    assert "\n" not in str(info.value)


# ---------------------------------------------------------------------- DeviceInput
def replay_input(tmp_path, samples, profile=PRESETS["default"], clock=None):
    clock = clock or Clock()
    return DeviceInput(ReplayDevice.load(stream(tmp_path, samples), clock=clock), profile,
                       clock), clock


def run(source, clock, seconds, dt=0.02):
    ticks = []
    for _ in range(round(seconds / dt)):
        ticks.append(source.tick())
        clock.t += dt
    return ticks


def test_a_held_button_fires_once_per_press(tmp_path):
    held = [[], ["grasp"], ["grasp"], ["grasp"], [], ["grasp"], ["grasp", "correct"], []]
    source, clock = replay_input(tmp_path, [
        {"time": 0.02 * k, "command": [0, 0, 0], "buttons": b} for k, b in enumerate(held)])
    pressed = [t.pressed for t in run(source, clock, 0.16)]
    assert pressed == [set(), {Button.GRASP}, set(), set(), set(), {Button.GRASP},
                       {Button.CORRECT}, set()]


def test_a_button_down_at_the_start_fires_only_when_pressed_again(tmp_path):
    held = [["grasp"], ["grasp"], [], ["grasp"]]
    source, clock = replay_input(tmp_path, [
        {"time": 0.02 * k, "command": [0, 0, 0], "buttons": b} for k, b in enumerate(held)])
    assert [t.pressed for t in run(source, clock, 0.08)] == [set(), set(), set(), {Button.GRASP}]


def test_a_button_held_through_a_stall_does_not_fire_again(tmp_path):
    source, clock = replay_input(tmp_path, [
        {"time": 0.0, "command": [0, 0, 0]},
        {"time": 0.02, "command": [0, 0, 0], "buttons": ["grasp"]},
        {"time": 1.0, "command": [0, 0, 0], "buttons": ["grasp"]},  # a 1 s gap, still held
        {"time": 1.02, "command": [0, 0, 0]},
        {"time": 1.04, "command": [0, 0, 0], "buttons": ["grasp"]},
    ])
    ticks = run(source, clock, 1.06)
    fired = [round(0.02 * k, 2) for k, t in enumerate(ticks) if Button.GRASP in t.pressed]
    assert fired == [0.02, 1.04]


def test_the_dead_man_enables_command_and_buttons(tmp_path):
    held = [["grasp"], ["grasp", "dead-man"], ["dead-man"], ["dead-man", "grasp"], ["grasp"]]
    source, clock = replay_input(
        tmp_path,
        [{"time": 0.02 * k, "command": [0.5, 0, 0], "buttons": b} for k, b in enumerate(held)],
        Profile(dead_zone=0.0, dead_man=True))
    ticks = run(source, clock, 0.1)
    assert [t.status for t in ticks] == ["dead-man", "live", "live", "live", "dead-man"]
    assert [t.command[0] for t in ticks] == [0.0, 0.5, 0.5, 0.5, 0.0]
    # Grasp held before the dead-man does not fire when the dead-man comes; a new press does.
    assert [t.pressed - {Button.DEAD_MAN} for t in ticks] == [set(), set(), set(),
                                                               {Button.GRASP}, set()]
    assert ticks[0].notice == "replay of stream.json: hold the dead-man button to steer"
    assert ticks[4].notice is not None and ticks[4].held == frozenset()


def test_the_command_is_the_profile_of_the_reading_and_a_stall_empties_the_filter(tmp_path):
    profile = Profile(dead_zone=0.0, smoothing_s=0.1, gain=0.8)
    x = [0.9, -0.4, 0.2]
    samples = [{"time": 0.02 * k, "command": x} for k in range(20)]
    samples += [{"time": 2.0 + 0.02 * k, "command": x} for k in range(5)]  # after a stall
    source, clock = replay_input(tmp_path, samples, profile)
    ticks = run(source, clock, 2.1)
    f, expected = None, []
    for k in range(20):
        u, f = apply_profile(profile, x, f, 0.0 if k == 0 else 0.02)
        expected.append(u)
    assert np.allclose([t.command for t in ticks[:20]], expected)
    assert {t.status for t in ticks[46:100]} == {"stale"}
    # The filter starts from rest again, not from the deflection held before the stall.
    assert ticks[100].status == "live"
    assert np.allclose(ticks[100].command, apply_profile(profile, x, None, 0.02)[0])


def test_a_device_closed_mid_stroke_gives_zero_and_the_session_goes_on(tmp_path):
    source, clock = replay_input(tmp_path, [{"time": 0.02 * k, "command": [1, 0, 0]}
                                            for k in range(50)], Profile(dead_zone=0.0))
    assert run(source, clock, 0.1)[-1].command[0] == 1.0
    source.device.close()  # what a backend does when its device goes away
    ticks = run(source, clock, 0.1)
    assert all(t.status == "lost" and not t.command.any() for t in ticks)
    assert [t.notice for t in ticks if t.notice] == [
        "replay of stream.json: closed: zero command, the session goes on"]


# ---------------------------------------------------------------------- the extra, the command
def test_without_the_extra_one_line_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "hid", None)  # what an absent package looks like
    monkeypatch.setitem(sys.modules, "evdev", None)
    for kind, package in (("spacemouse", "hidapi"), ("gamepad", "evdev")):
        with pytest.raises(MissingExtraError) as info:
            open_device(kind)
        assert str(info.value) == (f"a {'SpaceMouse' if kind == 'spacemouse' else 'gamepad'} "
                                   f"needs {package}, which is not installed: "
                                   "pip install 'sct_sim[devices]'")
    search = find_devices()
    assert search.found == [] and search.looked == [] and len(search.missing) == 2


def test_sct_sim_devices_says_what_it_found(monkeypatch, capsys):
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    search = find_devices()
    if not search.found and search.looked:
        assert out.startswith("no input devices found (looked for")
    monkeypatch.setitem(sys.modules, "hid", None)
    assert main(["devices"]) == 0
    assert "SpaceMice not looked for: a SpaceMouse needs hidapi" in capsys.readouterr().out


def test_opening_a_device_that_is_not_there_is_one_line():
    pytest.importorskip("hid")
    if find_devices().found:
        pytest.skip("a device is attached")
    with pytest.raises(DeviceError, match="no SpaceMouse found"):
        open_device("spacemouse")
    with pytest.raises(InvalidInputError, match="unknown device kind 'joystick'"):
        open_device("joystick")
