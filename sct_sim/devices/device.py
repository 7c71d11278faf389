"""What an input device gives the session: a :class:`Reading` (docs/design.md §11).

A :class:`Device` is polled: :meth:`Device.read` returns at once with the device's current
state, a 3-D command in [−1, 1]³ (the stick or cap deflection in the frame of the person in the
chair, which is the scenes' world frame: +x forward, away from them, +y to their left, +z up),
the buttons held and the time the state was known to be current. A
local device (a SpaceMouse, a gamepad) is current whenever a poll reaches it, since it reports
only changes; a remote one (the page's gamepad or keys) is current when its message arrived.

The staleness rule lives here (:func:`is_stale`): a reading older than :data:`STALE_AFTER_S`
counts as no input at all, so a hidden browser tab, a network stall or a reader that stopped
cannot leave the arm moving on the last command it heard.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Protocol

import numpy as np

from sct_sim.errors import InvalidInputError

#: A reading older than this, s, counts as zero command and no buttons: long enough for a busy
#: browser's messages (~0.1 s apart) and a SpaceMouse's 16 ms reports, short enough that an arm
#: at its top speed stops within a few centimetres of where its person lost contact.
STALE_AFTER_S = 0.5


class Button(str, Enum):
    """The buttons the session knows (each backend maps its own onto these)."""

    GRASP = "grasp"  # grasp / next state of the SCT; the gripper while recording
    CORRECT = "correct"  # enter or leave correction mode
    MODE = "mode"  # translate / rotate while recording (free teleoperation)
    NEXT_PHASE = "next-phase"  # label the recording's next phase
    DEAD_MAN = "dead-man"  # enables the command when the profile asks for a dead-man


def buttons_from_names(names: Iterable[Any], where: str = "buttons") -> frozenset[Button]:
    """Buttons from their names (``"grasp"``, ``"dead-man"``...).

    Raises:
        InvalidInputError: An unknown name; the message lists the known ones.
    """
    out = set()
    for name in names:
        try:
            out.add(Button(name))
        except ValueError:
            known = ", ".join(b.value for b in Button)
            raise InvalidInputError(f"{where}: unknown button {name!r:.40} (buttons: {known})"
                                    ) from None
    return frozenset(out)


@dataclass(frozen=True)
class Reading:
    """One poll of a device.

    Attributes:
        command: Deflection (3,) in [−1, 1]³, before the person's profile.
        buttons: The buttons held now or at any moment since the previous read (so that a tap
            between two polls is not lost).
        time: When this state was known to be current, on the session's clock
            (:func:`time.monotonic` unless a device is given another), s.
    """

    command: np.ndarray
    buttons: frozenset[Button] = field(default_factory=frozenset)
    time: float = 0.0

    def __post_init__(self) -> None:
        try:
            u = np.asarray(self.command, dtype=float)
        except (TypeError, ValueError, OverflowError):
            u = np.full(1, np.nan)  # reported below, like any other bad command
        if u.shape != (3,) or not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1.0):
            raise InvalidInputError(
                f"device command: expected three numbers in [-1, 1], got {self.command!r:.60}"
            )
        object.__setattr__(self, "command", u)


def zero_reading(t: float) -> Reading:
    """No deflection and no buttons, current at ``t``."""
    return Reading(np.zeros(3), frozenset(), t)


def is_stale(reading: Reading, now: float) -> bool:
    """Whether ``reading`` is too old to steer by at ``now`` (older than :data:`STALE_AFTER_S`)."""
    return now - reading.time > STALE_AFTER_S


class Device(Protocol):
    """An input device the session polls once per control tick.

    ``read`` must return at once. A device that is lost (unplugged, its file gone) raises
    :class:`sct_sim.errors.DeviceError` with one line saying so; the caller turns that into a
    zero command and a notice (:class:`sct_sim.devices.DeviceInput`).
    """

    #: What the page and notices call the device ("SpaceMouse Compact", "replay of demos.npz").
    name: str

    def read(self) -> Reading:
        """The device's current state."""
        ...

    def close(self) -> None:
        """Release the device; further reads are not allowed."""
        ...


class RemoteDevice:
    """A device whose state arrives in messages (the page's gamepad or keys): each
    :meth:`push` replaces the state and stamps it with the time it arrived, so a sender that
    falls silent goes stale by the same rule as any device. Thread-safe: the messages come on
    the server's thread, the reads on the session's.

    Args:
        name: What the page calls it ("gamepad in the browser").
        clock: The session's clock.
    """

    def __init__(self, name: str, clock: Callable[[], float] = time.monotonic) -> None:
        self.name = name
        self._clock = clock
        self._lock = threading.Lock()
        self._reading = zero_reading(-np.inf)  # nothing heard yet: stale from the start

    def push(self, command: Any, buttons: Iterable[Any] = ()) -> None:
        """A new state from the sender.

        Raises:
            InvalidInputError: A command that is not three numbers in [−1, 1], or an unknown
                button; the previous state stays (and goes stale if nothing valid follows).
        """
        reading = Reading(command, buttons_from_names(buttons), self._clock())
        with self._lock:
            self._reading = reading

    def read(self) -> Reading:
        with self._lock:
            return self._reading

    def close(self) -> None:
        with self._lock:
            self._reading = zero_reading(-np.inf)
