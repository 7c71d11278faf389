"""The teleop session's gateway (sct_sim/ui/gateway.py), with real HTTP and websocket requests:
the token and its cookie, Host and Origin, the browser limit, the message limits, and the
console command as a user starts and stops it."""

import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import textwrap
import threading
import time
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import msgspec
import pytest
from helpers import (
    TOKEN,
    connect_pilot,
    encode,
    get,
    refused_with,
    viser_protocol,
    wait_until,
    ws,
)
from viser import _messages as messages
from websockets.exceptions import ConnectionClosed, InvalidStatus

from sct_sim.errors import InvalidInputError
from sct_sim.ui.access import check_token, is_loopback, reachable_host
from sct_sim.ui.cli import TOKEN_ENV, token_from_env
from sct_sim.ui.gateway import Gateway, message_type
from sct_sim.ui.limits import MESSAGE_RATE_HZ, MessageBudget, RequestBudgets, requester

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def gateway(viser_port, request):
    """A gateway on a free loopback port (keyword arguments: the test's indirect parameter)."""
    g = Gateway("127.0.0.1", 0, viser_port, **getattr(request, "param", {}))
    g.start()
    yield g
    g.stop()


def test_loopback_names_and_tokens():
    assert all(map(is_loopback, ["127.0.0.1", "127.3.2.1", "localhost", "::1", "[::1]"]))
    assert not any(map(is_loopback, ["0.0.0.0", "::", "10.0.0.1", "example.org", ""]))
    assert check_token("a.b_c~d-9" * 2) == "a.b_c~d-9" * 2
    assert check_token("x" * 16) == "x" * 16 and check_token("x" * 256) == "x" * 256
    for bad in ["", "x", "x" * 15, "x" * 257, "a b" * 8, "a;b" * 8, "a=b" * 8, "é" * 16,
                12345678901234567890, b"x" * 16, None]:
        with pytest.raises(InvalidInputError):
            check_token(bad)


@pytest.mark.parametrize("gateway", [{"request_rate_hz": 2.0, "request_burst": 4}],
                         indirect=True)
def test_an_address_over_its_request_rate_is_told_to_wait(gateway):
    port = gateway.get_port()
    assert [get(port)[0] for _ in range(4)] == [200] * 4  # the burst
    status, headers, body = get(port)
    assert status == 429 and headers["Retry-After"] == "5" and b"too many requests" in body
    with pytest.raises(InvalidStatus, match="429"):
        ws(port).close()  # a websocket handshake is a request like any other
    assert gateway.counts.throttled == 2
    time.sleep(0.6)  # one request's worth of allowance back
    assert get(port)[0] == 200


@pytest.mark.parametrize("gateway", [{"request_rate_hz": 0.01, "request_burst": 4}],
                         indirect=True)
def test_another_sites_page_cannot_use_up_the_users_allowance(gateway):
    # Refused before it is counted: on loopback every tab is 127.0.0.1, and another site's page
    # looping on the port would otherwise leave the user's own page a 429.
    port = gateway.get_port()
    for _ in range(10):
        with pytest.raises(InvalidStatus, match="403"):
            ws(port, additional_headers={"Origin": "https://elsewhere.example"}).close()
    assert [get(port)[0] for _ in range(4)] == [200] * 4 and gateway.counts.throttled == 0


def test_the_request_allowances_forget_idle_addresses_first(monkeypatch):
    import sct_sim.ui.limits as limits

    monkeypatch.setattr(limits, "MAX_TRACKED_ADDRESSES", 3)
    budgets = RequestBudgets(rate_hz=1000.0, burst=2)
    for address in ["10.0.0.1", "10.0.0.2", "10.0.0.3"]:
        assert budgets.admit(address) and budgets.admit(address)
    time.sleep(0.01)  # all three refill: idle
    assert budgets.admit("10.0.0.4")
    assert list(budgets._budgets) == ["10.0.0.4"]  # the idle ones were forgotten, not the new one


