"""A gamepad on Linux read through evdev (the ``evdev`` module of the ``devices`` extra).

The kernel's input events (linux/input-event-codes.h, documented in the kernel's
Documentation/input/event-codes.rst and gamepad.rst): each is ``(type, code, value)``; a packet
of changes ends with ``EV_SYN/SYN_REPORT``, and ``SYN_DROPPED`` says the kernel's buffer
overran, so the state must be read again from the device. ``EV_ABS`` values lie in the range the
device declares (``absinfo`` min/max: −32768…32767 for an Xbox pad, 0…255 for a PlayStation
one); stick Y axes grow downward. ``EV_KEY`` values are 1 (down), 0 (up), 2 (auto-repeat).

The command (the person's frame, :mod:`sct_sim.devices.device`): left stick pushed away → +x
(forward), left stick to the left → +y, right stick pushed away → +z (up). The gamepad buttons
(gamepad.rst names them by position): south (A / cross) grasps, east (B / circle) enters or
leaves correction mode, west the mode switch, north the next phase, and either shoulder button
is the dead-man.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from sct_sim.devices.device import Button, Reading
from sct_sim.devices.extras import missing_extra
from sct_sim.errors import DeviceError, InvalidInputError

# linux/input-event-codes.h
EV_SYN, EV_KEY, EV_ABS = 0x00, 0x01, 0x03
SYN_REPORT, SYN_DROPPED = 0, 3
ABS_X, ABS_Y, ABS_Z, ABS_RX, ABS_RY, ABS_RZ = 0x00, 0x01, 0x02, 0x03, 0x04, 0x05
BTN_SOUTH, BTN_EAST, BTN_NORTH, BTN_WEST = 0x130, 0x131, 0x133, 0x134
BTN_TL, BTN_TR = 0x136, 0x137
#: Key codes of joysticks (BTN_TRIGGER 0x120…) and gamepads (…BTN_THUMBR 0x13E): a device with
#: one of these and two absolute axes is a gamepad or joystick, not a 3D mouse (BTN_0, BTN_1).
JOYSTICK_KEYS = range(0x120, 0x13F)

#: What a gamepad's controls do, by their place on the pad (the kernel's gamepad.rst and the W3C
#: Gamepad API's standard layout both name them so): command axis <- (stick axis, sign), with
#: stick y growing downward in both; and each button's role.
STICKS = (("left y", -1.0), ("left x", -1.0), ("right y", -1.0))  # forward, left, up
ROLES: Mapping[str, Button] = {
    "south": Button.GRASP, "east": Button.CORRECT, "west": Button.MODE,
    "north": Button.NEXT_PHASE, "left shoulder": Button.DEAD_MAN,
    "right shoulder": Button.DEAD_MAN,
}
_EVDEV_AXES = {"left x": ABS_X, "left y": ABS_Y, "right y": ABS_RY}
_EVDEV_BUTTONS = {"south": BTN_SOUTH, "east": BTN_EAST, "west": BTN_WEST, "north": BTN_NORTH,
                  "left shoulder": BTN_TL, "right shoulder": BTN_TR}
#: The W3C standard layout (https://w3c.github.io/gamepad/#remapping): axes 0-3 are the left
#: stick's x and y, the right stick's x and y; buttons 0-5 bottom, right, left, top, then the
#: left and right shoulder buttons.
_STANDARD_AXES = {"left x": 0, "left y": 1, "right y": 3}
_STANDARD_BUTTONS = {"south": 0, "east": 1, "west": 2, "north": 3, "left shoulder": 4,
                     "right shoulder": 5}

#: Command axis <- (event code, sign), and key code -> role, for evdev.
AXES: tuple[tuple[int, float], ...] = tuple((_EVDEV_AXES[a], sign) for a, sign in STICKS)
BUTTONS: Mapping[int, Button] = {_EVDEV_BUTTONS[place]: b for place, b in ROLES.items()}


def standard_gamepad(axes: Sequence[Any], pressed: Sequence[Any]
                     ) -> tuple[np.ndarray, frozenset[Button]]:
    """A browser gamepad of the standard layout (the Gamepad API's ``axes`` and its buttons'
    ``pressed``) as a command in the person's frame and the buttons held, the same controls
    doing the same as on an evdev gamepad.

    Raises:
        InvalidInputError: Axes that are not finite numbers, or buttons that are not booleans.
    """
    if not all(isinstance(b, bool) for b in pressed):
        raise InvalidInputError("gamepad buttons: expected true or false for each")
    try:
        values = np.asarray(axes, dtype=float)
    except (TypeError, ValueError):
        values = np.full(1, np.nan)
    if values.ndim != 1 or not np.all(np.isfinite(values)):
        raise InvalidInputError(f"gamepad axes: expected finite numbers, got {axes!r:.60}")
    padded = np.concatenate([values, np.zeros(4)])  # a pad without a right stick: no z
    command = np.array([sign * padded[_STANDARD_AXES[a]] for a, sign in STICKS])
    down = list(pressed) + [False] * 6
    held = frozenset(b for place, b in ROLES.items() if down[_STANDARD_BUTTONS[place]])
    return np.clip(command, -1.0, 1.0), held


#: Most events one poll reads (a bound on a poll if a device floods).
MAX_EVENTS_PER_READ = 4096


def normalise(value: float, lo: float, hi: float) -> float:
    """An axis value in its declared range [lo, hi] as a deflection in [−1, 1] (centre 0)."""
    if hi <= lo:
        return 0.0
    return float(np.clip(2.0 * (value - lo) / (hi - lo) - 1.0, -1.0, 1.0))


@dataclass
class GamepadDecoder:
    """The gamepad's state, kept up to date from its events.

    Args:
        ranges: Event code -> (min, max) of every absolute axis the device has (its absinfo).
        axes: Command axis <- (code, sign); an axis the device lacks gives 0.
        buttons: Key code -> the session's button.

    Attributes:
        values: Event code -> last value of each axis (the centre until an event comes).
        keys: Key codes held.
        pressed: Key codes held at any moment since :meth:`take_pressed` (a tap between two
            polls still counts).
        resync: The kernel dropped events; the owner must read the state again
            (:meth:`set_state`).
    """

    ranges: Mapping[int, tuple[float, float]]
    axes: tuple[tuple[int, float], ...] = AXES
    buttons: Mapping[int, Button] = field(default_factory=lambda: dict(BUTTONS))
    values: dict[int, float] = field(default_factory=dict)
    keys: set[int] = field(default_factory=set)
    pressed: set[int] = field(default_factory=set)
    resync: bool = False
    _dropping: bool = field(default=False, init=False, repr=False)  # inside a cut packet

    def __post_init__(self) -> None:
        for code, (lo, hi) in self.ranges.items():
            self.values.setdefault(code, (lo + hi) / 2.0)

    def feed(self, events: Iterable[tuple[int, int, int]]) -> None:
        """Apply events ``(type, code, value)`` in order."""
        for kind, code, value in events:
            if kind == EV_SYN:
                if code == SYN_DROPPED:
                    self._dropping = self.resync = True
                elif code == SYN_REPORT:
                    self._dropping = False
            elif self._dropping:
                continue  # the packet the kernel cut: wrong until the state is read again
            elif kind == EV_ABS and code in self.ranges:
                self.values[code] = value
            elif kind == EV_KEY and value == 1:
                self.keys.add(code)
                self.pressed.add(code)
            elif kind == EV_KEY and value == 0:
                self.keys.discard(code)

    def set_state(self, values: Mapping[int, float], keys: Iterable[int]) -> None:
        """The device's whole state, read from it after a ``SYN_DROPPED``."""
        self.values.update({c: v for c, v in values.items() if c in self.ranges})
        self.keys = set(keys)
        self.pressed |= self.keys
        self.resync = False

    def command(self) -> np.ndarray:
        """The sticks as a command (3,) in [−1, 1]³."""
        out = np.zeros(3)
        for j, (code, sign) in enumerate(self.axes):
            if code in self.ranges:
                out[j] = sign * normalise(self.values[code], *self.ranges[code])
        return out

    def take_pressed(self) -> frozenset[Button]:
        """The session's buttons held now or at any moment since the last call."""
        codes, self.pressed = self.pressed | self.keys, set(self.keys)
        return frozenset(self.buttons[c] for c in codes if c in self.buttons)


