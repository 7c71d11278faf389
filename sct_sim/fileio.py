"""Atomic file writing: a crash or a full disk never leaves a half-written file behind."""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sct_sim.errors import InvalidInputError, WriteError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    The rename is atomic on POSIX, so readers see either the old file or the whole new one.

    Raises:
        WriteError: naming ``path`` (not the temporary file) and the system's reason.
    """
    path = Path(path)
    if path.is_dir():
        raise WriteError(path, "is a directory")
    try:
        return _write(path, data)
    except OSError as exc:
        raise WriteError(path, exc.strerror or type(exc).__name__) from exc


def _write(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp makes the file private (0600); keep an existing file's mode, else 0644.
        os.fchmod(fd, path.stat().st_mode & 0o777 if path.exists() else 0o644)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Text variant of :func:`atomic_write_bytes` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savez(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> Path:
    """Save arrays as a compressed ``.npz`` atomically (loadable with ``allow_pickle=False``)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]  # numpy's stub: allow_pickle
    return atomic_write_bytes(path, buf.getvalue())


def check_writable(path: str | os.PathLike) -> Path:
    """Make sure ``path`` can be written later, before any work is done; returns it.

    It must not be a directory, and a file must be creatable in its folder (or, if that folder
    does not exist yet, in its nearest existing ancestor): a probe file is made and removed, so
    read-only and pseudo file systems (``/proc``) are caught too.

    Raises:
        InvalidInputError: Naming ``path`` and the problem.
    """
    p = Path(path)
    if p.is_dir():
        raise InvalidInputError(f"{p}: is a directory")
    folder = p.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise InvalidInputError(f"{p}: {folder} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise InvalidInputError(f"{p}: cannot write in {folder} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(probe)
    return p


def atomic_write_many(items: Sequence[tuple[str | os.PathLike, bytes]]) -> list[Path]:
    """Write several files all or none: every temporary file is written (and synced) first, and
    only when all of them are complete are they renamed into place."""
    staged: list[tuple[str, Path]] = []
    try:
        for path, data in items:
            p = Path(path)
            p.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
            staged.append((tmp, p))
            os.fchmod(fd, p.stat().st_mode & 0o777 if p.exists() else 0o644)
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        for tmp, p in staged:
            os.replace(tmp, p)
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    return [p for _, p in staged]