def test_an_ipv6_hosts_64_shares_one_request_allowance():
    """A host given an IPv6 /64 may send from any address in it: the allowance is the /64's,
    an IPv4 address's (also mapped into IPv6) its own."""
    assert requester("2001:db8:1:2::1") == requester("2001:db8:1:2:ffff::9") == "2001:db8:1:2::/64"
    assert requester("2001:db8:1:3::1") != requester("2001:db8:1:2::1")
    assert requester("::ffff:10.0.0.7") == requester("10.0.0.7") == "10.0.0.7"
    assert requester("fe80::1%eth0") == "fe80::/64"
    assert requester("") == "" and requester("not an address") == "not an address"
    budgets = RequestBudgets(rate_hz=1e-9, burst=3)
    assert all(budgets.admit(f"2001:db8::{k:x}") for k in range(3))
    assert not budgets.admit("2001:db8::ffff")  # the same /64: over its allowance
    assert budgets.admit("2001:db8:0:1::1")  # the next /64 has its own


def test_a_wildcard_host_is_shown_as_an_address_of_this_machine():
    for host in ["127.0.0.1", "::1", "10.1.2.3", "example.org"]:
        assert reachable_host(host) == host
    for wildcard, family in [("0.0.0.0", socket.AF_INET), ("", socket.AF_INET)]:
        shown = reachable_host(wildcard)
        assert shown not in ("0.0.0.0", "")
        if shown != socket.gethostname():  # an address: this machine can listen on it
            with socket.socket(family, socket.SOCK_STREAM) as s:
                s.bind((shown, 0))
    assert Gateway("0.0.0.0", 8080, 1).url == f"http://{reachable_host('0.0.0.0')}:8080"


def test_a_token_from_the_environment_is_checked_and_named_in_its_error():
    assert token_from_env({}) is None
    assert token_from_env({TOKEN_ENV: TOKEN}) == TOKEN
    with pytest.raises(InvalidInputError, match=r"^\$SCT_SIM_TOKEN: a token has"):
        token_from_env({TOKEN_ENV: ""})


def test_the_budget_drops_over_its_rate_and_closes_a_flood():
    now = [0.0]
    budget = MessageBudget(rate_hz=8, burst=4, clock=lambda: now[0])
    assert [budget.admit() for _ in range(4)] == ["pass"] * 4  # the burst
    assert budget.admit() == "drop"
    now[0] += 0.125  # one message's worth of refill
    assert [budget.admit(), budget.admit()] == ["pass", "drop"]
    now[0] += 10.0  # a pause refills the burst, never more
    assert [budget.admit() for _ in range(5)] == ["pass"] * 4 + ["drop"]
    # At the allowed rate nothing is dropped, however long it goes on.
    for _ in range(100):
        now[0] += 0.125
        assert budget.admit() == "pass"
    # More than rate_hz drops within a second: a flood.
    verdicts = [budget.admit() for _ in range(20)]
    assert verdicts[:8] == ["drop"] * 8 and verdicts[8] == "close"


def test_loopback_without_token_relays_the_page_and_its_websocket(gateway, viser_port):
    assert gateway.url == f"http://127.0.0.1:{gateway.get_port()}"
    status, _, page = get(gateway.get_port())
    direct = get(viser_port)
    assert status == 200 and page == direct[2] and b"<html" in page.lower()
    with ws(gateway.get_port()) as conn:  # viser's first message arrives through the relay
        assert isinstance(conn.recv(timeout=30), bytes)
        assert gateway.browsers == 1
    assert get(gateway.get_port(), "/no/such/file")[0] == 404  # viser's answer, relayed


def test_loopback_refuses_another_host_and_a_foreign_origin(gateway):
    port = gateway.get_port()
    # DNS rebinding: a site's name resolved to 127.0.0.1, its requests still name the site.
    assert get(port, headers={"Host": f"attacker.example:{port}"})[0] == 403
    assert get(port, headers={"Host": f"localhost:{port}"})[0] == 200
    refused_with(403, port, additional_headers={"Origin": "http://attacker.example"})
    refused_with(403, port, additional_headers={"Origin": f"http://127.0.0.1:{port + 1}"})
    with ws(port, additional_headers={"Origin": f"http://127.0.0.1:{port}"}) as conn:
        conn.recv(timeout=30)
    assert gateway.counts.foreign == 3


