"""Make the README picture of the teleop page (docs/teleop.png) in headless Chromium.

Starts the page in-process on a free loopback port, opens it, drives the arm up and forward,
enters correction mode and bends the constraint upward (as a user would with the "+z up"
button), then saves a screenshot once the page has drawn the bent constraint.

    MUJOCO_GL=egl python scripts/screenshot_teleop.py [--out docs/teleop.png]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

from sct_sim.fileio import PNG_FILE, check_outputs
from sct_sim.ui import serve
from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS, TIMEOUT_MS, canvas_drawn

# The software-WebGL warning toast would cover the scene.
HIDE_TOASTS = ".mantine-Notification-root { display: none !important; }"
#: Resolves after this many animation frames: viser applies the messages it received, and
#: draws, in animation frames.
FRAMES = "(n) => new Promise(done => { const f = () => --n ? requestAnimationFrame(f) : done(); " \
    "requestAnimationFrame(f); })"


def wait_for(cond, what: str) -> None:
    end = time.monotonic() + TIMEOUT_MS / 1000
    while not cond():
        if time.monotonic() > end:
            raise SystemExit(f"screenshot_teleop: timed out waiting for {what}")
        time.sleep(0.1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/teleop.png")
    parser.add_argument("--push-s", type=float, default=3.2, help="seconds of '+z up' pushing")
    args = parser.parse_args()
    check_outputs([("--out", args.out, PNG_FILE)])
    from playwright.sync_api import sync_playwright

    server, app, page, gateway = serve(port=0)
    try:
        with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
                viewport={"width": 1600, "height": 900},
            )
            tab = ctx.new_page()
            tab.goto(gateway.url)
            tab.get_by_role("button", name="Grasp / next").wait_for(timeout=120_000)
            tab.add_style_tag(content=HIDE_TOASTS)
            pilot = app.pilot
            for u, seconds in (([0.0, 0.0, 1.0], 2.0), ([1.0, 0.0, 0.3], 1.0)):
                app.set_command(pilot, np.array(u))  # up out of the rest pose, then forward
                time.sleep(seconds)
            app.toggle_correction(pilot)
            app.set_command(pilot, np.array([0.0, 0.0, 1.0]))
            time.sleep(args.push_s)
            app.set_command(pilot, np.zeros(3))  # (the arm holds still in correction mode)
            wait_for(lambda: page.drawn_geometry == app.geometry_version, "the bent constraint")
            wait_for(lambda: canvas_drawn(tab), "the scene to be drawn")
            tab.evaluate(FRAMES, 3)  # the bent constraint's message arrived and was drawn
            raw = Path(args.out).with_suffix(".raw.png")
            tab.screenshot(path=str(raw))
            ctx.close()
    finally:
        gateway.stop()
        page.close()
        app.stop()
        server.stop()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # A 256-colour palette keeps the picture well under the README's 400 KB budget.
    Image.open(raw).convert("RGB").quantize(256, dither=Image.Dither.NONE).save(out, optimize=True)
    raw.unlink()
    print(f"wrote {out} ({out.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
