"""Helpers the tests import (fixtures are in conftest.py, which no test imports)."""

import numpy as np

#: Seconds from opening the teleop page until its panel is usable (connected, buttons shown)
#: and until its scene is drawn, per tab opened by tests/test_ui_browser.py (headless
#: Chromium, software WebGL); conftest.py prints them in the summary.
PAGE_LOAD_S: dict[str, list[float]] = {"panel usable": [], "scene drawn": []}
#: What a 0.1 s tap on a hold button moved in the browser tests: (target cm, TCP cm, s held as
#: the server heard it).
TAP_CM: list[tuple[float, float, float]] = []
#: A held key in the browser tests (tests/test_ui_browser_input.py): (cm the target moved while
#: held, s held, cm it moved after the key-up).
KEY_CM: list[tuple[float, float, float]] = []


def follow_the_arrow(app, client, until, next_tick, ticks=4000):
    """A user who pushes the way the page's arrow points (the snapshot's direction of travel)
    until ``until(snapshot)``; ``next_tick()`` lets the session run one tick."""
    for _ in range(ticks):
        snap = app.snapshot()
        if until(snap):
            return snap
        u = np.zeros(3) if snap.travel_direction is None else snap.travel_direction
        app.set_command(client, u)
        next_tick()
    raise AssertionError(f"not reached in {ticks} ticks (notice {app.notice!r})")