@pytest.mark.parametrize("gateway", [{"token": TOKEN}], indirect=True)
def test_a_token_session_refuses_everything_without_it(gateway):
    port, name = gateway.get_port(), gateway.cookie_name
    assert gateway.url == f"http://127.0.0.1:{port}/?token={TOKEN}"
    for path in ["/", "/index.html", "/assets/index.js", "/?token=wrong", f"/?token={TOKEN}x"]:
        status, _, body = get(port, path)
        assert status == 401 and TOKEN.encode() not in body and b"<html" not in body
    assert get(port, headers={"Cookie": f"{name}=wrong"})[0] == 401
    assert get(port, headers={"Cookie": f"sct_sim_token_{port + 1}={TOKEN}"})[0] == 401
    refused_with(403, port)
    refused_with(403, port, "/?token=wrong")
    refused_with(403, port, additional_headers={"Cookie": f"{name}=wrong"})
    assert gateway.counts.refused == 10 and gateway.browsers == 0


@pytest.mark.parametrize("gateway", [{"token": TOKEN}], indirect=True)
def test_the_first_visit_sets_a_cookie_and_takes_the_token_out_of_the_address(gateway):
    port, name = gateway.get_port(), gateway.cookie_name
    status, headers, _ = get(port, f"/?darkMode&token={TOKEN}&x=1")
    assert status == 303 and headers["Location"] == "/?darkMode&x=1"
    cookie = headers["Set-Cookie"]
    assert cookie.startswith(f"{name}={TOKEN};") and name.endswith(str(port))
    assert {"HttpOnly", "SameSite=Lax", "Path=/"} <= {p.strip() for p in cookie.split(";")}
    jar = {"Cookie": f"other=1; {name}={TOKEN}"}
    status, _, page = get(port, headers=jar)
    assert status == 200 and b"<html" in page.lower()
    with ws(port, additional_headers=jar) as conn:  # the page's websocket carries the cookie
        conn.recv(timeout=30)
    with ws(port, f"/?token={TOKEN}") as conn:  # a program may show the token itself
        conn.recv(timeout=30)


@pytest.mark.parametrize("gateway", [{"max_browsers": 2}], indirect=True)
def test_the_browser_after_the_last_place_is_told_why(gateway):
    port = gateway.get_port()
    first, second = ws(port), ws(port)
    try:
        first.recv(timeout=30)
        second.recv(timeout=30)
        status, headers, body = get(port)
        assert status == 503 and headers["Content-Type"].startswith("text/html")
        assert b"already has 2 browsers connected (--max-browsers 2)" in body
        assert get(port, "/assets/x.js")[0] == 404  # a page's files still load: only its
        refused_with(503, port)  # page and its websocket are refused
    finally:
        first.close()
    deadline = time.monotonic() + 10
    while gateway.browsers > 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert get(port)[0] == 200  # a place is free again
    second.close()
    assert gateway.counts.full == 2


def test_the_relay_forwards_neither_token_nor_cookies():
    seen = []

    class Upstream(BaseHTTPRequestHandler):
        def do_GET(self):
            seen.append((self.path, dict(self.headers)))
            body = b"upstream says hi"
            self.send_response(200)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("X-Upstream", "yes")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    upstream = ThreadingHTTPServer(("127.0.0.1", 0), Upstream)
    threading.Thread(target=upstream.serve_forever, daemon=True).start()
    g = Gateway("127.0.0.1", 0, upstream.server_address[1], token=TOKEN)
    g.start()
    try:
        jar = {"Cookie": f"{g.cookie_name}={TOKEN}", "Accept-Encoding": "gzip"}
        status, headers, body = get(g.get_port(), "/a/b.js?v=2", jar)
        assert (status, body, headers["X-Upstream"]) == (200, b"upstream says hi", "yes")
        path, sent = seen[0]
        assert path == "/a/b.js?v=2" and sent["Accept-Encoding"] == "gzip"
        assert "Cookie" not in sent and TOKEN not in json.dumps(seen)
    finally:
        g.stop()
        upstream.shutdown()
        upstream.server_close()
    # viser gone: a 502 with one line, not a hang.
    g = Gateway("127.0.0.1", 0, upstream.server_address[1])
    g.start()
    try:
        assert get(g.get_port())[0] == 502
    finally:
        g.stop()


