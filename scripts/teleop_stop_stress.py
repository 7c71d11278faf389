"""Start and stop ``sct-sim teleop`` under load, again and again, and count the clean exits.

    python scripts/teleop_stop_stress.py [--cycles 100] [--browser-every 1] [--seed 0]

Each cycle starts the real console command (``python -m sct_sim.cli teleop``, as a new
process) on a loopback port and, once it has printed its address, keeps it busy for a random
0.5-4 s: a websocket client of this script takes viser's scene and pose stream through the
gateway, and every ``--browser-every``-th cycle a headless Chromium tab also loads the page,
draws it with software WebGL and presses the +z hotkey, so the sim thread drives the arm. Then
the cycle sends SIGINT or SIGTERM (alternately) and waits up to 60 s for the exit. A clean exit
is status 0 with "stopped" printed; anything else (a signal such as SIGSEGV, another status, a
hang) is counted by kind and its log kept.

Needs /usr/bin/chromium and playwright (the test extra). Prints one line per cycle and a summary;
exit status 1 if any exit was not clean.
"""

from __future__ import annotations

import argparse
import collections
import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from websockets.exceptions import ConnectionClosed, InvalidHandshake
from websockets.sync.client import connect

from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS

REPO = Path(__file__).resolve().parents[1]

#: How long one session may take to start, to get a browser connected, and to exit, s.
START_TIMEOUT_S = 180.0
CONNECT_TIMEOUT_S = 90.0
EXIT_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start(port: int, log: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "sct_sim.cli", "teleop", "--port", str(port)],
        stdout=log.open("w"), stderr=subprocess.STDOUT, env=env)


def wait_for_address(proc: subprocess.Popen, log: Path) -> bool:
    end = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < end:
        if "sct-sim teleop: open http://" in log.read_text():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.2)
    return False


def watch(port: int) -> None:
    """Take what viser sends, through the gateway, until the session ends."""
    import viser

    try:
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                     open_timeout=30) as conn:
            for _ in conn:
                pass
    except (OSError, ConnectionClosed, InvalidHandshake, TimeoutError):
        pass  # the session stopped


def outcome(code: int | None, text: str) -> str:
    if code is None:
        return "hung"
    if code == 0 and "sct-sim teleop: stopped" in text:
        return "clean"
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"status {code}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=int, default=100, help="start/stop cycles (1-10000)")
    parser.add_argument("--browser-every", type=int, default=1,
                        help="a browser drives every k-th cycle (1-10000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the delays")
    parser.add_argument("--logs", default="out/teleop_stop_stress",
                        help="folder for the logs of exits that were not clean")
    args = parser.parse_args(argv)
    for flag, value in (("--cycles", args.cycles), ("--browser-every", args.browser_every)):
        if not 1 <= value <= 10000:
            parser.error(f"{flag} must be in 1..10000, got {value}")
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import sync_playwright

    rng = random.Random(args.seed)
    port, logs = free_port(), Path(args.logs)
    logs.mkdir(parents=True, exist_ok=True)
    counts: collections.Counter[str] = collections.Counter()
    connected = 0
    started = time.monotonic()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        tab = browser.new_context(viewport={"width": 800, "height": 600}).new_page()
        for cycle in range(args.cycles):
            log = logs / f"cycle{cycle:04d}.log"
            proc = start(port, log)
            how = signal.SIGINT if cycle % 2 == 0 else signal.SIGTERM
            busy = False
            if wait_for_address(proc, log):
                threading.Thread(target=watch, args=(port,), daemon=True).start()
                end = time.monotonic() + rng.uniform(0.5, 4.0)
                try:
                    if cycle % args.browser_every == 0:
                        # Loaded anew: a page left from the last session could show its panel
                        # before its websocket has reconnected.
                        tab.goto(f"http://127.0.0.1:{port}", timeout=CONNECT_TIMEOUT_S * 1000)
                        button = tab.get_by_role("button", name="Grasp / next")
                        button.wait_for(timeout=CONNECT_TIMEOUT_S * 1000)
                        busy, connected = True, connected + 1
                        end = time.monotonic() + rng.uniform(0.5, 4.0)
                        while time.monotonic() < end:
                            tab.keyboard.press("u", delay=200)  # +z, held 0.2 s
                            time.sleep(0.1)
                except PlaywrightError:
                    pass  # stop it all the same; the line says no browser drove it
                time.sleep(max(0.0, end - time.monotonic()))
            proc.send_signal(how)
            try:
                code: int | None = proc.wait(timeout=EXIT_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                code = None
                proc.kill()
                proc.wait()
            kind = outcome(code, log.read_text())
            counts[kind] += 1
            if kind == "clean":
                log.unlink()
            print(f"cycle {cycle + 1}/{args.cycles}: {how.name}, "
                  f"{'browser driving' if busy else 'websocket only'}: {kind}", flush=True)
        browser.close()
    minutes = (time.monotonic() - started) / 60
    load = os.getloadavg()[0]
    print(f"{counts['clean']}/{args.cycles} clean exits ({dict(counts)}); a browser drove "
          f"{connected} of them; {minutes:.1f} min, load average {load:.1f}")
    return 0 if counts["clean"] == args.cycles else 1


if __name__ == "__main__":
    sys.exit(main())
