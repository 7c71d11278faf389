"""The teleop session's front door: who may open the page, how many at once, how fast they may
send (docs/design.md §8).

viser has no hook to refuse a request, and it steers a robot arm for whoever connects first. So
viser listens on a port of its own on 127.0.0.1, and :class:`Gateway` listens where the user
asked and relays viser's HTTP responses and websocket messages unchanged, once a request has
passed these checks:

- **Token.** A session with a token (always, bound beyond loopback, unless ``--no-token``)
  answers 401 to a page or asset request without it and refuses the websocket upgrade (403).
  The first visit with ``?token=…`` gets the token in an HttpOnly, SameSite=Lax cookie named
  after the port (two sessions on one machine keep their own) and a redirect to the same
  address without it, so the token leaves the address bar and the browser's history. The token
  goes no further: it is taken out of what viser is sent, and nothing logs a request's address.
- **Host and Origin.** Bound to loopback, a request naming another host is refused (403): a
  page of another site whose name was rebound to 127.0.0.1 reaches the port, but its requests
  still name that site. A websocket from a page of another origin is refused at any address.
- **Browsers.** At most ``max_browsers`` websockets at once; the next browser's page is a 503
  saying why (its websocket, if it gets that far, a 503 too).
- **Requests.** Past the Host and Origin checks, one address may make :data:`REQUEST_RATE_HZ`
  requests (page files, websocket handshakes, token guesses) a second in bursts of
  :data:`REQUEST_BURST`; the rest get a 429 with a ``Retry-After``. A page load is about five
  requests (viser's client is one HTML file), so only a script opening connections in a loop,
  or guessing tokens, meets the limit; a foreign site's page is refused before it is counted.
- **Messages.** A browser may send :data:`MESSAGE_RATE_HZ` messages a second in bursts of up to
  :data:`MESSAGE_BURST`: the rest are dropped and counted, and one that sends at more than twice
  that rate for a second is disconnected (1008, policy violation). A message larger than
  :data:`MAX_MESSAGE_BYTES` closes its connection (1009, too big, by websockets); one viser
  could not read is dropped and counted, where viser itself would end the connection with a
  traceback, and so is a request to share the session through viser's public relay
  (:data:`REFUSED_MESSAGES`). A real browser stays well under the limits.

- **The page's input script.** viser has no way to add a script to its page, and its hotkeys
  send no key-up. So the gateway inserts one ``<script src="/sct_sim/input.js">`` into viser's
  index page and serves that file (:data:`INPUT_SCRIPT`) itself; the script sends held keys and
  the gamepad over a websocket of its own at :data:`INPUT_PATH`, which the gateway hands to the
  session's :class:`~sct_sim.ui.input_channel.InputChannels`. Both pass the same checks as
  everything else, and the channel's messages the same rate limit.

The gateway runs one asyncio loop in a thread of its own; :meth:`Gateway.stop` closes every
connection (1001, going away) and ends the thread.
"""

from __future__ import annotations

import asyncio
import errno
import gzip
import hmac
import http
import ipaddress
import logging
import secrets
import socket
import string
import threading
import time
import urllib.parse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from viser.infra import Message
from websockets.asyncio.client import ClientConnection, connect
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed, InvalidHandshake
from websockets.frames import CloseCode
from websockets.http11 import Request, Response
from websockets.typing import Subprotocol

from sct_sim.errors import InvalidInputError
from sct_sim.ui.input_channel import InputChannels