def test_a_taken_port_is_a_one_line_error(gateway, viser_port):
    taken = f"port {gateway.get_port()} on 127.0.0.1 was taken"
    with pytest.raises(InvalidInputError, match=taken):
        Gateway("127.0.0.1", gateway.get_port(), viser_port).start()


def test_stopping_closes_the_websockets_and_ends_the_thread(viser_port):
    g = Gateway("127.0.0.1", 0, viser_port)
    g.start()
    conn = ws(g.get_port())
    conn.recv(timeout=30)
    thread = g._thread
    g.stop()
    with pytest.raises(ConnectionClosed) as info:
        while True:
            conn.recv(timeout=30)
    assert info.value.rcvd.code == 1001  # going away
    assert not thread.is_alive()
    with pytest.raises(OSError):
        get(g.get_port())
    g.stop()  # twice is harmless


# ---------------------------------------------------------------------- a served session
def knob_message(name, cid, z):
    """The browser dragging its knob ``z`` m above its anchor."""
    from sct_sim.ui.page import KNOB_ANCHOR

    return encode(messages.TransformControlsUpdateMessage(
        name=name, wxyz=(1.0, 0.0, 0.0, 0.0), position=tuple(KNOB_ANCHOR + [0.0, 0.0, z]),
        owner=str(cid)))


def test_malformed_huge_and_share_messages_are_dropped_and_the_session_goes_on(session):
    app, counts = session.app, session.gateway.counts
    conn, cid, knob = connect_pilot(session)
    try:
        assert app.pilot == cid
        before = (counts.malformed, counts.refused_messages)
        conn.send("a text frame")
        conn.send(b"\x00\x01 not msgpack")
        conn.send(json.dumps({"type": "NoSuchMessage"}).encode())
        conn.send(msgspec.msgpack.encode({"type": "NoSuchMessage"}))
        conn.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
        conn.send(knob_message(knob, cid, 0.05))  # a real one gets through after them all
        wait_until(lambda: float(app._knob[2]) == pytest.approx(0.5), 30.0, "the knob command")
        assert (counts.malformed - before[0], counts.refused_messages - before[1]) == (4, 1)
        assert cid in app.clients  # still connected: viser never saw the bad ones
        conn.send(knob_message(knob, cid, 0.0))
        wait_until(lambda: float(app._knob[2]) == 0.0, 30.0, what="the knob at rest")
        conn.send(b"\x00" * (2 << 20))  # larger than MAX_MESSAGE_BYTES: closed with 1009
        wait_until(lambda: conn.protocol.close_rcvd is not None, 30.0, what="the close")
        assert conn.protocol.close_rcvd.code == 1009 and counts.too_big >= 1
        wait_until(lambda: cid not in app.clients, 30.0, what="the client to leave")
    finally:
        conn.close()
    other, second, _ = connect_pilot(session)  # the session goes on
    other.close()
    assert second != cid


FLOODER = textwrap.dedent("""
    import json, sys, time
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect
    url, protocol, message, rate, seconds = sys.argv[1:6]
    message, rate, seconds = bytes.fromhex(message), float(rate), float(seconds)
    sent, code = 0, None
    with connect(url, subprotocols=[protocol], open_timeout=30) as conn:
        time.sleep(3.0)  # viser sends a new connection the scene: not part of the flood
        print("flooding", flush=True)
        start = time.monotonic()
        end = start + seconds
        try:
            while time.monotonic() < end:
                conn.send(message)
                sent += 1
                if rate > 0:
                    time.sleep(max(0.0, start + sent / rate - time.monotonic()))
        except ConnectionClosed as exc:
            code = exc.rcvd.code if exc.rcvd else None
    print(json.dumps({"sent": sent, "code": code}))
""")


