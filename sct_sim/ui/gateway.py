"""The teleop session's front door (docs/design.md §8).

viser has no hook to refuse a request, and it steers a robot arm for whoever connects first. So
viser listens on a port of its own on 127.0.0.1, and :class:`Gateway` listens where the user
asked and relays viser's HTTP responses and websocket messages unchanged, once a request has
passed the checks of :mod:`sct_sim.ui.access` (the token; Host and Origin) and within the limits
of :mod:`sct_sim.ui.limits` (browsers at once, requests per address, messages per browser). A
message viser could not read is dropped and counted, where viser itself would end the
connection with a traceback, and so is a request to share the session through viser's public
relay (:data:`REFUSED_MESSAGES`).

The gateway also serves the page's input script (:mod:`sct_sim.ui.input_script`) and hands its
websocket to the session's :class:`~sct_sim.ui.input_channel.InputChannels`; both pass the same
checks as everything else, and the channel's messages the same rate limit.

The gateway runs one asyncio loop in a thread of its own; :meth:`Gateway.stop` closes every
connection (1001, going away) and ends the thread.
"""

from __future__ import annotations

import asyncio
import errno
import http
import logging
import threading
import urllib.parse
from collections.abc import Sequence
from dataclasses import dataclass

from viser.infra import Message
from websockets.asyncio.client import ClientConnection, connect
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed, InvalidHandshake
from websockets.frames import CloseCode
from websockets.http11 import Request, Response
from websockets.typing import Subprotocol

from sct_sim.errors import InvalidInputError
from sct_sim.ui.access import (
    TOKEN_PARAM,
    check_token,
    cookie,
    is_loopback,
    names_loopback,
    reachable_host,
    same_origin,
    token_redirect,
    tokens_match,
    without_token,
)
from sct_sim.ui.input_channel import InputChannels
from sct_sim.ui.input_script import (
    INDEX_PATHS,
    INPUT_PATH,
    INPUT_SCRIPT_PATH,
    script_response,
    with_input_script,
)
from sct_sim.ui.limits import (
    MAX_BROWSERS,
    MAX_MESSAGE_BYTES,
    MESSAGE_BURST,
    MESSAGE_RATE_HZ,
    REQUEST_BURST,
    REQUEST_RATE_HZ,
    RETRY_AFTER_S,
    MessageBudget,
    RequestBudgets,
)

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


def message_type(message: str | bytes) -> str | None:
    """The type of a browser's message as viser reads it, or None if viser could not read it."""
    if not isinstance(message, bytes):  # viser's client sends binary msgpack only
        return None
    try:
        return type(Message.deserialize(message)).__name__
    except Exception:  # anything the decoder raises means viser would fail on it too
        return None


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
        self._requests = RequestBudgets(request_rate_hz, request_burst)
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
        # Bound beyond loopback it is reached by any of the machine's names; the token
        # guards it.
        if self.loopback and not names_loopback(request.headers.get("Host")):
            self.counts.foreign += 1
            return connection.respond(http.HTTPStatus.FORBIDDEN, (
                "sct-sim teleop listens on loopback and answers only to a loopback name "
                "(127.0.0.1, localhost)\n"))
        if upgrade and not same_origin(request.headers):
            self.counts.foreign += 1
            return connection.respond(http.HTTPStatus.FORBIDDEN,
                                      "sct-sim teleop: a websocket from another site\n")
        # Charged after the Host and Origin checks: on loopback every local tab is 127.0.0.1,
        # and another site's page looping on the port must not use up the user's allowance.
        peer = connection.remote_address
        if not self._requests.admit(str(peer[0]) if peer else ""):
            self.counts.throttled += 1
            response = connection.respond(http.HTTPStatus.TOO_MANY_REQUESTS, (
                "sct-sim teleop: too many requests from this address; wait a few seconds\n"))
            response.headers["Retry-After"] = str(RETRY_AFTER_S)
            return response
        by_query = any(tokens_match(self.token, value) for value in given)
        if self.token is not None and not (
                by_query or tokens_match(self.token, cookie(request, self.cookie_name))):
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
            return token_redirect(request.path, self.cookie_name if by_query else None,
                                  self.token)
        if parts.path in ("", "/", "/index.html") and self.browsers >= self.max_browsers:
            self.counts.full += 1
            body = (f"<!doctype html><title>sct-sim teleop: full</title><p>{self._full_text()}"
                    "</p>\n").encode()
            return Response(http.HTTPStatus.SERVICE_UNAVAILABLE.value, "Service Unavailable",
                            Headers([("Content-Type", "text/html; charset=utf-8"),
                                     ("Content-Length", str(len(body)))]), body)
        if parts.path == INPUT_SCRIPT_PATH and self.inputs is not None:
            return script_response()
        if parts.path in INDEX_PATHS and self.inputs is not None:
            headers = Headers([(k, v) for k, v in request.headers.raw_items()
                               if k.lower() != "accept-encoding"])  # to insert the tag
            return with_input_script(await self._fetch(without_token(request.path), headers))
        return await self._fetch(without_token(request.path), request.headers)

    def _full_text(self) -> str:
        return (f"This teleop session already has {self.max_browsers} browsers connected "
                f"(--max-browsers {self.max_browsers}). Close one of them, then reload.")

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
        path = without_token(browser.request.path if browser.request else "/")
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


def _viser_subprotocol(connection: ServerConnection,
                       offered: Sequence[Subprotocol]) -> Subprotocol | None:
    """viser's rule: the client's ``viser-v<version>`` (viser checks the version itself)."""
    return next((p for p in offered if p.startswith("viser-v")), None)
