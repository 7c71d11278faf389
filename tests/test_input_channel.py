"""The page script's input channel (sct_sim/ui/input_channel.py) and how the gateway carries it
(sct_sim/ui/gateway.py): the script inserted into viser's page, the same checks for its file
and its websocket, pairing, message validation, staleness and release, with real requests."""

import gzip
import json
import re
import time

import numpy as np
import pytest
from helpers import TOKEN, connect_pilot, get, refused_with, wait_until
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from sct_sim.devices import STALE_AFTER_S, Button
from sct_sim.ui.app import KEY_LEASE_S
from sct_sim.ui.gateway import Gateway
from sct_sim.ui.input_channel import HEARTBEAT_S, MAX_INPUT_CHARS, PROOF_S, InputChannels
from sct_sim.ui.input_script import INPUT_PATH, INPUT_SCRIPT, INPUT_SCRIPT_PATH

DT = 0.01  # a control period, s


def state(seq, keys=(0, 0, 0), pad=None, t=None):
    """A state message; ``t`` the page's time stamp, ms (by default 10 ms per seq)."""
    return json.dumps({"seq": seq, "t": 10.0 * seq if t is None else t, "keys": list(keys),
                       "pad": pad})


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


@pytest.fixture()
def inputs_gateway(viser_port, request):
    g = Gateway("127.0.0.1", 0, viser_port, inputs=InputChannels(),
                **getattr(request, "param", {}))
    g.start()
    yield g
    g.stop()


# ---------------------------------------------------------------- the gateway
def test_the_index_page_gets_one_script_tag_and_the_script_is_served(inputs_gateway):
    port = inputs_gateway.get_port()
    for headers in ({}, {"Accept-Encoding": "gzip, deflate"}):
        status, head, body = get(port, "/", headers)
        assert status == 200
        assert head.get("Content-Encoding", "identity") == "identity"
        assert int(head["Content-Length"]) == len(body)
        tags = re.findall(rb"<script[^>]*sct_sim/input\.js[^>]*>", body)
        assert len(tags) == 1, tags
        assert body.index(tags[0]) < body.index(b"</head>")
    status, head, body = get(port, INPUT_SCRIPT_PATH)
    assert status == 200 and body == INPUT_SCRIPT.read_bytes()
    assert head["Content-Type"].startswith("application/javascript")
    # viser's other files pass unchanged (gzipped as asked).
    status, head, body = get(port, "/manifest.json", {"Accept-Encoding": "gzip"})
    if status == 200 and head.get("Content-Encoding") == "gzip":
        assert INPUT_SCRIPT_PATH.encode() not in gzip.decompress(body)


@pytest.mark.parametrize("inputs_gateway", [{"token": TOKEN}], indirect=True)
def test_the_script_and_its_websocket_need_the_token_host_and_origin(inputs_gateway):
    port = inputs_gateway.get_port()
    assert get(port, INPUT_SCRIPT_PATH)[0] == 401
    assert get(port, INPUT_SCRIPT_PATH + f"?token={TOKEN}", host="127.0.0.1")[0] == 303
    cookie = {"Cookie": f"{inputs_gateway.cookie_name}={TOKEN}"}
    assert get(port, INPUT_SCRIPT_PATH, cookie)[0] == 200
    assert get(port, INPUT_SCRIPT_PATH, {**cookie, "Host": "evil.example"})[0] == 403
    refused_with(403, port, INPUT_PATH)  # no token
    refused_with(403, port, INPUT_PATH, additional_headers={
        **cookie, "Origin": "http://evil.example"})
    with connect(f"ws://127.0.0.1:{port}{INPUT_PATH}", additional_headers=cookie,
                 open_timeout=30) as conn:
        conn.send(json.dumps({"pair": "not-a-code"}))  # no such browser: closed
        with pytest.raises(ConnectionClosed):
            conn.recv(timeout=10)
    assert inputs_gateway.inputs.unpaired == 1