def flood(session, knob, cid, rate, seconds):
    """Flood the session's gateway with knob messages from another process, as a browser on
    another machine would: {"sent", "code"} and the sim's pace meanwhile."""
    proc = subprocess.Popen(
        [sys.executable, "-c", FLOODER, session.url.replace("http", "ws"), viser_protocol(),
         knob_message(knob, cid, 0.02).hex(), str(rate), str(seconds)],
        stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "flooding"
    sim_pace = pace(session.app, lambda: proc.poll() is None)
    out, _ = proc.communicate(timeout=60)
    return json.loads(out), sim_pace


def pace(app, going, window_s=0.5):
    """The sim's pace (sim s per wall s) while ``going()``: the median over windows of
    ``window_s``, so that a moment's load from another process on the machine does not count."""
    paces = []
    while going() or not paces:
        t0, s0 = time.monotonic(), app.sim.time
        time.sleep(window_s)
        paces.append((app.sim.time - s0) / (time.monotonic() - t0))
    return statistics.median(paces)


@pytest.mark.slow
def test_a_flood_of_knob_messages_does_not_slow_the_simulation(session):
    """A flood at full speed is cut off (1008); one at twice the allowed rate is thinned to
    it for as long as it lasts. Either way the sim keeps the pace it has without a flood."""
    app, counts = session.app, session.gateway.counts
    conn, cid, knob = connect_pilot(session)
    try:
        end = time.monotonic() + 3.0
        quiet = pace(app, lambda: time.monotonic() < end)
        dropped = counts.dropped
        result, fast = flood(session, knob, cid, rate=0, seconds=4.0)
        assert result["code"] == 1008 and counts.flooding >= 1
        assert counts.dropped - dropped > MESSAGE_RATE_HZ
        dropped = counts.dropped
        result, steady = flood(session, knob, cid, rate=1.8 * MESSAGE_RATE_HZ, seconds=4.0)
        assert result["code"] is None  # thinned, not cut off
        assert counts.dropped - dropped > 0.5 * MESSAGE_RATE_HZ
        print(f"sim pace (sim s per wall s): quiet {quiet:.2f}; full-speed flood {fast:.2f}, "
              f"at 1.8x the rate {steady:.2f}")
        assert fast >= 0.8 * quiet and steady >= 0.8 * quiet
        assert cid in app.clients and app.pilot == cid  # the browser kept steering
    finally:
        conn.close()


# ---------------------------------------------------------------------- the console command
def start_teleop(*flags, **environ):
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1", **environ}
    proc = subprocess.Popen(
        [sys.executable, "-m", "sct_sim.cli", "teleop", "--port", "0", *flags],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline()
    assert "sct-sim teleop: open http://" in line, line + proc.stderr.read()
    return proc, line.split("open ", 1)[1].split(" ", 1)[0]


def port_of(url):
    return urllib.parse.urlsplit(url).port


def stop_teleop(proc, how=signal.SIGTERM):
    proc.send_signal(how)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    return out, err


@pytest.mark.slow
def test_the_command_beyond_loopback_prints_its_token_once_and_enforces_it():
    proc, url = start_teleop("--host", "0.0.0.0")
    try:
        # The address printed is one another machine can open: not the wildcard.
        assert url.startswith(f"http://{reachable_host('0.0.0.0')}:") and "/?token=" in url
        assert "0.0.0.0" not in url
        port, token = port_of(url), url.split("token=")[1]
        assert len(token) >= 32
        assert get(port)[0] == 401
        status, headers, _ = get(port, f"/?token={token}")
        assert status == 303 and headers["Location"] == "/"
        cookie = headers["Set-Cookie"].split(";")[0]
        assert get(port, headers={"Cookie": cookie})[0] == 200
    finally:
        out, err = stop_teleop(proc, signal.SIGINT)
    assert "stopped" in out and token not in out and token not in err  # printed once, above
    assert "warning" not in err


@pytest.mark.slow
def test_the_command_on_loopback_opens_as_the_readme_says_and_warns_without_a_token():
    proc, url = start_teleop()
    try:
        assert "token" not in url and get(port_of(url))[0] == 200
    finally:
        _, err = stop_teleop(proc)
    assert err.strip() == ""
    proc, url = start_teleop("--host", "0.0.0.0", "--no-token", "--max-browsers", "1")
    try:
        port = port_of(url)
        assert "token" not in url and get(port)[0] == 200
        with ws(port) as conn:
            conn.recv(timeout=30)
            assert get(port)[0] == 503
    finally:
        _, err = stop_teleop(proc)
    assert "without a token: anyone who can reach this address" in err
    proc, url = start_teleop("--token", TOKEN)
    try:
        assert url.startswith("http://127.0.0.1:") and url.endswith(f"/?token={TOKEN}")
        assert get(port_of(url))[0] == 401
    finally:
        stop_teleop(proc)
    # The same token from the environment: the session has it, the process list does not.
    proc, url = start_teleop(SCT_SIM_TOKEN=TOKEN)
    try:
        assert url.endswith(f"/?token={TOKEN}") and get(port_of(url))[0] == 401
        assert TOKEN not in Path(f"/proc/{proc.pid}/cmdline").read_text()
    finally:
        stop_teleop(proc)
    proc, url = start_teleop("--no-token", SCT_SIM_TOKEN=TOKEN)  # the flag wins
    try:
        assert "token" not in url and get(port_of(url))[0] == 200
    finally:
        stop_teleop(proc)


@pytest.mark.parametrize("flags, message", [
    (["--token", "a b" * 8], "argument --token: a token may have letters"),
    (["--token", ""], "argument --token: a token has 16 to 256 characters, got 0"),
    (["--token", "x"], "argument --token: a token has 16 to 256 characters, got 1"),
    (["--token", "x" * 16, "--no-token"], "not allowed with argument --token"),
    (["--max-browsers", "0"], "argument --max-browsers: expected an integer in [1, 64]"),
    (["--max-record-s", "1e9"], "argument --max-record-s: expected a number in (0, 3600]"),
])
def test_bad_flags_are_one_line_errors(flags, message, capsys):
    from sct_sim.cli import main

    with pytest.raises(SystemExit) as info:
        main(["teleop", *flags])
    err = capsys.readouterr().err
    assert info.value.code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_message_types_are_viser_s():
    assert message_type(msgspec.msgpack.encode({"type": "ShareUrlRequest"})) == "ShareUrlRequest"
    assert message_type(msgspec.msgpack.encode({"type": "Nope"})) is None
    assert message_type("text") is None


@pytest.mark.browser
@pytest.mark.skipif(not Path("/usr/bin/chromium").exists(), reason="/usr/bin/chromium is missing")
def test_chromium_opens_a_token_session_from_its_start_url_and_nothing_else():
    """The page's websocket is opened by a web worker: it must carry the cookie too."""
    from playwright.sync_api import sync_playwright

    from sct_sim.ui import serve
    from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS, TIMEOUT_MS

    served = serve(port=0, token=TOKEN)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS,
                                        headless=True)
            stranger = browser.new_page()
            response = stranger.goto(served.url.split("?")[0])
            assert response.status == 401 and "needs its token" in stranger.content()
            tab = browser.new_page()
            tab.goto(served.url)
            tab.get_by_role("button", name="Grasp / next").wait_for(timeout=TIMEOUT_MS)
            wait_until(lambda: len(served.app.clients) == 1, 30.0, what="the browser to connect")
            assert "token" not in tab.url  # out of the address bar (and the history)
            assert tab.evaluate("document.cookie") == ""  # HttpOnly: no script reads it
            browser.close()
        assert served.gateway.counts.refused >= 1  # the page (and its favicon)
    finally:
        served.stop()
