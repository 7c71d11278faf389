"""How long the teleop page takes to become usable in headless Chromium, per lighting choice.

    python scripts/page_startup.py [--tabs 2] [--lighting shipped defaults environment-map]

Serves the page (``sct_sim.ui.serve``), then opens ``--tabs`` fresh browsers one after the other
for each lighting and prints, per tab, the seconds from ``goto`` until the panel's buttons are
shown (*panel usable*) and until the 3-D view shows a rendered scene (*scene drawn*, the check
the browser tests use). Lightings: ``shipped`` (what the page does: default lights without
shadows, no environment map), ``defaults`` (viser's lights with their cascaded shadows),
``environment-map`` (shipped plus mjviser's HDR environment map). Needs /usr/bin/chromium and
playwright; headless Chromium renders with software WebGL (SwiftShader), so the figures are
those of a machine without a GPU. The load average is printed beside them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_ui_browser import ARGS, CHROMIUM, TIMEOUT_MS, canvas_drawn  # noqa: E402

LIGHTINGS = ("shipped", "defaults", "environment-map")


def measure(lighting: str, tabs: int) -> list[tuple[float, float]]:
    from playwright.sync_api import sync_playwright

    from sct_sim.ui import serve

    server, app, page = serve(port=0)
    try:
        if lighting == "defaults":
            server.scene.configure_default_lights(enabled=True, cast_shadow=True)
        elif lighting == "environment-map":
            server.scene.configure_environment_map("warehouse")
        url = f"http://127.0.0.1:{server.get_port()}"
        times = []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
            for _ in range(tabs):
                ctx = browser.new_context(viewport={"width": 800, "height": 600})
                tab = ctx.new_page()
                start = time.monotonic()
                tab.goto(url)
                tab.get_by_role("button", name="Grasp / next state").wait_for(timeout=TIMEOUT_MS)
                panel = time.monotonic() - start
                while not canvas_drawn(tab):
                    if time.monotonic() - start > TIMEOUT_MS / 1000:
                        raise TimeoutError(f"{lighting}: the scene was not drawn")
                times.append((panel, time.monotonic() - start))
                ctx.close()
            browser.close()
        return times
    finally:
        page.close()
        app.stop()
        server.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tabs", type=int, default=2, help="fresh browsers per lighting")
    parser.add_argument("--lighting", nargs="+", choices=LIGHTINGS, default=list(LIGHTINGS))
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    print(f"load average before: {os.getloadavg()[0]:.1f}")
    print(f"{'lighting':<16} {'panel usable, s':>16} {'scene drawn, s':>15}")
    for lighting in args.lighting:
        times = measure(lighting, args.tabs)
        panel = ", ".join(f"{p:.1f}" for p, _ in times)
        drawn = ", ".join(f"{d:.1f}" for _, d in times)
        med = statistics.median(d for _, d in times)
        print(f"{lighting:<16} {panel:>16} {drawn:>15}   (median drawn {med:.1f})")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
