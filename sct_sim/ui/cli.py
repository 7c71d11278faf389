"""``sct-sim teleop``: the browser teleop session (docs/design.md §1, §8).

Serves the page on http://127.0.0.1:8080 by default. viser itself would listen on every
interface (0.0.0.0); this command binds to loopback unless ``--host`` asks otherwise, and then
warns, because anyone who can reach the port can drive the session.

viser moves on to the next port when its port is taken, and keeps retrying an address it cannot
bind. A user who typed ``--port 8080`` must not find the page silently on 8081 (or a second
session serving beside the first), so the address is checked here first and the port viser
finally bound is checked after it starts. Only ``--port 0`` asks for any free port.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import errno
import signal
import socket
import sys
import time
from pathlib import Path

from sct_sim.devices import INPUT_KINDS, PRESETS, open_input
from sct_sim.errors import InvalidInputError
from sct_sim.sim import SCENARIOS

LOOPBACK = ("127.0.0.1", "localhost", "::1")
#: How long a host name may take to resolve before the command gives up, s.
RESOLVE_TIMEOUT_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from sct_sim.commands.argtypes import sct_file

    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument(
        "--sct", default=None, type=sct_file,
        help="SCT file to execute, or a shipped one by name; its skill must be the scenario's "
        "task (default: the task's shipped SCT, pick_cup or drink_cup)",
    )
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on")
    parser.add_argument("--port", type=int, default=8080, help="port (0: any free port)")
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


def serve(
    scenario: str = "cup-edge",
    sct_path: str | Path | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    device: str = "browser",
    profile: str | None = None,
):
    """Start the sim thread and the page; returns ``(server, app, page)``, all running.

    ``port=0`` picks a free port (``server.get_port()`` tells which). Stop with
    ``page.close(); app.stop(); server.stop()``.

    ``sct_path=None`` runs the shipped SCT of the scenario's task. ``device`` and ``profile``
    are ``--device`` and ``--profile`` (:func:`~sct_sim.devices.open_input`).

    Raises:
        InvalidInputError: Unknown scenario, an SCT of another skill than the scenario's task,
            or an address that cannot be listened on (:func:`check_address`).
        SctSimError: A bad profile, a device extra not installed, no device found.
    """
    if scenario not in SCENARIOS:
        raise InvalidInputError(
            f"unknown scenario {scenario!r}; valid scenarios: {', '.join(SCENARIOS)}"
        )
    from sct_sim.ui.app import TeleopApp

    steer, chosen = open_input(device, profile)  # before the server: errors are one line
    try:
        # Before binding: a wrong SCT is the first error.
        app = TeleopApp(scenario, sct_path, device=steer, profile=chosen)
        check_address(host, port)
    except BaseException:
        if steer is not None:
            steer.close()
        raise
    import viser

    server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:
        # Taken between the check and viser's bind: viser moved on to another port.
        server.stop()
        raise InvalidInputError(f"port {port} on {host} was taken while starting; try again")
    from sct_sim.ui.page import TeleopPage

    try:
        page = TeleopPage(server, app)
    except BaseException:
        server.stop()
        raise
    app.start()
    return server, app, page


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    server, app, page = serve(args.scenario, args.sct, args.host, args.port, args.device,
                              args.profile)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it like Ctrl+C does
    # Started from a non-interactive shell with `&`, a process inherits SIGINT ignored and
    # Python then never raises KeyboardInterrupt: a Ctrl+C (or kill -INT) must stop it anyway.
    signal.signal(signal.SIGINT, _interrupt)
    if args.host not in LOOPBACK:
        print(
            f"sct-sim teleop: warning: listening on {args.host}: anyone who can reach this "
            "address can drive the session",
            file=sys.stderr,
        )
    host = f"[{args.host}]" if ":" in args.host else args.host
    try:  # from the announcement on: a Ctrl+C that follows it at once must stop cleanly too
        print(f"sct-sim teleop: open http://{host}:{server.get_port()} (Ctrl+C to stop)",
              flush=True)
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:  # Ctrl+C is how a server is stopped: not an error
        print("sct-sim teleop: stopped", flush=True)
        return 0
    finally:
        page.close()
        app.stop()
        server.stop()
