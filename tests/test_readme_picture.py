"""The README picture (docs/teleop.png) is made by its script, in a headless Chromium of its own.

A module of its own: the script serves its own session and opens its own browser, so no other
module's session and browser stay open beside it (an open tab and its sim take CPU even at
rest).
"""

from pathlib import Path

import numpy as np
import pytest
from helpers import browser_tests

pytestmark = browser_tests()


@pytest.mark.slow
def test_the_readme_picture_is_made_by_its_script_and_shows_a_red_cup(tmp_path):
    """scripts/screenshot_teleop.py remakes docs/teleop.png (it waited for a button label the
    page no longer had); the cup in it is red, as the page draws it."""
    import subprocess
    import sys

    from PIL import Image

    out = tmp_path / "teleop.png"
    script = Path(__file__).resolve().parents[1] / "scripts" / "screenshot_teleop.py"
    # A shorter push than the picture's (3.2 s): any bend shows the path drawn over the scene.
    done = subprocess.run([sys.executable, str(script), "--out", str(out), "--push-s", "1.0"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    view = np.asarray(Image.open(out).convert("RGB")).astype(int)[:, :1150]  # left of the panel
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    # The cup's side is ~4000 px of it; the red sphere, the knob's x arrow and the cup's rim
    # (all that was red when the side drew black) ~2200.
    assert ((r > 110) & (r > 2.5 * g) & (r > 2.5 * b)).sum() > 4000
