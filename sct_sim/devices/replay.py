"""A device that plays a recorded command stream: a person's session again, or a test's input.

A stream is samples ``(time, command, buttons)``: what a device said at each time, the first
read being time 0. Each sample holds until the next; a reading's time is its sample's, so a gap
of more than :data:`~sct_sim.devices.device.STALE_AFTER_S` in a recording plays as the stall it
was (the staleness rule zeroes it). The last sample holds for one typical sample period, then
the stream has ended: zero command, no buttons.

Sources: a demonstration file's ``command`` and ``time`` arrays (:mod:`sct_sim.demos`; each
change of its gripper command is a press of the grasp button, as recording makes it), or a
JSON list ``[{"time": 0.0, "command": [x, y, z], "buttons": ["grasp"]}, ...]`` (``buttons``
optional; names: :class:`~sct_sim.devices.Button`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.devices.device import Button, Reading, buttons_from_names, zero_reading
from sct_sim.errors import DeviceError, FileFormatError, InvalidInputError, SctSimError, one_line
from sct_sim.fileio import read_json

#: Float slack when comparing a clock's time with a sample's, s.
_SLACK_S = 1e-9


class ReplayDevice:
    """Plays ``commands`` at ``times`` on the session's clock (see the module docstring).

    Args:
        times: (T,) sample times, s, finite, ≥ 0 and strictly increasing.
        commands: (T, 3) commands in [−1, 1]³.
        buttons: T sets of buttons held (None: none).
        name: What the page calls it.
        clock: The session's clock; the stream starts at the first read.

    Raises:
        InvalidInputError: A stream of the wrong shape, out of range or out of order.
    """

    def __init__(self, times: Any, commands: Any,
                 buttons: Sequence[frozenset[Button]] | None = None, name: str = "replay",
                 clock: Callable[[], float] = time.monotonic) -> None:
        t = np.asarray(times, dtype=float)
        u = np.asarray(commands, dtype=float)
        if t.ndim != 1 or len(t) == 0 or u.shape != (len(t), 3):
            raise InvalidInputError(f"replay: expected T times and (T, 3) commands, got "
                                    f"shapes {t.shape} and {u.shape}")
        if not (np.all(np.isfinite(t)) and t[0] >= 0 and np.all(np.diff(t) > 0)):
            raise InvalidInputError("replay: times must be finite, >= 0 and strictly increasing")
        if not (np.all(np.isfinite(u)) and np.all(np.abs(u) <= 1.0)):
            raise InvalidInputError("replay: commands must be finite and in [-1, 1]")
        self.times, self.commands = t, u
        self.buttons = list(buttons) if buttons is not None else [frozenset()] * len(t)
        if len(self.buttons) != len(t):
            raise InvalidInputError(f"replay: {len(self.buttons)} button sets for {len(t)} times")
        self.name = name
        #: How long the last sample holds: the stream's median sample period.
        self.period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
        self._clock = clock
        self._start: float | None = None
        self._last = -1  # index of the last sample read
        self._open = True

    @property
    def finished(self) -> bool:
        """Whether the stream has played to its end."""
        return self._start is not None and (
            self._clock() - self._start > self.times[-1] + self.period
        )

    def read(self) -> Reading:
        if not self._open:
            raise DeviceError(f"{self.name}: closed")
        now = self._clock()
        if self._start is None:
            self._start = now
        elapsed = now - self._start
        # A poll on a sample's time reads that sample, whatever the float sums of the clock.
        k = int(np.searchsorted(self.times, elapsed + _SLACK_S, side="right")) - 1
        if k < 0:
            return zero_reading(now)
        # Buttons held at any sample since the last read: a one-sample press is not lost to a
        # late poll.
        fresh = k > self._last
        held = frozenset().union(*self.buttons[self._last + 1 : k + 1]) if fresh \
            else self.buttons[k]
        self._last = k
        if elapsed > self.times[-1] + self.period:  # ended: let go
            return Reading(np.zeros(3), held if fresh else frozenset(), now)
        return Reading(self.commands[k], held, self._start + float(self.times[k]))

    def close(self) -> None:
        self._open = False

    @classmethod
    def from_demos(cls, path: str | Path, index: int = 0,
                   clock: Callable[[], float] = time.monotonic) -> ReplayDevice:
        """The commands of demonstration ``index`` of a demonstration file; each change of its
        gripper command is a grasp press.

        Raises:
            FileFormatError: The file does not load, or has no demonstration ``index``.
        """
        from sct_sim.demos import DemoSet

        demos = DemoSet.load(path)
        if not 0 <= index < len(demos.demos):
            raise FileFormatError(f"{path}: no demonstration {index} (it holds "
                                  f"{len(demos.demos)})")
        demo = demos.demos[index]
        toggles = np.flatnonzero(np.diff(demo.gripper) != 0) + 1
        buttons: list[frozenset[Button]] = [frozenset()] * len(demo.time)
        for i in toggles:
            buttons[i] = frozenset({Button.GRASP})
        try:
            return cls(demo.time - demo.time[0], np.clip(demo.command, -1.0, 1.0), buttons,
                       name=f"replay of {Path(path).name} #{index}", clock=clock)
        except SctSimError as exc:
            raise FileFormatError(f"{path}: demonstration {index}: {one_line(exc)}") from None

    @classmethod
    def from_json(cls, path: str | Path,
                  clock: Callable[[], float] = time.monotonic) -> ReplayDevice:
        """A JSON list of samples (module docstring).

        Raises:
            FileFormatError: One line naming the file and the sample at fault.
        """
        data = read_json(path, "a JSON command stream")
        try:
            times, commands, buttons = _samples(data)
            return cls(times, commands, buttons, name=f"replay of {Path(path).name}", clock=clock)
        except SctSimError as exc:
            raise FileFormatError(f"{path}: {one_line(exc)}") from None

    @classmethod
    def load(cls, path: str | Path, index: int = 0,
             clock: Callable[[], float] = time.monotonic) -> ReplayDevice:
        """A demonstration file (``.npz``) or a JSON command stream."""
        if Path(path).suffix == ".npz":
            return cls.from_demos(path, index, clock)
        return cls.from_json(path, clock)


def _samples(data: Any) -> tuple[list[float], list[Any], list[frozenset[Button]]]:
    if not isinstance(data, list) or not data:
        raise InvalidInputError("expected a non-empty list of samples")
    times: list[float] = []
    commands: list[Any] = []
    buttons: list[frozenset[Button]] = []
    for i, s in enumerate(data):
        where = f"sample {i}"
        if not isinstance(s, dict) or "time" not in s or "command" not in s:
            raise InvalidInputError(f"{where}: expected an object with 'time' and 'command'")
        t, u = s["time"], s["command"]
        if isinstance(t, bool) or not isinstance(t, int | float):
            raise InvalidInputError(f"{where}.time: expected a number, got {t!r:.40}")
        if (not isinstance(u, list) or len(u) != 3
                or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in u)):
            raise InvalidInputError(f"{where}.command: expected three numbers, got {u!r:.60}")
        t = float(t) if abs(t) < 1e300 else float("inf")  # an integer of 400 digits too
        if not np.isfinite(t) or t < 0 or (times and not t > times[-1]):
            raise InvalidInputError(f"{where}.time: {t!r} must be >= 0 and after the previous "
                                    "sample's")
        if not all(abs(x) <= 1.0 for x in u):  # NaN fails it too
            raise InvalidInputError(f"{where}.command: {u} is not in [-1, 1]")
        names = s.get("buttons", [])
        if not isinstance(names, list):
            raise InvalidInputError(f"{where}.buttons: expected a list of names")
        times.append(t)
        commands.append(u)
        buttons.append(buttons_from_names(names, f"{where}.buttons"))
    return times, commands, buttons
