"""The session's threads: the sim thread's schedule and the rate-limited error log
(docs/design.md §8)."""

from __future__ import annotations

import logging
import threading
import time
import traceback
from collections.abc import Callable

from sct_sim.ui.files import reason

#: How long stopping waits for the sim (or redraw) thread to finish its tick, s. Generous: on
#: a loaded machine a tick can take a second, and exiting while a thread is still inside
#: MuJoCo or numpy can crash the interpreter at shutdown.
STOP_TIMEOUT_S = 30.0
#: If the sim thread falls this far behind the wall clock it stops trying to catch up, s.
MAX_LAG_S = 0.25
#: A repeating error is summarised in one line at most this often, s (its traceback is logged
#: once): a persistent tick error must not print a traceback 100 times a second.
ERROR_PERIOD_S = 10.0

log = logging.getLogger("sct_sim.ui")


def pace(deadline: float, now: float, dt: float) -> tuple[float, float]:
    """The sim thread's schedule after a tick that was due at ``deadline``: (the next tick's
    deadline, seconds to wait for it). Ahead of the wall clock it waits; behind it by up to
    MAX_LAG_S it keeps the schedule and runs on without waiting, so the ticks catch up; further
    behind (a slow machine) it restarts the schedule from ``now`` instead of racing."""
    deadline += dt
    if deadline - now < -MAX_LAG_S:
        return now, 0.0
    return deadline, max(deadline - now, 0.0)


class ErrorLog:
    """Log the first traceback of each kind of error, then one line per period while it repeats.

    A kind is the exception type and the line it was raised at. Safe to call from any thread.

    Args:
        what: What failed, the start of every line ("simulation error", "page error").
        period_s: Least time between two lines about the same kind.
        clock: Monotonic time source (tests pass their own).
    """

    def __init__(self, what: str, period_s: float = ERROR_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.what, self.period_s, self.clock = what, period_s, clock
        self._lock = threading.Lock()
        self._seen: dict[tuple[str, str, int], list[float]] = {}  # kind -> [last line, repeats]
        self.count = 0  # errors reported in all

    def report(self, exc: BaseException) -> None:
        frames = traceback.extract_tb(exc.__traceback__)
        where = (frames[-1].filename, frames[-1].lineno or 0) if frames else ("", 0)
        key = (type(exc).__name__, *where)
        now = self.clock()
        text = f"{type(exc).__name__}: {reason(exc)}"
        with self._lock:
            self.count += 1
            entry = self._seen.get(key)
            if entry is None:
                self._seen[key] = [now, 0]
                repeats = -1
            else:
                entry[1] += 1
                if now - entry[0] < self.period_s:
                    return
                repeats, entry[0], entry[1] = int(entry[1]), now, 0
        if repeats < 0:
            log.error("%s: %s", self.what, text, exc_info=exc)
        else:
            log.error("%s: %s (again, %d times in the last %.0f s; traceback logged once)",
                      self.what, text, repeats, self.period_s)