def is_gamepad(capabilities: Mapping[int, Iterable[Any]]) -> bool:
    """Whether evdev capabilities (``InputDevice.capabilities()``: event type -> codes, or
    (code, absinfo) pairs for ``EV_ABS``) are a gamepad's or joystick's: the two axes of a stick
    and a joystick or gamepad button."""
    abs_codes = {c[0] if isinstance(c, tuple) else c for c in capabilities.get(EV_ABS, ())}
    keys = set(capabilities.get(EV_KEY, ()))
    return {ABS_X, ABS_Y} <= abs_codes and any(k in JOYSTICK_KEYS for k in keys)


def _evdev() -> Any:
    try:
        import evdev
    except ImportError as exc:
        raise missing_extra("a gamepad", "evdev", "evdev", exc) from None
    return evdev


def find_gamepads() -> list[Any]:
    """The gamepads this user can read, as ``evdev.InputDevice`` objects (the caller closes
    them; MissingExtraError without evdev)."""
    evdev = _evdev()
    found = []
    for path in evdev.list_devices():
        try:
            device = evdev.InputDevice(path)
        except OSError:
            continue  # gone since it was listed, or not ours to read
        if is_gamepad(device.capabilities()):
            found.append(device)
        else:
            device.close()
    return found


class EvdevHandle(Protocol):
    """What :class:`Gamepad` needs of an ``evdev.InputDevice``."""

    name: str

    def capabilities(self) -> Any: ...

    def absinfo(self, axis_num: int) -> Any: ...

    def active_keys(self) -> Any: ...

    def read_one(self) -> Any: ...

    def close(self) -> None: ...