#: The page's input script: where the page asks for it, the file, and the tag that asks.
INPUT_SCRIPT_PATH = "/sct_sim/input.js"
INPUT_SCRIPT = Path(__file__).with_name("input.js")
INPUT_SCRIPT_TAG = f'<script src="{INPUT_SCRIPT_PATH}" defer></script>'.encode()
#: The input script's websocket.
INPUT_PATH = "/sct_sim/input"
#: The paths of viser's index page.
INDEX_PATHS = ("", "/", "/index.html")
#: The query parameter of the start URL that carries the token.
TOKEN_PARAM = "token"
#: Browsers connected at once, by default, and the most ``--max-browsers`` may allow.
MAX_BROWSERS = 8
MAX_BROWSERS_LIMIT = 64
#: Messages a browser may send per second, sustained, and in one burst. viser's client
#: throttles itself: a camera message per 20 ms, a widget's or a gizmo's (the knob's) per 50 ms,
#: and a held button repeats on the server; a browser sends at most ~100 a second.
MESSAGE_RATE_HZ = 200.0
MESSAGE_BURST = 400
#: Requests one remote address may make per second, sustained, and in one burst; how many
#: addresses' allowances are kept (idle ones, whose allowance is full again, are forgotten
#: first) and what a throttled request is told to wait, s.
REQUEST_RATE_HZ = 10.0
REQUEST_BURST = 60
MAX_TRACKED_ADDRESSES = 4096
RETRY_AFTER_S = 5
#: Largest message a browser may send. The page asks a browser for nothing bigger than a few
#: kilobytes (the first-frame render is 8 × 8 pixels).
MAX_MESSAGE_BYTES = 1 << 20
#: Characters a token may have (URL-safe without escaping, and safe in a cookie) and its length.
TOKEN_CHARS = frozenset(string.ascii_letters + string.digits + "-._~")
MAX_TOKEN_LENGTH = 256
#: How long viser may take to answer one relayed request or websocket handshake, s, and how
#: long a browser's request may take in all (websockets' opening handshake timeout).
UPSTREAM_TIMEOUT_S = 20.0
REQUEST_TIMEOUT_S = 30.0
#: How long stopping waits for the gateway's connections to close, s.
STOP_TIMEOUT_S = 10.0
#: Messages a browser may not send. viser's Share button asks viser to open a tunnel through
#: viser's public relay to its own port: the session would be reachable from the internet
#: past the gateway, by anyone with the link.
REFUSED_MESSAGES = frozenset({"ShareUrlRequest"})
#: Close codes a relay may not send on (they only describe a connection that ended badly).
_UNSENDABLE = {CloseCode.NO_STATUS_RCVD, CloseCode.ABNORMAL_CLOSURE, CloseCode.TLS_HANDSHAKE}
#: Headers of a viser response that are the gateway's own to send.
_HOP_HEADERS = {"connection", "server", "date", "keep-alive"}

log = logging.getLogger("sct_sim.ui.gateway")
#: websockets' own log. It reports, at error level, each client that sends something that is
#: not HTTP; the gateway counts what it refuses instead, so it keeps only critical messages.
_wire_log = logging.getLogger("sct_sim.ui.gateway.wire")
_wire_log.setLevel(logging.CRITICAL)


def is_loopback(host: str) -> bool:
    """True if ``host`` (a name or an address, IPv6 with or without brackets) is this machine's
    loopback: ``localhost``, 127.0.0.0/8 or ::1."""
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def reachable_host(host: str) -> str:
    """The host to put in the address to open: ``host`` itself, unless it is a wildcard
    (``0.0.0.0``, ``::``), which no browser can open from another machine; then this machine's
    outward address (the source address of a route to a public address; no packet is sent),
    or its name when it has no route."""
    name = host.strip().strip("[]")
    try:
        wildcard = ipaddress.ip_address(name).is_unspecified
    except ValueError:
        wildcard = name == ""
    if not wildcard:
        return host
    family, probe = ((socket.AF_INET6, "2001:db8::1") if ":" in name
                     else (socket.AF_INET, "192.0.2.1"))  # documentation ranges: never routed
    try:
        with socket.socket(family, socket.SOCK_DGRAM) as udp:
            udp.connect((probe, 9))
            return str(udp.getsockname()[0])
    except OSError:
        return socket.gethostname()


def check_token(text: str) -> str:
    """A token given by the user, checked: 1 to 256 characters of ``A-Z a-z 0-9 - . _ ~``.

    Raises:
        InvalidInputError: The token is empty, too long or has another character (it would
            need escaping in the URL and could not go into a cookie as it is).
    """
    if not 0 < len(text) <= MAX_TOKEN_LENGTH:
        raise InvalidInputError(
            f"a token has 1 to {MAX_TOKEN_LENGTH} characters, got {len(text)}")
    bad = sorted(set(text) - TOKEN_CHARS)
    if bad:
        raise InvalidInputError(
            f"a token may have letters, digits and - . _ ~ only, got {''.join(bad)!r}")
    return text


