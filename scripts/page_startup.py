"""How long the teleop page takes to become usable in headless Chromium, and how fast it draws.

    python scripts/page_startup.py [--tabs 2] [--variant shipped scene-first shadows
                                              environment-map trimesh-capsules]

Serves the page (``sct_sim.ui.serve``), then opens ``--tabs`` fresh browsers one after the other
for each variant and prints, per tab, the seconds from ``goto`` until the panel's buttons are
shown (*panel usable*) and until the 3-D view shows a rendered scene where nothing covers it
(*scene drawn*, the check the browser tests use), then the median time between two frames
while the arm moves (*driving frame*: the pilot's command is +z for a moment).

Variants: ``shipped`` (what the page does: the scene shown to a browser once it has drawn its
panel, default lights without shadows, no environment map, capsules at ``CAPSULE_COUNT``),
``scene-first`` (shipped, but the scene sent visible and no first-frame handshake, so a
browser draws the scene before its panel, as the page did before),
``shadows`` (viser's lights with their cascaded shadows), ``environment-map`` (shipped plus
mjviser's HDR environment map), ``trimesh-capsules`` (shipped, but capsules at trimesh's
default tessellation, as mjviser alone sends them).

Needs /usr/bin/chromium and playwright; headless Chromium renders with software WebGL
(SwiftShader), so the figures are those of a machine without a GPU. The load average is
printed beside them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import time

import numpy as np

from sct_sim.ui.headless import CHROMIUM, CHROMIUM_ARGS, TIMEOUT_MS, canvas_drawn

VARIANTS = ("shipped", "scene-first", "shadows", "environment-map", "trimesh-capsules")
#: Frame stamps of ten animation frames, read in the page.
FRAME_STAMPS = """() => new Promise(done => {
    const stamps = [];
    const frame = t => {
        stamps.push(t);
        stamps.length < 10 ? requestAnimationFrame(frame) : done(stamps);
    };
    requestAnimationFrame(frame);
})"""


def driving_frame_ms(tab, app) -> float:
    """Median ms between two frames while the pilot's command moves the arm up."""
    pilot = app.snapshot().pilot
    app.set_command(pilot, np.array([0.0, 0.0, 1.0]))
    try:
        time.sleep(0.5)  # the first poses reach the browser
        stamps = tab.evaluate(FRAME_STAMPS)
    finally:
        app.set_command(pilot, np.zeros(3))
    app.reset(pilot)
    return statistics.median(b - a for a, b in zip(stamps, stamps[1:]))


def measure(variant: str, tabs: int) -> list[tuple[float, float, float]]:
    from playwright.sync_api import sync_playwright

    import sct_sim.ui.page as page_module
    import sct_sim.ui.scene as scene_module
    from sct_sim.ui import serve

    show_scene = page_module.TeleopPage._show_scene_when_drawn
    coarse = scene_module.coarse_capsules  # patched where the scene's build looks it up
    if variant == "trimesh-capsules":
        scene_module.coarse_capsules = contextlib.nullcontext
    try:
        server, app, page, gateway = serve(port=0)
    finally:
        scene_module.coarse_capsules = coarse
    if variant == "scene-first":  # no first-frame handshake (its capture would draw the scene)
        page_module.TeleopPage._show_scene_when_drawn = lambda self, client: None
    try:
        if variant == "shadows":
            server.scene.configure_default_lights(enabled=True, cast_shadow=True)
        elif variant == "scene-first":
            server.scene.set_global_visibility(True)
        elif variant == "environment-map":
            server.scene.configure_environment_map("warehouse")
        url = gateway.url
        times = []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS,
                                         headless=True)
            for _ in range(tabs):
                ctx = browser.new_context(viewport={"width": 800, "height": 600})
                tab = ctx.new_page()
                start = time.monotonic()
                tab.goto(url)
                tab.get_by_role("button", name="Grasp / next").wait_for(timeout=TIMEOUT_MS)
                panel = time.monotonic() - start
                while not canvas_drawn(tab):
                    if time.monotonic() - start > TIMEOUT_MS / 1000:
                        raise TimeoutError(f"{variant}: the scene was not drawn")
                    time.sleep(0.05)  # each check takes a screenshot, which costs a frame
                drawn = time.monotonic() - start
                times.append((panel, drawn, driving_frame_ms(tab, app)))
                ctx.close()
            browser.close()
        return times
    finally:
        page_module.TeleopPage._show_scene_when_drawn = show_scene
        gateway.stop()
        page.close()
        app.stop()
        server.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tabs", type=int, default=2, help="fresh browsers per variant")
    parser.add_argument("--variant", nargs="+", choices=VARIANTS, default=list(VARIANTS),
                        help="what the page draws (see the module docstring)")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    print(f"load average before: {os.getloadavg()[0]:.1f}")
    print(f"{'variant':<17} {'panel usable, s':<26} {'scene drawn, s':<26} driving frame, ms")
    for variant in args.variant:
        times = measure(variant, args.tabs)
        panel = ", ".join(f"{p:.1f}" for p, _, _ in times)
        drawn = ", ".join(f"{d:.1f}" for _, d, _ in times)
        frame = ", ".join(f"{f:.0f}" for _, _, f in times)
        print(f"{variant:<17} {panel:<26} {drawn:<26} {frame}", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
