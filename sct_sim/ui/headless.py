"""The teleop page in headless Chromium: how it is launched, and whether its 3-D view is drawn.

One home for what the browser tests (``tests/test_ui_browser.py``) and the scripts that drive
the page (``scripts/page_startup.py``, ``screenshot_teleop.py``, ``soak.py``) share. The page
is driven through playwright, which only the test extra installs, so nothing here imports it:
the functions take a playwright ``Page`` (a browser tab) as it is.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

#: Debian's Chromium (no browser download: CI installs the ``chromium`` package).
CHROMIUM = "/usr/bin/chromium"
#: Flags for a headless Chromium in a container: no sandbox, no GPU (software WebGL), and none
#: of the background traffic a first run starts.
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
#: How long a wait on the page may take, ms: software WebGL on a loaded machine draws the first
#: frame in tens of seconds.
TIMEOUT_MS = 90_000

#: The largest canvas's box (viser has other, empty canvases).
LARGEST_CANVAS = """() => {
  const boxes = [...document.querySelectorAll("canvas")].map(c => c.getBoundingClientRect());
  const box = boxes.sort((a, b) => b.width * b.height - a.width * a.height)[0];
  return box ? {x: box.x, y: box.y, width: box.width, height: box.height} : null;
}"""
#: The 3-D view's box, and the points of a grid over it (every ``step`` CSS px, relative to the
#: box) where a canvas is on top: not the panel, a notice or a label over the view.
VIEW_POINTS = """(step) => {
  const r = (""" + LARGEST_CANVAS + """)();
  if (!r) return null;
  const points = [];
  for (let y = step / 2; y < r.height; y += step)
    for (let x = step / 2; x < r.width; x += step)
      if (document.elementFromPoint(r.x + x, r.y + y) instanceof HTMLCanvasElement)
        points.push([Math.floor(x), Math.floor(y)]);
  return {box: r, points};
}"""


def view_pixels(tab: Any, view: dict[str, Any] | None = None) -> np.ndarray | None:
    """The RGB values (N × 3) of the 3-D view where nothing covers it (the panel, a notice or a
    label would pass for a scene), from a page screenshot; None while there is no view. Pass
    ``view`` (VIEW_POINTS' result) to sample the same points in two screenshots. CSS pixels
    index the screenshot: a browser with a device pixel ratio of 1."""
    from PIL import Image

    if view is None:
        view = tab.evaluate(VIEW_POINTS, 7)
    if view is None or min(view["box"]["width"], view["box"]["height"]) < 100:
        return None
    # A page screenshot clipped to the canvas: an element screenshot would first wait for the
    # canvas to be "stable", which a loaded machine may not grant for a long time.
    png = tab.screenshot(clip=view["box"], timeout=TIMEOUT_MS)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)
    x, y = np.array(view["points"], dtype=int).reshape(-1, 2).T
    inside = (x < img.shape[1]) & (y < img.shape[0])
    return img[y[inside], x[inside]]


def canvas_drawn(tab: Any) -> bool:
    """True once the 3-D view shows a rendered scene, not a blank or uniform canvas."""
    seen = view_pixels(tab)
    if seen is None or len(seen) < 100:
        return False
    colors = {tuple(c) for c in seen.astype(int) // 8}
    return bool(seen.std(axis=0).max() > 15.0 and len(colors) > 50)