class Gamepad:
    """An evdev gamepad as a :class:`~sct_sim.devices.Device`: each read takes the events
    queued since the last one, without waiting (:meth:`open` opens one).

    Args:
        device: The opened event device.
        clock: The session's clock.
    """

    def __init__(self, device: EvdevHandle, clock: Callable[[], float] = time.monotonic) -> None:
        self._device = device
        self.name = str(device.name)
        infos = dict(device.capabilities().get(EV_ABS, ()))
        self._decoder = GamepadDecoder({c: (i.min, i.max) for c, i in infos.items()})
        self._clock = clock
        self._open = True
        self._resync()

    @classmethod
    def open(cls, path: str | None = None,
             clock: Callable[[], float] = time.monotonic) -> Gamepad:
        """Open the gamepad at ``path`` (``/dev/input/eventN``), or the first one found.

        Raises:
            MissingExtraError: evdev is not installed.
            DeviceError: No gamepad is readable, or the file cannot be opened.
        """
        evdev = _evdev()
        if path is None:
            found = find_gamepads()
            if not found:
                raise DeviceError("no gamepad found (sct-sim devices lists what is attached)")
            for other in found[1:]:
                other.close()
        try:
            return cls(found[0] if path is None else evdev.InputDevice(path), clock)
        except OSError as exc:
            raise DeviceError(f"cannot open the gamepad at {path or found[0].path} "
                              f"({exc.strerror or exc}; can this user read it? see "
                              "docs/design.md §11)") from None

    def _resync(self) -> None:
        values = {code: self._device.absinfo(code).value for code in self._decoder.ranges}
        self._decoder.set_state(values, self._device.active_keys())

    def read(self) -> Reading:
        if not self._open:
            raise DeviceError(f"{self.name}: closed")
        try:
            for _ in range(MAX_EVENTS_PER_READ):
                event = self._device.read_one()
                if event is None:
                    break
                self._decoder.feed([(event.type, event.code, event.value)])
            if self._decoder.resync:
                self._resync()
        except OSError as exc:
            self.close()
            raise DeviceError(f"{self.name} stopped answering ({exc.strerror or exc}; "
                              "unplugged?)") from None
        return Reading(self._decoder.command(), self._decoder.take_pressed(), self._clock())

    def close(self) -> None:
        if self._open:
            self._open = False
            try:
                self._device.close()
            except OSError:
                pass  # already gone with the device
