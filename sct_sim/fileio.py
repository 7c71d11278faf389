"""Atomic file writing: a crash or a full disk never leaves a half-written file behind.

And the one rule for every file a command writes (:func:`check_outputs`), checked before the
command does any work: an output is never one of the command's inputs nor another of its
outputs, never replaces a file of another kind, and its folder is writable.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import stat
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sct_sim.errors import FileFormatError, InvalidInputError, WriteError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    The rename is atomic on POSIX, so readers see either the old file or the whole new one.

    Raises:
        WriteError: naming ``path`` (not the temporary file) and the system's reason.
    """
    return atomic_write_many([(path, data)])[0]


def _stage(path: Path, data: bytes) -> str:
    """Write ``data`` to a synced temporary file beside ``path``; returns its name."""
    if path.is_dir():
        raise WriteError(path, "is a directory")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise WriteError(path, exc.strerror or type(exc).__name__) from exc
    try:
        # mkstemp makes the file private (0600); keep an existing file's mode, else 0644.
        os.fchmod(fd, path.stat().st_mode & 0o777 if path.exists() else 0o644)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise WriteError(path, exc.strerror or type(exc).__name__) from exc
        raise
    return tmp


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Text variant of :func:`atomic_write_bytes` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """Arrays as a compressed ``.npz`` file's bytes (loadable with ``allow_pickle=False``)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]  # numpy's stub: allow_pickle
    return buf.getvalue()


def atomic_savez(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> Path:
    """Save arrays as a compressed ``.npz`` atomically (:func:`npz_bytes`)."""
    return atomic_write_bytes(path, npz_bytes(arrays))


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
    only when all of them are complete are they renamed into place.

    Raises:
        WriteError: naming the user's path (not a temporary file) and the system's reason.
    """
    staged: list[tuple[str, Path]] = []
    try:
        for path, data in items:
            p = Path(path)
            staged.append((_stage(p, data), p))
        for tmp, p in staged:
            try:
                os.replace(tmp, p)
            except OSError as exc:
                raise WriteError(p, exc.strerror or type(exc).__name__) from exc
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    return [p for _, p in staged]


# ------------------------------------------------------------------------- output rule
@dataclass(frozen=True)
class FileKind:
    """A kind of file a command writes: its name in messages (``"an SCT file"``) and
    ``holds(path)``, whether an existing file is one (only such a file may be replaced)."""

    name: str
    holds: Callable[[Path], bool]


#: Largest existing file whose content is parsed as JSON to tell its kind.
MAX_SNIFF_BYTES = 512 * 1024 * 1024
_NOT_JSON = object()


def read_head(path: Path, size: int) -> bytes:
    """The first ``size`` bytes of ``path`` (``b""`` if it cannot be read)."""
    try:
        with path.open("rb") as f:
            return f.read(size)
    except OSError:
        return b""


def _read_json(path: Path) -> object:
    try:
        if path.stat().st_size > MAX_SNIFF_BYTES:
            return _NOT_JSON
        return json.loads(path.read_bytes())
    except (OSError, ValueError, RecursionError):
        return _NOT_JSON


def json_kind(name: str, test: Callable[[object], bool]) -> FileKind:
    """A JSON file whose document passes ``test``."""
    return FileKind(name, lambda p: (doc := _read_json(p)) is not _NOT_JSON and test(doc))


def tagged_json_kind(name: str, fmt: str) -> FileKind:
    """A JSON file of one of sct_sim's formats: its ``"format"`` entry is ``fmt``."""
    return json_kind(name, lambda d: isinstance(d, dict) and d.get("format") == fmt)


def csv_kind(name: str, fields: Sequence[str]) -> FileKind:
    """A CSV file whose first line is the header ``fields``."""
    header = ",".join(fields).encode()
    return FileKind(name, lambda p: read_head(p, 4096).split(b"\n", 1)[0] == header)


PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PNG_FILE = FileKind("a PNG image", lambda p: read_head(p, 8) == PNG_MAGIC)
#: Any JSON document but a file of one of sct_sim's own formats (an SCT, a sweep spec).
JSON_REPORT = json_kind(
    "a JSON report",
    lambda d: not (isinstance(d, dict) and str(d.get("format", "")).startswith("sct_sim.")),
)

PathArg = str | os.PathLike


def _stat(path: Path) -> os.stat_result | None:
    try:
        return path.stat()
    except OSError:
        return None