# ---------------------------------------------------------------- the channels
def test_a_state_steers_only_once_paired_and_bad_messages_change_nothing():
    clock, asked = Clock(), []
    inputs = InputChannels(steers=lambda c: asked.append(c) or c == 7, clock=clock)
    code = inputs.code_for(7)
    channel = inputs.open()
    assert channel.receive(state(1, (1, 0, 0)))  is False  # not a pairing: refused
    channel = inputs.open()
    assert channel.receive(json.dumps({"pair": code}))
    assert inputs.paired(7) and not inputs.paired(8)
    assert channel.receive(state(1, (1, 0, -1), t=0.0))
    np.testing.assert_array_equal(inputs.take(7, DT)[0], 0)  # not yet seen held for a tick
    assert channel.receive(state(2, (1, 0, -1), t=20.0))  # the page's next frame: still held
    u, pressed = inputs.take(7, DT)
    np.testing.assert_array_equal(u, [1, 0, -1])
    bad = ["not json", "[1, 2, 3]", json.dumps({"keys": [1, 0, 0]}),  # no seq
           state(3, (2, 0, 0)), state(3, (True, 0, 0)), state(3, (0, 0)),
           '{"seq": 3, "keys": [NaN, 0, 0]}', state(2, (0, 0, 0)),  # NaN; an old seq
           state(3, pad={"axes": [0.0] * 17, "buttons": []}),
           state(3, pad={"axes": [0, 0, 0, 0], "buttons": ["yes"]}),
           state(3, t=-1.0), state(3, t="soon"), '{"seq": 3, "t": Infinity, "keys": [0, 0, 0]}',
           json.dumps({"seq": 3, "keys": [0, 0, 0], "pad": None}),  # no time stamp
           json.dumps({"seq": 3, "keys": [0, 0, 0], "pad": None, "x": "y" * MAX_INPUT_CHARS}),
           b"\x00\x01"]
    for message in bad:
        assert channel.receive(message), message  # dropped, the channel stays
    assert inputs.malformed == len(bad)
    np.testing.assert_array_equal(inputs.take(7, DT)[0], [1, 0, -1])  # the state stays
    # A standard gamepad: left stick and the A button (grasp), as a local gamepad's.
    pad = {"axes": [0.0, -1.0, 0.0, 0.0], "buttons": [True] + [False] * 16}
    assert channel.receive(state(3, pad=pad, t=40.0))
    u, pressed = inputs.take(7, DT)
    assert np.any(u) and Button.GRASP in pressed
    assert inputs.take(7, DT)[1] == frozenset()  # a held button fires once
    clock.t += STALE_AFTER_S + 0.01  # silent while holding: zero
    np.testing.assert_array_equal(inputs.take(7, DT)[0], 0)
    assert channel.receive(state(4, (0, 1, 0), t=60.0))
    assert channel.receive(state(5, (0, 1, 0), t=80.0))
    np.testing.assert_array_equal(inputs.take(7, DT)[0], [0, 1, 0])
    channel.close()  # the websocket ended: released at once
    np.testing.assert_array_equal(inputs.take(7, DT)[0], 0)
    assert not inputs.paired(7)
    assert asked and set(asked) == {7}


# ---------------------------------------------------------------- held time
def test_the_scripts_repeat_intervals_are_the_sessions():
    script = INPUT_SCRIPT.read_text()
    for name, seconds in [("HEARTBEAT_MS", HEARTBEAT_S), ("PROOF_MS", PROOF_S)]:
        found = re.search(rf"const {name} = (\d+);", script)
        assert found and int(found.group(1)) == round(1000 * seconds), name


def paired_channel(clock):
    inputs = InputChannels(clock=clock)
    channel = inputs.open()
    assert channel.receive(json.dumps({"pair": inputs.code_for(1)}))
    return inputs, channel


def run(events, ticks, clock):
    """Arrive ``events`` ((tick, message) pairs) among ``ticks`` control periods of DT; the
    ticks that moved (their command non-zero)."""
    inputs, channel = paired_channel(clock)
    moved, events = [], sorted(events, key=lambda e: e[0])
    for tick in range(ticks):
        while events and events[0][0] <= tick:
            assert channel.receive(events.pop(0)[1])
        clock.t += DT
        if np.any(inputs.take(1, DT)[0]):
            moved.append(tick)
    return moved


def frames(t0, t1, period=1000 / 60):
    """The page's time stamps of its frames from t0 up to t1, ms."""
    return list(np.arange(t0, t1, period))


