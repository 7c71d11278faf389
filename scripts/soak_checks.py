"""The soak's checks (scripts/soak.py): the invariants that must hold between any two events
of a teleop session (:func:`check_app`: nothing NaN or infinite, the TCP target inside the active
constraint, a pilot among the clients), the process's resident memory (:func:`rss_mb`) and
what failed (:class:`Result`)."""

from __future__ import annotations

import ctypes
import gc
import os
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from sct_sim.ui import TeleopApp

#: Allowed RSS growth after warm-up, MB, and the warm-up fraction of the run.
RSS_LIMIT_MB = 50.0
WARMUP_FRACTION = 0.2
#: Tolerance of the containment check, m (the projection is exact to rounding).
CONTAIN_TOL = 1e-6


def _malloc_trim() -> Callable[[int], int] | None:
    try:
        return ctypes.CDLL("libc.so.6").malloc_trim  # glibc
    except (OSError, AttributeError):
        return None


MALLOC_TRIM = _malloc_trim()


def rss_mb(trim: bool = False) -> float:
    """Resident memory of this process, MB (Linux /proc).

    With ``trim``, first collect garbage and hand the allocator's free memory back to the
    system (glibc ``malloc_trim``): what is left is held by live objects, so a leak still
    shows, while a heap that grew to a transient peak (a large temporary of a KMP solve or a
    file load, freed again) and was kept by the allocator does not.
    """
    if trim:
        gc.collect()
        if MALLOC_TRIM is not None:
            MALLOC_TRIM(0)
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


@dataclass
class Result:
    events: Counter = field(default_factory=Counter)
    crashes: list[str] = field(default_factory=list)
    violations: list[str] = field(default_factory=list)
    files_checked: int = 0
    rss: list[tuple[float, float]] = field(default_factory=list)  # (sim s, MB), trimmed
    raw_rss_max: float = 0.0  # the largest untrimmed sample, MB

    def fail(self, kind: list[str], text: str) -> None:
        kind.append(text)
        if len(kind) <= 3:
            tqdm.write(text.splitlines()[0] if kind is self.violations else text,
                       file=sys.stderr)


def check_app(app: TeleopApp, where: str, res: Result) -> None:
    """The invariants that must hold between any two events."""
    with app.lock:
        d = app.sim.data
        arrays = {"qpos": d.qpos, "qvel": d.qvel, "ctrl": d.ctrl, "act": d.act,
                  "runtime target": app.runtime.target,
                  "runtime target_quat": app.runtime.target_quat,
                  "constraint": app.runtime.constraint.centers}
        snap = app.snapshot()
        for name in ("tcp_pos", "target", "target_quat", "body_xpos", "body_xmat"):
            arrays[f"snapshot {name}"] = getattr(snap, name)
        for name, arr in arrays.items():
            if not np.all(np.isfinite(arr)):
                res.fail(res.violations, f"{where}: {name} is not finite")
        rt = app.runtime
        in_mode = app.mode in ("teleop", "correction", "done")
        if in_mode and not rt.entering and np.all(np.isfinite(rt.target)):
            if not rt.constraint.contains(rt.target, tol=CONTAIN_TOL):
                dist = np.linalg.norm(rt.constraint.project(rt.target) - rt.target)
                res.fail(res.violations, f"{where}: target {dist * 1e3:.3f} mm outside "
                                         f"the constraint in {app.mode} mode")
        if app.pilot is not None and app.pilot not in app.clients:
            res.fail(res.violations, f"{where}: pilot {app.pilot} is not connected")
        if (app.pilot is None) != (not app.clients):
            res.fail(res.violations, f"{where}: pilot {app.pilot} with clients {app.clients}")
