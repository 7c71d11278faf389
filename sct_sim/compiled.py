"""The decorator that compiles the control tick's small-array arithmetic (docs/design.md §3.10).

A control tick asks the cylinder about one point a few times (project it, then its place for
the orientation and the progress) and assembles the IK's small QP. Interpreted, each cylinder
question cost 15–40 µs of float arithmetic on 3-vectors, more than a physics step; compiled
with numba it costs a few microseconds, and a block of points is the same function in a
compiled loop.

``nogil=True`` lets the session's threads run beside a query; ``error_model="numpy"`` makes a
float division by zero give inf instead of a raised exception (the callers never divide by
zero: every divisor is a norm checked against a floor first).

The machine code is cached, so a new process loads it instead of compiling (about 5 s). numba
checks a cached function against its own source file only, but a compiled function that calls
one from another module carries a copy of it: after an edit of ``sweep.py`` alone, the cached
projection would still run the old place search. So the cache lives in a folder named by one
digest of every module listed in :data:`SOURCES` (and numba's version): an edit of any of them
starts a new folder. The folder is the first writable one of ``$NUMBA_CACHE_DIR``, the
package's ``__pycache__``, the user's cache and the temporary folder; with none, functions are
compiled in each process.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar, cast

import numba
import numpy as np
from numba.core import config as numba_config

#: The package's modules with compiled functions (relative to the package; tested complete).
SOURCES = (
    "compiled.py",
    "constraints/ellipse.py",
    "constraints/orientation.py",
    "constraints/projection.py",
    "constraints/sweep.py",
    "sim/collision_limit.py",
    "sim/contacts.py",
    "sim/controller.py",
)
_PACKAGE = Path(__file__).resolve().parent
_STALE_S = 7 * 86400  # folders of other digests older than this are removed

F = TypeVar("F", bound=Callable[..., object])


def source_digest(package: Path = _PACKAGE) -> str:
    """One digest of the :data:`SOURCES` files' contents and numba's version."""
    h = hashlib.sha256(numba.__version__.encode())
    for name in SOURCES:
        h.update(name.encode() + b"\0" + (package / name).read_bytes())
    return h.hexdigest()[:16]


def _candidates() -> list[Path]:
    user = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    roots = [os.environ.get("NUMBA_CACHE_DIR"), str(_PACKAGE / "__pycache__"), user]
    folders = [Path(r) / "sct_sim-numba" for r in roots if r]
    user_id = os.getuid() if hasattr(os, "getuid") else 0
    return folders + [Path(tempfile.gettempdir()) / f"sct_sim-numba-{user_id}"]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def cache_folder(candidates: list[Path], digest: str) -> Path | None:
    """``candidate/digest`` for the first candidate where it can be written, else None; other
    digests' folders there unused for :data:`_STALE_S` are removed."""
    for base in candidates:
        folder = base / digest
        if not _writable(folder):
            continue
        try:
            os.utime(folder)  # in use: not stale for other versions sharing this cache
            for old in base.iterdir():
                if old.name != digest and time.time() - old.stat().st_mtime > _STALE_S:
                    shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass  # tidying is optional
        return folder
    return None


def _folder() -> Path | None:
    """The cache folder of this installation's sources, or None (no cache)."""
    try:
        digest = source_digest()
    except OSError:  # sources not readable as files (a zipped install): no cache
        return None
    return cache_folder(_candidates(), digest)


_FOLDER = _folder()


def as_float_array(a: object) -> np.ndarray:
    """``a`` as the compiled functions take arrays: a plain C-ordered, writable float64 ndarray
    (numba would compile a second version of each function for a read-only or differently laid
    out array); ``a`` itself when it already is one (the tick's path: no copy)."""
    if (
        type(a) is np.ndarray
        and a.dtype == np.float64
        and a.flags.c_contiguous
        and a.flags.writeable
    ):
        return a
    return np.array(a, dtype=np.float64, order="C")


def _jit(function: F, cache: bool) -> F:
    return cast(F, numba.njit(function, cache=cache, nogil=True, error_model="numpy"))


def compiled(function: F) -> F:
    """``numba.njit`` with the options above, its machine code cached in the digest's folder."""
    if _FOLDER is None:
        return _jit(function, cache=False)
    # numba reads CACHE_DIR when it makes the function's cache locator, in the decoration.
    saved = numba_config.CACHE_DIR  # type: ignore[attr-defined]
    numba_config.CACHE_DIR = str(_FOLDER)  # type: ignore[attr-defined]
    try:
        return _jit(function, cache=True)
    except RuntimeError:  # numba found no place for the cache after all
        return _jit(function, cache=False)
    finally:
        numba_config.CACHE_DIR = saved  # type: ignore[attr-defined]
