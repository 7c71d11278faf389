"""``sct-sim teleop``: the browser teleop session (docs/design.md §1, §8).

Serves the page on http://127.0.0.1:8080 by default. viser itself listens on a loopback port of
its own; the session's gateway (:mod:`sct_sim.ui.gateway`) listens where the user asked, on
loopback unless ``--host`` asks otherwise, and relays to viser what a browser may see. Bound
beyond loopback the session has a random token, printed once in the start URL, unless
``--no-token`` (which warns, as anyone who can reach the port could then drive the session).

A user who typed ``--port 8080`` must not find the page silently on 8081 (or a second session
serving beside the first): the address is checked here first, and a port taken between the
check and the gateway's bind is an error too. Only ``--port 0`` asks for any free port.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import errno
import io
import os
import signal
import socket
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from sct_sim.devices import INPUT_KINDS, PRESETS, open_input
from sct_sim.errors import InvalidInputError
from sct_sim.sim.scenarios import SCENARIOS, get_scenario
from sct_sim.ui.limits import MAX_BROWSERS, MAX_BROWSERS_LIMIT, MAX_RECORD_LIMIT_S, MAX_RECORD_S

# The session, viser and websockets are imported where they are used: ``--help`` needs none.
if TYPE_CHECKING:
    from sct_sim.ui.app import TeleopApp
    from sct_sim.ui.gateway import Gateway
    from sct_sim.ui.page import TeleopPage

#: The environment variable a token can be given in (out of ``ps``, unlike ``--token``).
TOKEN_ENV = "SCT_SIM_TOKEN"
#: How long a host name may take to resolve before the command gives up, s.
RESOLVE_TIMEOUT_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from sct_sim.commands.argtypes import float_in, int_in, sct_file

    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument(
        "--sct", default=None, type=sct_file,
        help="SCT file to execute, or a shipped one by name; its skill must be the scenario's "
        "task (default: the task's shipped SCT, pick_cup or drink_cup)",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on")
    parser.add_argument("--port", type=int, default=8080, help="port (0: any free port)")
    access = parser.add_mutually_exclusive_group()
    access.add_argument(
        "--token", type=_token, default=None,
        help=f"the token a browser must show (default: ${TOKEN_ENV} if set, which other users "
        "of this machine cannot read in the process list; else a random one when --host is "
        "not loopback, none on loopback)",
    )
    access.add_argument("--no-token", action="store_true",
                        help="no token, even beyond loopback (warns)")
    parser.add_argument("--max-browsers", type=int_in(1, MAX_BROWSERS_LIMIT),
                        default=MAX_BROWSERS, help="browsers connected at once")
    parser.add_argument(
        "--max-record-s", type=float_in(0.0, MAX_RECORD_LIMIT_S), default=MAX_RECORD_S,
        help="a recording stops taking samples after this many seconds (0.2 MB a second)",
    )
    parser.add_argument(
        "--device", default="browser", choices=INPUT_KINDS,
        help="what steers: the page's knob, buttons and keys (browser), or a device on this "
        "machine (needs the devices extra), which steers while a browser pilot is connected",
    )
    parser.add_argument(
        "--profile", default=None,
        help=f"input profile: a preset ({', '.join(PRESETS)}) or a JSON file (default: "
        "default for a device, none for the page)",
    )


def token_from_env(environ: Mapping[str, str] = os.environ) -> str | None:
    """The token in :data:`TOKEN_ENV`, checked, or None if it is not set.

    Raises:
        InvalidInputError: The variable is set to something that is not a token.
    """
    from sct_sim.ui.access import check_token

    text = environ.get(TOKEN_ENV)
    if text is None:
        return None
    try:
        return check_token(text)
    except InvalidInputError as exc:
        raise InvalidInputError(f"${TOKEN_ENV}: {exc}") from None


def _token(text: str) -> str:
    from sct_sim.ui.access import check_token

    try:
        return check_token(text)
    except InvalidInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def check_address(host: str, port: int) -> None:
    """Check that a server could listen on ``host:port`` now.

    Raises:
        InvalidInputError: The port is out of range, the host does not resolve (in
            :data:`RESOLVE_TIMEOUT_S`) or is not an address of this machine, or the port is in
            use. The message is one line.
    """
    if not 0 <= port <= 65535:
        raise InvalidInputError(f"port must be in 0..65535, got {port}")
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
    lookup = pool.submit(
        socket.getaddrinfo, host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
    )
    pool.shutdown(wait=False)  # a hung resolver must not keep the command waiting
    try:
        infos = lookup.result(timeout=RESOLVE_TIMEOUT_S)
    except concurrent.futures.TimeoutError:
        raise InvalidInputError(
            f"cannot listen on {host}: the name did not resolve in {RESOLVE_TIMEOUT_S:g} s"
        ) from None
    except (socket.gaierror, UnicodeError) as exc:
        raise InvalidInputError(f"cannot listen on {host}: {_reason(exc)}") from None
    for family, kind, proto, _, address in infos:
        with socket.socket(family, kind, proto) as sock:
            # The server sets SO_REUSEADDR too (asyncio on POSIX): a port held by a listener
            # still fails here, one in TIME_WAIT from a session just stopped does not.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                sock.bind(address)
            except OSError as exc:
                if exc.errno == errno.EADDRINUSE:
                    raise InvalidInputError(
                        f"port {port} on {host} is already in use (another sct-sim teleop?); "
                        "choose another with --port, or --port 0 for any free port"
                    ) from None
                raise InvalidInputError(
                    f"cannot listen on {host}:{port}: {_reason(exc)}"
                ) from None


def _reason(exc: BaseException) -> str:
    return (getattr(exc, "strerror", None) or str(exc)).rstrip(".")


class TeleopServer(NamedTuple):
    """A running teleop session: viser, the session logic, the page and the gateway before
    them. :attr:`url` is the address to open."""

    server: Any  # viser.ViserServer, on a loopback port of its own
    app: TeleopApp
    page: TeleopPage
    gateway: Gateway

    @property
    def url(self) -> str:
        return self.gateway.url

    def stop(self) -> None:
        """Stop everything, the gateway first: no browser reaches a session being taken down."""
        self.gateway.stop()
        self.page.close()
        self.app.stop()
        self.server.stop()


def session_token(host: str, token: str | None, no_token: bool) -> str | None:
    """The session's token: ``token`` if given, none with ``no_token`` or on loopback, else a
    new random one."""
    from sct_sim.ui.access import check_token, is_loopback, new_token

    if token is not None and no_token:
        raise InvalidInputError("--token and --no-token exclude each other")
    if token is not None:
        return check_token(token)
    return None if no_token or is_loopback(host) else new_token()


def serve(
    scenario: str = "cup-edge",
    sct_path: str | Path | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    token: str | None = None,
    no_token: bool = False,
    max_browsers: int = MAX_BROWSERS,
    max_record_s: float = MAX_RECORD_S,
    device: str = "browser",
    profile: str | None = None,
) -> TeleopServer:
    """Start the sim thread, the page and its gateway; returns the running :class:`TeleopServer`.

    ``port=0`` picks a free port (``served.gateway.get_port()`` tells which). Stop with
    ``served.stop()``. ``sct_path=None`` runs the shipped SCT of the scenario's task. The
    token is :func:`session_token`'s; ``device`` and ``profile`` are ``--device`` and
    ``--profile`` (:func:`~sct_sim.devices.open_input`).

    Raises:
        InvalidInputError: Unknown scenario, an SCT of another skill than the scenario's task,
            a malformed token, or an address that cannot be listened on
            (:func:`check_address`).
        SctSimError: A bad profile, a device extra not installed, no device found.
    """
    from sct_sim.ui.app import TeleopApp
    from sct_sim.ui.gateway import Gateway

    get_scenario(scenario)  # the one-line error for an unknown name, with "did you mean"
    # Before binding: a wrong SCT is the first error.
    steer, chosen = open_input(device, profile)  # before the server: errors are one line
    try:
        app = TeleopApp(scenario, sct_path, max_record_s=max_record_s, device=steer,
                        profile=chosen)
        secret = session_token(host, token, no_token)
        check_address(host, port)
    except BaseException:
        if steer is not None:
            steer.close()
        raise
    import viser

    from sct_sim.ui.page import TeleopPage

    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner names its own port
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        page = TeleopPage(server, app)
    except BaseException:
        server.stop()
        raise
    gateway = Gateway(host, port, server.get_port(), token=secret, max_browsers=max_browsers,
                      inputs=app.inputs)
    app.start()
    try:
        gateway.start()  # last: a browser never meets a session still being built
    except BaseException:
        page.close()
        app.stop()
        server.stop()
        raise
    return TeleopServer(server, app, page, gateway)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    from sct_sim.ui.access import is_loopback

    token = args.token if args.token is not None or args.no_token else token_from_env()
    served = serve(args.scenario, args.sct, args.host, args.port, token=token,
                   no_token=args.no_token, max_browsers=args.max_browsers,
                   max_record_s=args.max_record_s, device=args.device,
                   profile=args.profile)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it like Ctrl+C does
    # Started from a non-interactive shell with `&`, a process inherits SIGINT ignored and
    # Python then never raises KeyboardInterrupt: a Ctrl+C (or kill -INT) must stop it anyway.
    signal.signal(signal.SIGINT, _interrupt)
    if served.gateway.token is None and not is_loopback(args.host):
        print(f"sct-sim teleop: warning: listening on {args.host} without a token: anyone who "
              "can reach this address can drive the session", file=sys.stderr)
    elif args.no_token:
        print("sct-sim teleop: warning: --no-token: any program or user of this machine can "
              "drive the session", file=sys.stderr)
    try:  # from the announcement on: a Ctrl+C that follows it at once must stop cleanly too
        # The only place the token is shown: the address to open.
        print(f"sct-sim teleop: open {served.url} (Ctrl+C to stop)", flush=True)
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:  # Ctrl+C is how a server is stopped: not an error
        print("sct-sim teleop: stopped", flush=True)
        return 0
    finally:
        served.stop()
