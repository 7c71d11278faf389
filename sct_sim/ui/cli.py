"""``sct-sim teleop``: the browser teleop session (DESIGN §1, §7).

Serves the page on http://127.0.0.1:8080 by default. viser itself would listen on every
interface (0.0.0.0); this command binds to loopback unless ``--host`` asks otherwise, and then
warns, because anyone who can reach the port can drive the session.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sct_sim.errors import InvalidInputError
from sct_sim.sim import SCENARIOS

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from sct_sim.ui.app import DEFAULT_SCT

    parser.add_argument("--scenario", default="cup-edge", help=f"one of {', '.join(SCENARIOS)}")
    parser.add_argument("--sct", default=str(DEFAULT_SCT), help="SCT file to execute")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on")
    parser.add_argument("--port", type=int, default=8080, help="port (0: any free port)")


def serve(
    scenario: str = "cup-edge",
    sct_path: str | Path | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    environment_map: bool = True,
):
    """Start the sim thread and the page; returns ``(server, app, page)``, all running.

    Stop with ``page.close(); app.stop(); server.stop()``.
    """
    import viser

    from sct_sim.ui.app import DEFAULT_SCT, TeleopApp
    from sct_sim.ui.page import TeleopPage

    if not 0 <= port <= 65535:
        raise InvalidInputError(f"--port must be in 0..65535, got {port}")
    if scenario not in SCENARIOS:
        raise InvalidInputError(
            f"unknown scenario {scenario!r}; valid scenarios: {', '.join(SCENARIOS)}"
        )
    app = TeleopApp(scenario, DEFAULT_SCT if sct_path is None else sct_path)
    server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        page = TeleopPage(server, app, environment_map=environment_map)
    except BaseException:
        server.stop()
        raise
    app.start()
    return server, app, page


def run(args: argparse.Namespace) -> int:
    import time

    if args.host not in LOOPBACK:
        print(
            f"sct-sim teleop: warning: listening on {args.host}: anyone who can reach this "
            "address can drive the session",
            file=sys.stderr,
        )
    server, app, page = serve(args.scenario, args.sct, args.host, args.port)
    host = f"[{args.host}]" if ":" in args.host else args.host
    print(f"sct-sim teleop: open http://{host}:{server.get_port()} (Ctrl+C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    finally:
        page.close()
        app.stop()
        server.stop()