def test_a_tap_moves_at_most_as_long_as_the_page_saw_it_held_however_late_it_arrives():
    """A 0.1 s tap, the page drawing frames at 60 Hz: on time it moves about its length and
    never longer; its messages held back by a slow page (both handlers run 0.5 s late, or the
    release alone) it moves no longer than the frames before the release vouched for."""
    def press(held_ms):
        stamps = [0.0] + frames(1000 / 60, held_ms)
        return [(int(t // 10), state(i + 1, (0, 0, 1), t=t)) for i, t in enumerate(stamps)], \
            state(len(stamps) + 1, t=held_ms)

    on_time, release = press(100.0)
    for release_tick in [10, 60]:  # on time; the release 0.5 s late
        moved = run(on_time + [(release_tick, release)], 100, Clock())
        assert 0.08 <= len(moved) * DT <= 0.1 + 1e-9, moved
    # Held 1 s: it moves (a frame behind the hand) every tick but about one.
    on_time, release = press(1000.0)
    moved = run(on_time + [(100, release)], 150, Clock())
    assert 0.97 <= len(moved) * DT <= 1.0 + 1e-9
    # The page's thread was drawing a slow frame: press and release run 0.5 s late, together.
    late = [(50, state(1, (0, 0, 1), t=0.0)), (50, state(2, t=100.0))]
    assert run(late, 100, Clock()) == []


@pytest.mark.parametrize("seed", range(20))
def test_held_time_never_exceeds_the_pages_own_times(seed):
    """Random presses, holds and releases, their messages delayed at random (up to 0.6 s,
    in order: one websocket) and the page's frames at random intervals: the ticks that moved
    for a press never add up to more than the page's time between its press and its
    release."""
    rng = np.random.default_rng(seed)
    events, presses, t, seq = [], [], 0.0, 0
    delay = 0.0
    for _ in range(6):
        t += rng.uniform(50, 400)  # ms between presses
        length = rng.uniform(20, 800)
        stamps = [t] + list(t + np.cumsum(rng.uniform(5, 120, 40)))
        stamps = [s for s in stamps if s < t + length] + [t + length]
        for i, stamp in enumerate(stamps):
            seq += 1
            delay = max(delay - 5, rng.choice([0.0, rng.uniform(0, 600)], p=[0.8, 0.2]))
            keys = (0, 0, 0) if i == len(stamps) - 1 else (1, 0, 0)
            events.append((int((stamp + delay) // 10), state(seq, keys, t=stamp)))
        presses.append((t, t + length))
        t += length
    events.sort(key=lambda e: e[0])  # (one socket: the order stays; delays never reorder)
    moved = run(events, int(t // 10) + 100, Clock())
    # Each tick that moved belongs to the press whose messages made it move: between the
    # press's arrival and its release's; the press moved at most its length.
    arrivals = [(tick, json.loads(m)) for tick, m in events]
    for start, end in presses:
        came = [tick for tick, m in arrivals if start <= m["t"] <= end]
        during = [k for k in moved if came[0] <= k < came[-1]]
        assert len(during) * DT <= (end - start) / 1000 + 1e-9, (start, end, during)
    assert len(moved) * DT <= sum(e - s for s, e in presses) / 1000 + 1e-9


def ticks_moving(inputs, n):
    return sum(bool(np.any(inputs.take(1, DT)[0])) for _ in range(n))


def test_held_time_banks_little_and_compares_no_two_pages():
    """Held time the session has not moved for (a stalled page vouching for 5 s at once, or
    the sim paused) is kept for STALE_AFTER_S at most. A second page (a reload, the first still
    open) has its own clock and count."""
    inputs, channel = paired_channel(Clock())
    assert channel.receive(state(1, (1, 0, 0), t=0.0))
    assert channel.receive(state(2, (1, 0, 0), t=5000.0))
    assert ticks_moving(inputs, 100) * DT == pytest.approx(STALE_AFTER_S)
    assert channel.receive(state(3, (1, 0, 0), t=5030.0))  # then held on: 30 ms more
    assert ticks_moving(inputs, 100) == 3
    for k in range(4, 24):  # 2 s held, 0.1 s apart, while the session took nothing
        assert channel.receive(state(k, (1, 0, 0), t=5030.0 + 100 * (k - 3)))
    assert ticks_moving(inputs, 300) * DT == pytest.approx(STALE_AFTER_S)
    again = inputs.open()  # a second page, its own clock; the first still open and held
    assert again.receive(json.dumps({"pair": inputs.code_for(1)}))
    assert again.receive(state(1, (0, 1, 0), t=9e6))
    assert ticks_moving(inputs, 10) == 0  # nothing of the first page's count
    assert again.receive(state(2, (0, 1, 0), t=9e6 + 20))
    assert ticks_moving(inputs, 10) == 2
    assert channel.receive(state(24, (1, 0, 0), t=7200.0))  # the first page again: afresh
    assert ticks_moving(inputs, 10) == 0


def test_a_watchers_state_is_counted_not_taken():
    inputs = InputChannels(steers=lambda c: c == 1)
    watcher = inputs.open()
    assert watcher.receive(json.dumps({"pair": inputs.code_for(2)}))
    assert watcher.receive(state(1, (0, 0, 1)))
    np.testing.assert_array_equal(inputs.take(1, DT)[0], 0)  # the pilot has no input
    inputs.forget(2)
    assert inputs.take(2, DT)[0].tolist() == [0, 0, 0]
    assert not inputs.open().receive(json.dumps({"pair": "00"}))


def test_a_key_held_while_watching_moves_nothing_after_a_handover_until_let_go():
    inputs = InputChannels()
    pilot, watcher = inputs.open(), inputs.open()
    assert pilot.receive(json.dumps({"pair": inputs.code_for(1)}))
    assert watcher.receive(json.dumps({"pair": inputs.code_for(2)}))
    np.testing.assert_array_equal(inputs.take(1, DT)[0], 0)
    pad = {"axes": [], "buttons": [True]}  # A: grasp, held with +z while watching
    assert watcher.receive(state(1, (0, 0, 1), pad=pad, t=0.0))
    assert watcher.receive(state(2, (0, 0, 1), pad=pad, t=500.0))
    for _ in range(3):  # control handed to 2: its old hold neither moves nor fires
        u, pressed = inputs.take(2, DT)
        np.testing.assert_array_equal(u, 0)
        assert pressed == frozenset()
    assert watcher.receive(state(3, t=510.0))  # let go
    np.testing.assert_array_equal(inputs.take(2, DT)[0], 0)
    assert watcher.receive(state(4, (0, 0, 1), pad=pad, t=600.0))  # a new press fires
    assert inputs.take(2, DT)[1] == {Button.GRASP}
    assert watcher.receive(state(5, (0, 0, 1), pad=pad, t=620.0))  # and steers
    np.testing.assert_array_equal(inputs.take(2, DT)[0], [0, 0, 1])


# ---------------------------------------------------------------- through a session
def test_a_held_key_moves_the_target_and_a_release_stops_it_next_tick(session):
    app = session.app
    conn, cid, _ = connect_pilot(session)
    try:
        wait_until(lambda: cid in session.page.panels, 30, "the panel")
        code = re.search(r'data-sct-pair="([0-9a-f]+)"',
                         session.page.panels[cid].pairing.content).group(1)
        port = session.gateway.get_port()
        # Without the script, viser's hold messages move the arm; while it is paired, its own
        # press and release do, and viser's (late) ones move nothing.
        assert app.hold(cid, 2, 1.0, press=1) and app.holding
        assert app.release(cid, 2, press=1) and not app.holding
        with connect(f"ws://127.0.0.1:{port}{INPUT_PATH}", open_timeout=30) as inp:
            inp.send(json.dumps({"pair": code}))
            wait_until(lambda: app.inputs.paired(cid), 10, "pairing")
            assert app.hold(cid, 2, 1.0, press=2) is False and not app.holding
            # A Move entry picked in viser's command palette (the hotkeys' command, which the
            # paired script keeps the keys from): one KEY_LEASE_S step, then still.
            z = app.snapshot().target[2]
            assert app.hold(cid, 2, 1.0, KEY_LEASE_S)
            wait_until(lambda: not app.holding, 10, "the step to end")
            time.sleep(0.1)
            step = app.snapshot().target[2] - z
            v_max, dt = app.runtime.sct.v_max, app.sim.control_dt
            assert 0.5 * v_max * KEY_LEASE_S < step <= v_max * (KEY_LEASE_S + 2 * dt), step
            z0 = app.snapshot().target[2]
            seq = iter(range(1, 10**6))

            def hold_until(done, what):
                """Send +z held, every frame as the script does, until ``done()``."""
                deadline = time.monotonic() + 10
                while not done():
                    assert time.monotonic() < deadline, what
                    inp.send(state(next(seq), (0, 0, 1), t=1000 * time.monotonic()))
                    time.sleep(1 / 60)

            hold_until(lambda: app.snapshot().target[2] > z0 + 0.01, "the target rising")
            refused = app.refused_inputs
            inp.send("{" * 5000)  # malformed and too long: dropped, the key still held
            z1 = app.snapshot().target[2]
            hold_until(lambda: app.snapshot().target[2] > z1 + 0.005, "still rising")
            inp.send(state(next(seq), t=1000 * time.monotonic()))
            time.sleep(0.1)
            z2 = app.snapshot().target[2]
            time.sleep(0.3)
            assert abs(app.snapshot().target[2] - z2) < 1e-4  # stopped
            assert app.inputs.malformed >= 1 and app.refused_inputs == refused
            t0 = app.sim.time
            wait_until(lambda: app.sim.time > t0 + 0.2, 10, "the session going on")
            inp.send(state(next(seq), (0, 0, 1), t=1000 * time.monotonic()))
            inp.send("x" * (2 << 20))  # over the gateway's size limit: closed, released
            with pytest.raises(ConnectionClosed):
                for _ in range(100):
                    inp.recv(timeout=10)
        wait_until(lambda: not app.inputs.paired(cid), 10, "the channel closed")
        time.sleep(0.1)
        z3 = app.snapshot().target[2]
        time.sleep(0.3)
        assert abs(app.snapshot().target[2] - z3) < 1e-4
    finally:
        conn.close()


def test_a_press_after_a_quiet_spell_fires_and_one_held_through_a_stall_does_not():
    clock = Clock()
    inputs = InputChannels(clock=clock)
    channel = inputs.open()
    assert channel.receive(json.dumps({"pair": inputs.code_for(3)}))
    assert inputs.take(3, DT) == (pytest.approx(np.zeros(3)), frozenset())
    clock.t += 5.0  # nothing held: the script sent nothing more, and that is not a stall
    inputs.take(3, DT)
    pad = {"axes": [], "buttons": [False, True]}  # B: correction mode
    assert channel.receive(state(1, pad=pad))
    assert inputs.take(3, DT)[1] == {Button.CORRECT}
    clock.t += STALE_AFTER_S + 0.1  # held through a stall: no press when it comes back
    assert inputs.take(3, DT)[1] == frozenset()
    assert channel.receive(state(2, pad=pad))
    assert inputs.take(3, DT)[1] == frozenset()
    assert channel.receive(state(3))
    inputs.take(3, DT)
    assert channel.receive(state(4, pad=pad))
    assert inputs.take(3, DT)[1] == {Button.CORRECT}


def test_a_resting_pads_drift_does_not_move_the_arm_and_a_push_does():
    from sct_sim.ui.app import TeleopApp

    app = TeleopApp()
    app.connect(1)
    channel = app.inputs.open()
    assert channel.receive(json.dumps({"pair": app.inputs.code_for(1)}))
    start = app.runtime.target.copy()
    drift = {"axes": [0.03, -0.04, 0.0, 0.02], "buttons": [False] * 17}
    seq = iter(range(1, 1000))

    def steps(keys):  # the page's state every control period, as its frames would send it
        for _ in range(50):
            k = next(seq)
            assert channel.receive(state(k, keys, pad=drift, t=10.0 * k))
            app.step_once()

    steps((0, 0, 0))
    np.testing.assert_array_equal(app.runtime.target, start)
    steps((0, 0, 1))  # U held as well: moves
    assert np.linalg.norm(app.runtime.target - start) > 0.3 * app.runtime.sct.v_max * 50 * 0.01