def _same(a: Path, sa: os.stat_result | None, b: Path, sb: os.stat_result | None) -> bool:
    """Whether ``a`` and ``b`` name one file: the same inode (links of any kind), or, for a
    file that does not exist yet, the same resolved path."""
    if sa is not None and sb is not None:
        return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)
    return os.path.realpath(a) == os.path.realpath(b)


def check_output_dir(flag: str, path: PathArg | None) -> Path | None:
    """The rule for a folder a command fills with files of its own naming (one per trial),
    checked before any work: it must be a folder or not exist yet (it is made), and hold
    nothing, so that no file is replaced and no earlier run's files mix with this run's.

    Raises:
        InvalidInputError: One line naming the flag, the path and the problem.
    """
    if path is None:
        return None
    p = Path(path)
    where = f"{flag} {p}"
    if p.exists() and not p.is_dir():
        raise InvalidInputError(f"{where}: is not a folder")
    if p.is_dir():
        try:
            if any(p.iterdir()):
                raise InvalidInputError(
                    f"{where}: the folder is not empty; choose a new or empty one (nothing in "
                    "it is replaced)")
        except OSError as exc:
            raise InvalidInputError(f"{where}: cannot read the folder ({exc.strerror})") from None
    try:
        check_writable(p / ".probe")
    except InvalidInputError as exc:
        raise InvalidInputError(f"{flag} {exc}") from None
    return p


def check_outputs(
    outputs: Iterable[tuple[str, PathArg | None, FileKind]],
    inputs: Iterable[tuple[str, PathArg | None]] = (),
) -> dict[str, Path]:
    """The rule for every file a command writes, checked before the command does any work.

    ``outputs`` are (flag, path or None if not asked for, kind); ``inputs`` (name, path or
    None) are the files the command reads. An output must not be the same file as an input
    or as another output (symbolic and hard links included), nor a directory or anything but
    a regular file; an existing non-empty file is replaced only if it is of the output's kind;
    and a file must be creatable in its folder (:func:`check_writable`). The outputs are then
    written all or none with :func:`atomic_write_many` (or one with :func:`atomic_write_bytes`).

    Returns:
        The given outputs, by flag.

    Raises:
        InvalidInputError: One line naming the flag, the path and the problem.
    """
    read = [(name, Path(p)) for name, p in inputs if p is not None]
    seen = [(f"the input {name} {p}", p, _stat(p)) for name, p in read]
    chosen: dict[str, Path] = {}
    for flag, path, kind in outputs:
        if path is None:
            continue
        if not str(path).strip():  # pathlib reads "" as the current folder
            raise InvalidInputError(f"{flag}: the path is empty")
        p = Path(path)
        where = f"{flag} {p}"
        try:
            st: os.stat_result | None = os.stat(p)
        except FileNotFoundError:
            st = None
        except OSError as exc:  # a symlink loop, a file used as a folder, a name too long
            raise InvalidInputError(f"{where}: cannot write ({exc.strerror})") from None
        for what, q, sq in seen:
            if _same(p, st, q, sq):
                raise InvalidInputError(f"{where}: is the same file as {what}")
        if st is not None and not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
            raise InvalidInputError(f"{where}: is not a regular file; refusing to replace it")
        try:
            check_writable(p)
        except InvalidInputError as exc:
            raise InvalidInputError(f"{flag} {exc}") from None
        if st is not None and st.st_size > 0 and not kind.holds(p):
            raise InvalidInputError(f"{where}: refusing to replace a file that is not {kind.name}")
        seen.append((f"the output {flag} {p}", p, st))
        chosen[flag] = p
    return chosen


def read_json(path: str | os.PathLike, what: str) -> object:
    """The JSON document in ``path``, ``what`` naming the kind of file in the messages.

    Raises:
        FileFormatError: One line naming the path: missing, a folder, unreadable, not text,
            not valid JSON (where), or nested too deeply.
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path}: {'is a folder' if path.is_dir() else 'no such file'}, "
                              f"not {what}")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise FileFormatError(f"{path}: not a text file ({exc.reason})") from None
    except json.JSONDecodeError as exc:
        raise FileFormatError(f"{path}: not valid JSON (line {exc.lineno}, column "
                              f"{exc.colno}: {exc.msg}); is the file truncated?") from None
    except RecursionError:
        raise FileFormatError(f"{path}: JSON nested too deeply to be {what}") from None
