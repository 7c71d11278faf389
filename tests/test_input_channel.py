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
from sct_sim.ui.input_channel import MAX_INPUT_CHARS, InputChannels
from sct_sim.ui.input_script import INPUT_PATH, INPUT_SCRIPT, INPUT_SCRIPT_PATH


def state(seq, keys=(0, 0, 0), pad=None):
    return json.dumps({"seq": seq, "keys": list(keys), "pad": pad})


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
    assert channel.receive(state(1, (1, 0, -1)))
    u, pressed = inputs.take(7)
    np.testing.assert_array_equal(u, [1, 0, -1])
    bad = ["not json", "[1, 2, 3]", json.dumps({"keys": [1, 0, 0]}),  # no seq
           state(2, (2, 0, 0)), state(2, (True, 0, 0)), state(2, (0, 0)),
           '{"seq": 2, "keys": [NaN, 0, 0]}', state(1, (0, 0, 0)),  # NaN; an old seq
           state(2, pad={"axes": [0.0] * 17, "buttons": []}),
           state(2, pad={"axes": [0, 0, 0, 0], "buttons": ["yes"]}),
           json.dumps({"seq": 2, "keys": [0, 0, 0], "pad": None, "x": "y" * MAX_INPUT_CHARS}),
           b"\x00\x01"]
    for message in bad:
        assert channel.receive(message), message  # dropped, the channel stays
    assert inputs.malformed == len(bad)
    np.testing.assert_array_equal(inputs.take(7)[0], [1, 0, -1])  # the state stays
    # A standard gamepad: left stick and the A button (grasp), as a local gamepad's.
    pad = {"axes": [0.0, -1.0, 0.0, 0.0], "buttons": [True] + [False] * 16}
    assert channel.receive(state(3, pad=pad))
    u, pressed = inputs.take(7)
    assert np.any(u) and Button.GRASP in pressed
    assert inputs.take(7)[1] == frozenset()  # a held button fires once
    clock.t += STALE_AFTER_S + 0.01  # silent while holding: zero
    np.testing.assert_array_equal(inputs.take(7)[0], 0)
    assert channel.receive(state(4, (0, 1, 0)))
    np.testing.assert_array_equal(inputs.take(7)[0], [0, 1, 0])
    channel.close()  # the websocket ended: released at once
    np.testing.assert_array_equal(inputs.take(7)[0], 0)
    assert not inputs.paired(7)
    assert asked and set(asked) == {7}


def test_a_watchers_state_is_counted_not_taken():
    inputs = InputChannels(steers=lambda c: c == 1)
    watcher = inputs.open()
    assert watcher.receive(json.dumps({"pair": inputs.code_for(2)}))
    assert watcher.receive(state(1, (0, 0, 1)))
    np.testing.assert_array_equal(inputs.take(1)[0], 0)  # the pilot has no input
    inputs.forget(2)
    assert inputs.take(2)[0].tolist() == [0, 0, 0]
    assert not inputs.open().receive(json.dumps({"pair": "00"}))


def test_a_key_held_while_watching_moves_nothing_after_a_handover_until_let_go():
    inputs = InputChannels()
    pilot, watcher = inputs.open(), inputs.open()
    assert pilot.receive(json.dumps({"pair": inputs.code_for(1)}))
    assert watcher.receive(json.dumps({"pair": inputs.code_for(2)}))
    np.testing.assert_array_equal(inputs.take(1)[0], 0)
    pad = {"axes": [], "buttons": [True]}  # A: grasp, held with +z while watching
    assert watcher.receive(state(1, (0, 0, 1), pad=pad))
    for _ in range(3):  # control handed to 2: its old hold neither moves nor fires
        u, pressed = inputs.take(2)
        np.testing.assert_array_equal(u, 0)
        assert pressed == frozenset()
    assert watcher.receive(state(2))  # let go
    np.testing.assert_array_equal(inputs.take(2)[0], 0)
    assert watcher.receive(state(3, (0, 0, 1), pad=pad))  # a new press steers and fires
    u, pressed = inputs.take(2)
    np.testing.assert_array_equal(u, [0, 0, 1])
    assert pressed == {Button.GRASP}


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
            inp.send(state(1, (0, 0, 1)))
            wait_until(lambda: app.snapshot().target[2] > z0 + 0.01, 10, "the target rising")
            refused = app.refused_inputs
            inp.send("{" * 5000)  # malformed and too long: dropped, the key still held
            inp.send(state(2, (0, 0, 1)))
            z1 = app.snapshot().target[2]
            wait_until(lambda: app.snapshot().target[2] > z1 + 0.005, 10, "still rising")
            inp.send(state(3))
            time.sleep(0.1)
            z2 = app.snapshot().target[2]
            time.sleep(0.3)
            assert abs(app.snapshot().target[2] - z2) < 1e-4  # stopped
            assert app.inputs.malformed >= 1 and app.refused_inputs == refused
            t0 = app.sim.time
            wait_until(lambda: app.sim.time > t0 + 0.2, 10, "the session going on")
            inp.send(state(4, (0, 0, 1)))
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
    assert inputs.take(3) == (pytest.approx(np.zeros(3)), frozenset())
    clock.t += 5.0  # nothing held: the script sent nothing more, and that is not a stall
    inputs.take(3)
    pad = {"axes": [], "buttons": [False, True]}  # B: correction mode
    assert channel.receive(state(1, pad=pad))
    assert inputs.take(3)[1] == {Button.CORRECT}
    clock.t += STALE_AFTER_S + 0.1  # held through a stall: no press when it comes back
    assert inputs.take(3)[1] == frozenset()
    assert channel.receive(state(2, pad=pad))
    assert inputs.take(3)[1] == frozenset()
    assert channel.receive(state(3))
    inputs.take(3)
    assert channel.receive(state(4, pad=pad))
    assert inputs.take(3)[1] == {Button.CORRECT}


def test_a_resting_pads_drift_does_not_move_the_arm_and_a_push_does():
    from sct_sim.ui.app import TeleopApp

    app = TeleopApp()
    app.connect(1)
    channel = app.inputs.open()
    assert channel.receive(json.dumps({"pair": app.inputs.code_for(1)}))
    start = app.runtime.target.copy()
    drift = {"axes": [0.03, -0.04, 0.0, 0.02], "buttons": [False] * 17}
    assert channel.receive(state(1, pad=drift))
    for _ in range(50):
        app.step_once()
    np.testing.assert_array_equal(app.runtime.target, start)
    assert channel.receive(state(2, (0, 0, 1), pad=drift))  # U held as well: moves
    for _ in range(50):
        app.step_once()
    assert np.linalg.norm(app.runtime.target - start) > 0.3 * app.runtime.sct.v_max * 50 * 0.01