def new_token() -> str:
    """A random token: 32 URL-safe characters (192 bits) from :mod:`secrets`."""
    return secrets.token_urlsafe(24)


def message_type(message: str | bytes) -> str | None:
    """The type of a browser's message as viser reads it, or None if viser could not read it."""
    if not isinstance(message, bytes):  # viser's client sends binary msgpack only
        return None
    try:
        return type(Message.deserialize(message)).__name__
    except Exception:  # anything the decoder raises means viser would fail on it too
        return None


class MessageBudget:
    """A browser's message allowance: a token bucket of ``burst`` messages refilled at
    ``rate_hz``, and a count of what it dropped in the last second.

    Args:
        rate_hz: Messages per second, sustained.
        burst: Messages in one burst (the bucket's size).
        clock: Monotonic time source (tests pass their own).
    """

    def __init__(self, rate_hz: float, burst: int,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.rate_hz, self.burst, self.clock = float(rate_hz), int(burst), clock
        self._level = float(burst)
        self._at = self._window = clock()
        self._dropped_in_window = 0

    def admit(self) -> str:
        """What to do with the next message: ``"pass"``, ``"drop"`` (over the allowance) or
        ``"close"`` (more than ``rate_hz`` messages dropped within one second: the sender
        runs at more than twice the allowed rate)."""
        now = self.clock()
        self._level = min(self.burst, self._level + (now - self._at) * self.rate_hz)
        self._at = now
        if self._level >= 1.0 - 1e-9:  # (a refill of exactly one message, give or take)
            self._level -= 1.0
            return "pass"
        if now - self._window > 1.0:
            self._window, self._dropped_in_window = now, 0
        self._dropped_in_window += 1
        return "close" if self._dropped_in_window > self.rate_hz else "drop"

    def idle(self) -> bool:
        """True once the allowance has refilled: forgetting this sender changes nothing."""
        return self._level + (self.clock() - self._at) * self.rate_hz >= self.burst


@dataclass
class Counts:
    """What the gateway relayed, refused or dropped since it started (written by its loop
    only)."""

    relayed: int = 0  # browsers' messages relayed to viser
    refused: int = 0  # requests without a valid token (401, 403)
    throttled: int = 0  # requests over their address's rate (429)
    foreign: int = 0  # requests naming another host, websockets from another origin (403)
    full: int = 0  # browsers turned away at max_browsers (503)
    dropped: int = 0  # messages over a browser's rate, dropped
    malformed: int = 0  # messages viser could not read, dropped
    flooding: int = 0  # connections closed for their rate (1008)
    too_big: int = 0  # connections closed for a message over MAX_MESSAGE_BYTES (1009)
    refused_messages: int = 0  # messages of REFUSED_MESSAGES, dropped
    input_channels: int = 0  # input websockets accepted


class Gateway:
    """Listen on ``host:port`` and relay to viser on ``127.0.0.1:upstream_port``.

    Args:
        host: Where to listen (the user's ``--host``).
        port: Port to listen on; 0 for any free port.
        upstream_port: viser's port on 127.0.0.1.
        token: The token a browser must show, or None for none.
        max_browsers: Websockets relayed at once.
        rate_hz, burst: Each browser's message allowance (:class:`MessageBudget`).
        max_message_bytes: Largest message a browser may send.
        inputs: The session's input channels (None: the page is relayed without the input
            script, and its file and websocket are viser's 404).
        request_rate_hz, request_burst: Each remote address's request allowance.

    Attributes:
        counts: What was refused and dropped (:class:`Counts`).
        browsers: Websockets being relayed now.
    """

    def __init__(self, host: str, port: int, upstream_port: int, token: str | None = None,
                 max_browsers: int = MAX_BROWSERS, rate_hz: float = MESSAGE_RATE_HZ,
                 burst: int = MESSAGE_BURST,
                 max_message_bytes: int = MAX_MESSAGE_BYTES,
                 inputs: InputChannels | None = None,
                 request_rate_hz: float = REQUEST_RATE_HZ,
                 request_burst: int = REQUEST_BURST) -> None:
        self.host, self.port, self.upstream_port = host, port, upstream_port
        self.token = None if token is None else check_token(token)
        self.max_browsers, self.rate_hz, self.burst = max_browsers, rate_hz, burst
        self.max_message_bytes = max_message_bytes
        self.loopback = is_loopback(host)
        self.counts = Counts()
        self.browsers = 0
        self.inputs = inputs
        self.input_sockets = 0
        self.request_rate_hz, self.request_burst = request_rate_hz, request_burst
        self._requests: dict[str, MessageBudget] = {}  # by remote address
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: Exception | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Listen; returns once the port is bound.

        Raises:
            InvalidInputError: The address cannot be listened on (one line).
        """
        self._thread = threading.Thread(target=asyncio.run, args=(self._main(),),
                                        name="sct-sim-gateway", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            self._thread.join()
            exc, self._thread = self._error, None
            if not isinstance(exc, OSError):
                raise exc
            raise InvalidInputError(
                f"port {self.port} on {self.host} was taken while starting; try again"
                if exc.errno == errno.EADDRINUSE else
                f"cannot listen on {self.host}:{self.port}: {exc.strerror or exc}")

    def stop(self) -> None:
        """Close every connection (1001) and the port; returns once the loop has ended."""
        loop, stopping, thread = self._loop, self._stopping, self._thread
        if loop is not None and stopping is not None:
            try:
                loop.call_soon_threadsafe(stopping.set)
            except RuntimeError:  # the loop has already ended
                pass
        if thread is not None:
            thread.join(timeout=STOP_TIMEOUT_S)
        self._thread = None

    def get_port(self) -> int:
        """The port listened on (the free one picked, for ``port=0``)."""
        return self.port

    @property
    def url(self) -> str:
        """The address to open: with ``?token=…`` when the session has one."""
        shown = reachable_host(self.host)
        host = f"[{shown}]" if ":" in shown else shown
        base = f"http://{host}:{self.port}"
        return f"{base}/?{TOKEN_PARAM}={self.token}" if self.token else base

    @property
    def cookie_name(self) -> str:
        """The cookie that keeps a browser in; one per port, as cookies ignore ports."""
        return f"sct_sim_token_{self.port}"

    async def _main(self) -> None:
        self._loop, self._stopping = asyncio.get_running_loop(), asyncio.Event()
        try:
            server: Server = await serve(
                self._relay, self.host, self.port, process_request=self._admit,
                select_subprotocol=_viser_subprotocol, compression=None,  # as viser serves
                max_size=self.max_message_bytes, open_timeout=REQUEST_TIMEOUT_S,
                logger=_wire_log,
            )
            self.port = server.sockets[0].getsockname()[1]
        except Exception as exc:  # (start() raises it in the caller's thread)
            self._error = exc
            return
        finally:
            self._ready.set()
        await self._stopping.wait()
        server.close()  # closes each websocket with 1001; their relays then end
        await server.wait_closed()

    # ------------------------------------------------------------------ requests
    async def _admit(self, connection: ServerConnection, request: Request) -> Response | None:
        """Answer a request here (refused, redirected, or a page file relayed from viser), or
        None to accept a websocket for :meth:`_relay`."""
        parts = urllib.parse.urlsplit(request.path)
        query = urllib.parse.parse_qsl(parts.query, keep_blank_values=True)
        given = [value for key, value in query if key == TOKEN_PARAM]
        upgrade = request.headers.get("Upgrade", "").lower() == "websocket"
        if not self._host_allowed(request.headers.get("Host")):
            self.counts.foreign += 1
            return connection.respond(http.HTTPStatus.FORBIDDEN, (
                "sct-sim teleop listens on loopback and answers only to a loopback name "
                "(127.0.0.1, localhost)\n"))
        if upgrade and not _same_origin(request.headers):
            self.counts.foreign += 1
            return connection.respond(http.HTTPStatus.FORBIDDEN,
                                      "sct-sim teleop: a websocket from another site\n")
        # Charged after the Host and Origin checks: on loopback every local tab is 127.0.0.1,
        # and another site's page looping on the port must not use up the user's allowance.
        if not self._request_allowed(connection):
            self.counts.throttled += 1
            response = connection.respond(http.HTTPStatus.TOO_MANY_REQUESTS, (
                "sct-sim teleop: too many requests from this address; wait a few seconds\n"))
            response.headers["Retry-After"] = str(RETRY_AFTER_S)
            return response
        by_query = any(self._matches(value) for value in given)
        if self.token is not None and not (by_query or self._matches(self._cookie(request))):
            self.counts.refused += 1
            if upgrade:
                return connection.respond(http.HTTPStatus.FORBIDDEN,
                                          "sct-sim teleop: no valid token\n")
            return connection.respond(http.HTTPStatus.UNAUTHORIZED, (
                "sct-sim teleop: this session needs its token: open the address that "
                "`sct-sim teleop` printed when it started (it ends in ?token=...)\n"))
        if upgrade and parts.path == INPUT_PATH:
            if self.inputs is None:
                return connection.respond(http.HTTPStatus.NOT_FOUND, "no input channel\n")
            if self.input_sockets >= self.max_browsers:
                self.counts.full += 1
                return connection.respond(http.HTTPStatus.SERVICE_UNAVAILABLE, self._full_text())
            return None
        if upgrade:
            if self.browsers >= self.max_browsers:
                self.counts.full += 1
                return connection.respond(http.HTTPStatus.SERVICE_UNAVAILABLE, self._full_text())
            return None
        if given:  # the first visit: the token goes into a cookie and out of the address bar
            headers = Headers([("Location", _without_token(request.path)),
                               ("Cache-Control", "no-store"), ("Content-Length", "0")])
            if by_query:
                headers["Set-Cookie"] = (f"{self.cookie_name}={self.token}; Path=/; HttpOnly; "
                                         "SameSite=Lax")
            return Response(http.HTTPStatus.SEE_OTHER.value, "See Other", headers, b"")
        if parts.path in ("", "/", "/index.html") and self.browsers >= self.max_browsers:
            self.counts.full += 1
            body = (f"<!doctype html><title>sct-sim teleop: full</title><p>{self._full_text()}"
                    "</p>\n").encode()
            return Response(http.HTTPStatus.SERVICE_UNAVAILABLE.value, "Service Unavailable",
                            Headers([("Content-Type", "text/html; charset=utf-8"),
                                     ("Content-Length", str(len(body)))]), body)
        if parts.path == INPUT_SCRIPT_PATH and self.inputs is not None:
            body = INPUT_SCRIPT.read_bytes()
            return Response(http.HTTPStatus.OK.value, "OK", Headers([
                ("Content-Type", "application/javascript; charset=utf-8"),
                ("Content-Length", str(len(body))), ("Cache-Control", "no-cache")]), body)
        if parts.path in INDEX_PATHS and self.inputs is not None:
            headers = Headers([(k, v) for k, v in request.headers.raw_items()
                               if k.lower() != "accept-encoding"])  # to insert the tag
            return with_input_script(await self._fetch(_without_token(request.path), headers))
        return await self._fetch(_without_token(request.path), request.headers)

    def _request_allowed(self, connection: ServerConnection) -> bool:
        """Charge one request to the remote address's allowance (:data:`REQUEST_RATE_HZ`)."""
        peer = connection.remote_address
        address = str(peer[0]) if peer else ""
        budget = self._requests.get(address)
        if budget is None:
            if len(self._requests) >= MAX_TRACKED_ADDRESSES:
                self._requests = {a: b for a, b in self._requests.items() if not b.idle()}
                if len(self._requests) >= MAX_TRACKED_ADDRESSES:  # all busy: the oldest goes
                    del self._requests[next(iter(self._requests))]
            budget = self._requests[address] = MessageBudget(self.request_rate_hz,
                                                             self.request_burst)
        return budget.admit() == "pass"

    def _full_text(self) -> str:
        return (f"This teleop session already has {self.max_browsers} browsers connected "
                f"(--max-browsers {self.max_browsers}). Close one of them, then reload.")

    def _host_allowed(self, host: str | None) -> bool:
        if not self.loopback:  # reached by any of the machine's names; the token guards it
            return True
        if host is None:
            return False
        name = urllib.parse.urlsplit(f"//{host}").hostname
        return name is not None and is_loopback(name)

    def _matches(self, given: str | None) -> bool:
        return (self.token is not None and given is not None
                and hmac.compare_digest(given.encode(), self.token.encode()))

    def _cookie(self, request: Request) -> str | None:
        for header in request.headers.get_all("Cookie"):
            for item in header.split(";"):
                name, _, value = item.strip().partition("=")
                if name == self.cookie_name:
                    return value
        return None

    async def _fetch(self, path: str, headers: Headers) -> Response:
        """viser's answer to ``GET path`` with the browser's headers (but its cookies)."""
        try:
            return await asyncio.wait_for(self._get(path, headers), UPSTREAM_TIMEOUT_S)
        except (OSError, asyncio.TimeoutError, ValueError, asyncio.IncompleteReadError) as exc:
            log.error("the page server did not answer: %s", type(exc).__name__)
            body = b"sct-sim teleop: the page server did not answer\n"
            return Response(http.HTTPStatus.BAD_GATEWAY.value, "Bad Gateway",
                            Headers([("Content-Length", str(len(body)))]), body)

    async def _get(self, path: str, headers: Headers) -> Response:
        reader, writer = await asyncio.open_connection("127.0.0.1", self.upstream_port)
        try:
            lines = [f"GET {path} HTTP/1.1", f"Host: 127.0.0.1:{self.upstream_port}",
                     "Connection: close"]
            lines += [f"{name}: {value}" for name, value in headers.raw_items()
                      if name.lower() not in {"host", "connection", "cookie"}]
            writer.write(("\r\n".join(lines) + "\r\n\r\n").encode())
            await writer.drain()
            head = (await reader.readuntil(b"\r\n\r\n")).decode("latin-1").split("\r\n")
            _, status, reason = head[0].split(" ", 2)
            out = Headers()
            for line in head[1:]:
                name, sep, value = line.partition(":")
                if sep and name.strip().lower() not in _HOP_HEADERS:
                    out[name.strip()] = value.strip()
            length = out.get("Content-Length")
            body = await (reader.readexactly(int(length)) if length else reader.read())
            return Response(int(status), reason, out, body)
        finally:
            writer.close()

    # ------------------------------------------------------------------ websockets
    async def _relay(self, browser: ServerConnection) -> None:
        """Relay one browser's websocket to viser and back until either side closes (the
        input script's goes to :meth:`_input`)."""
        path = _without_token(browser.request.path if browser.request else "/")
        if urllib.parse.urlsplit(path).path == INPUT_PATH:
            await self._input(browser)
            return
        if self.browsers >= self.max_browsers:  # another handshake took the last place
            self.counts.full += 1
            await browser.close(CloseCode.TRY_AGAIN_LATER, "too many browsers")
            return
        self.browsers += 1
        try:
            try:
                upstream = await connect(
                    f"ws://127.0.0.1:{self.upstream_port}{path}",
                    subprotocols=[browser.subprotocol] if browser.subprotocol else None,
                    compression=None, max_size=None, ping_interval=None,
                    open_timeout=UPSTREAM_TIMEOUT_S, logger=_wire_log,
                )
            except (OSError, InvalidHandshake, asyncio.TimeoutError) as exc:
                log.error("the page server refused a websocket: %s", type(exc).__name__)
                await browser.close(CloseCode.INTERNAL_ERROR, "the page server did not answer")
                return
            async with upstream:
                await self._pump(browser, upstream)
        finally:
            self.browsers -= 1

    async def _pump(self, browser: ServerConnection, upstream: ClientConnection) -> None:
        tasks = [asyncio.create_task(self._inbound(browser, upstream)),
                 asyncio.create_task(self._outbound(upstream, browser))]
        done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for task in pending:
            task.cancel()
        await asyncio.gather(*pending, return_exceptions=True)
        for task in done:
            exc = task.exception()
            if exc is not None and not isinstance(exc, ConnectionClosed):
                log.error("gateway relay error: %s", type(exc).__name__, exc_info=exc)
        sent = browser.protocol.close_sent
        if sent is not None and sent.code == CloseCode.MESSAGE_TOO_BIG:
            self.counts.too_big += 1
        code = upstream.close_code
        if code is not None and code not in _UNSENDABLE:  # viser ended it: say why
            await browser.close(code, upstream.close_reason or "")
        else:
            await browser.close()

    async def _inbound(self, browser: ServerConnection, upstream: ClientConnection) -> None:
        budget = MessageBudget(self.rate_hz, self.burst)
        async for message in browser:
            verdict = budget.admit()
            if verdict == "close":
                self.counts.dropped += 1
                self.counts.flooding += 1
                log.warning("a browser sent more than %g messages/s: disconnected",
                            2 * self.rate_hz)
                await browser.close(CloseCode.POLICY_VIOLATION, "message rate limit")
                return
            kind = message_type(message) if verdict == "pass" else None
            if verdict == "drop":
                self.counts.dropped += 1
            elif kind is None:
                self.counts.malformed += 1
            elif kind in REFUSED_MESSAGES:
                self.counts.refused_messages += 1
            else:
                self.counts.relayed += 1
                await upstream.send(message)

    async def _input(self, browser: ServerConnection) -> None:
        """The page script's input websocket: its messages go to the session's channels."""
        assert self.inputs is not None
        channel = self.inputs.open()
        self.input_sockets += 1
        self.counts.input_channels += 1
        budget = MessageBudget(self.rate_hz, self.burst)
        try:
            async for message in browser:
                verdict = budget.admit()
                if verdict == "close":
                    self.counts.flooding += 1
                    await browser.close(CloseCode.POLICY_VIOLATION, "message rate limit")
                    return
                if verdict == "drop":
                    self.counts.dropped += 1
                elif not channel.receive(message):
                    await browser.close(CloseCode.POLICY_VIOLATION, "not paired")
                    return
        except ConnectionClosed:
            pass
        finally:
            channel.close()
            self.input_sockets -= 1
            sent = browser.protocol.close_sent
            if sent is not None and sent.code == CloseCode.MESSAGE_TOO_BIG:
                self.counts.too_big += 1

    async def _outbound(self, upstream: ClientConnection, browser: ServerConnection) -> None:
        async for message in upstream:
            await browser.send(message)


def with_input_script(response: Response) -> Response:
    """viser's index page with the input script's tag before ``</head>`` (a gzipped one is
    unpacked first); any other response as it is."""
    if response.status_code != 200 or not response.headers.get(
            "Content-Type", "").startswith("text/html"):
        return response
    body = response.body
    if response.headers.get("Content-Encoding", "identity") == "gzip":
        body = gzip.decompress(body)
    at = body.rfind(b"</head>")
    if at < 0:
        log.warning("viser's index page has no </head>: the input script is left out")
        return response
    body = body[:at] + INPUT_SCRIPT_TAG + body[at:]
    headers = Headers([(k, v) for k, v in response.headers.raw_items()
                       if k.lower() not in {"content-length", "content-encoding"}])
    headers["Content-Length"] = str(len(body))
    return Response(response.status_code, response.reason_phrase, headers, body)


def _viser_subprotocol(connection: ServerConnection,
                       offered: Sequence[Subprotocol]) -> Subprotocol | None:
    """viser's rule: the client's ``viser-v<version>`` (viser checks the version itself)."""
    return next((p for p in offered if p.startswith("viser-v")), None)


def _same_origin(headers: Headers) -> bool:
    """True if a websocket comes from a page of the address it asks (or from no page)."""
    origin = headers.get("Origin")
    if origin is None:  # not a browser: a program that could as well send any Origin
        return True
    host = headers.get("Host")
    if host is None:
        return False
    page = urllib.parse.urlsplit(origin)
    asked = urllib.parse.urlsplit(f"//{host}")
    default = {"http": 80, "https": 443}.get(page.scheme)
    try:
        return (default is not None and page.hostname == asked.hostname
                and (page.port or default) == (asked.port or default))
    except ValueError:  # a port that is not a number
        return False


def _without_token(path: str) -> str:
    """``path`` with the token's query parameter taken out (the rest kept as it was)."""
    parts = urllib.parse.urlsplit(path)
    kept = [item for item in parts.query.split("&")
            if item and urllib.parse.unquote_plus(item.partition("=")[0]) != TOKEN_PARAM]
    return (parts.path or "/") + ("?" + "&".join(kept) if kept else "")
