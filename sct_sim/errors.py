"""Exceptions raised by sct_sim.

Every error a user can cause derives from :class:`SctSimError`, so the command line can turn
it into one line of text instead of a traceback. Messages say what was expected and what came.
"""


import difflib
from collections.abc import Iterable


class SctSimError(Exception):
    """Base class of all errors that sct_sim raises on purpose."""


class InvalidInputError(SctSimError, ValueError):
    """An argument has the wrong shape, a non-finite value, or is outside its valid range."""


class NotFittedError(SctSimError, RuntimeError):
    """A model was queried before ``fit`` was called."""


class FileFormatError(SctSimError, ValueError):
    """A file is missing, malformed, truncated, or of an unsupported format version."""


class MissingExtraError(SctSimError, ImportError):
    """An optional feature was asked for but its extra is not installed (the message says how)."""


class DeviceError(SctSimError, OSError):
    """An input device could not be opened, or stopped answering (unplugged)."""


class WriteError(SctSimError, OSError):
    """A file could not be written; the message names the user's path, never a temporary file.

    Attributes:
        path: The path the caller asked for.
        strerror: The operating system's reason ("Permission denied", "is a directory").
    """

    def __init__(self, path: object, reason: str) -> None:
        super().__init__(f"{path}: cannot write ({reason})")
        self.path = path
        self.strerror = reason


def one_line(exc: BaseException) -> str:
    """The first line of an exception's message, or its type's name if it has none: what a
    one-line error or a page notice shows."""
    return (str(exc) or type(exc).__name__).splitlines()[0]


def did_you_mean(name: object, valid: Iterable[str]) -> str:
    """``" (did you mean 'cup-edge'?)"`` for the valid name closest to a mistyped one (a
    transposition, a wrong separator, a missing letter), or ``""`` if none is close."""
    close = difflib.get_close_matches(str(name), list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def unknown_name(what: str, name: object, valid: Iterable[str]) -> InvalidInputError:
    """The one-line error for a name that is not one of ``valid``: ``unknown scenario
    'cup_edge' (did you mean 'cup-edge'?); known: cup-edge, ...``. Every registry's and
    table's unknown name reads this way (:class:`sct_sim.registry.Registry`)."""
    valid = list(valid)
    return InvalidInputError(
        f"unknown {what} {name!r:.60}{did_you_mean(name, valid)}; known: {', '.join(valid)}"
    )


class DemoWarning(UserWarning):
    """Demonstrations that can be learned from but probably should not be (``sct-sim learn``
    prints these as one line each)."""


def check_int(name: str, value: object, lo: int, hi: int | None = None) -> int:
    """``value`` as an ``int`` if it is an integer (a Python or numpy one, never a bool) in
    [lo, hi] (no upper bound if ``hi`` is None).

    Raises:
        InvalidInputError: ``"{name}: expected an integer >= {lo}, got {value!r}"`` (or
            ``in [lo, hi]``).
    """
    import numbers  # numpy's integers register as numbers.Integral

    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if ok and value >= lo and (hi is None or value <= hi):  # type: ignore[operator]
        return int(value)  # type: ignore[call-overload]
    span = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    raise InvalidInputError(f"{name}: expected an integer {span}, got {value!r}")
