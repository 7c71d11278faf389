"""The session's side of a device: once per control tick, a command and the buttons pressed
(docs/design.md §11).

:class:`DeviceInput` reads a :class:`~sct_sim.devices.Device`, applies the safety rules, then the
person's :class:`~sct_sim.devices.Profile`:

- *stale*: a reading older than :data:`~sct_sim.devices.device.STALE_AFTER_S` gives zero
  command and no buttons (:func:`~sct_sim.devices.device.is_stale`);
- *dead-man*: with the profile's ``dead_man``, no command and no button presses unless the
  dead-man button is held;
- *lost*: a device that raises :class:`~sct_sim.errors.DeviceError` (unplugged) gives zero from
  then on and one notice; the session goes on.

Whenever one of them holds the command the smoothing filter is emptied too, so that nothing of
an old deflection comes back with the input. A lost device stays lost: plugging it in again
needs a new :class:`DeviceInput`.

Buttons are given as *edges*: a press counts once, on the first tick a fresh reading shows the
button down after a fresh reading showed it up. So a held button does not fire again; a button
held through a stall, or already down when the session starts, fires only once it has been let
go and pressed again; and a button pressed without the dead-man does not fire when the
dead-man comes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from sct_sim.devices.device import STALE_AFTER_S, Button, Device, is_stale
from sct_sim.devices.profile import PRESETS, Profile, apply_profile
from sct_sim.errors import DeviceError, one_line

#: Why a tick's command is what it is.
Status = Literal["live", "stale", "dead-man", "lost"]


@dataclass(frozen=True)
class Tick:
    """One control tick's input.

    Attributes:
        command: (3,) in [−1, 1]³, through the profile; zero unless ``status`` is ``"live"``.
        pressed: Buttons that went down this tick (each press once).
        held: Buttons held this tick (empty unless live, except the dead-man itself).
        status: ``"live"``, ``"stale"`` (no fresh reading), ``"dead-man"`` (not held) or
            ``"lost"`` (the device stopped answering).
        notice: One line for the page when the status changed for the worse (None otherwise).
        raw: The fresh reading's command before the profile (what calibration measures), or
            None when there was none (stale or lost).
    """

    command: np.ndarray
    pressed: frozenset[Button] = field(default_factory=frozenset)
    held: frozenset[Button] = field(default_factory=frozenset)
    status: Status = "live"
    notice: str | None = None
    raw: np.ndarray | None = None


class DeviceInput:
    """A device through a profile, with the safety rules (module docstring).

    Args:
        device: What to read; :meth:`close` closes it.
        profile: The person's profile.
        clock: The session's clock, the one the device stamps its readings with.
    """

    def __init__(self, device: Device, profile: Profile = PRESETS["default"],
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.device = device
        self.profile = profile
        self._clock = clock
        self._filtered: np.ndarray | None = None
        self._last_tick: float | None = None
        # Buttons a fresh reading showed up since their last press: only these can fire. None
        # at first, so a button stuck down when the session starts does not fire.
        self._up_seen: frozenset[Button] = frozenset()
        self._status: Status = "live"
        self._lost = False

    @property
    def status(self) -> Status:
        """The last tick's status."""
        return self._status

    def tick(self) -> Tick:
        """Read the device once: this control tick's command and button presses."""
        now = self._clock()
        dt = 0.0 if self._last_tick is None else now - self._last_tick
        self._last_tick = now
        if self._lost:
            return self._idle("lost", None)
        try:
            reading = self.device.read()
        except (DeviceError, OSError) as exc:
            self._lost = True
            self.device.close()
            return self._idle("lost", f"{one_line(exc)}: zero command, the session goes on")
        if is_stale(reading, now):
            return self._idle("stale", f"{self.device.name}: no input for over "
                                       f"{STALE_AFTER_S:g} s: zero command until it answers")
        held = reading.buttons
        enabled = not self.profile.dead_man or Button.DEAD_MAN in held
        pressed = held & self._up_seen
        self._up_seen = frozenset(Button) - held
        if not enabled:
            tick = self._idle("dead-man", f"{self.device.name}: hold the dead-man button to "
                                          "steer")
            return Tick(tick.command, held=held & {Button.DEAD_MAN}, status=tick.status,
                        notice=tick.notice, raw=reading.command)
        command, self._filtered = apply_profile(self.profile, reading.command, self._filtered, dt)
        self._status = "live"
        return Tick(command, pressed, held, "live", raw=reading.command)

    def _idle(self, status: Status, notice: str | None) -> Tick:
        """No command; the filter forgets; a notice when the status changes to this one. Outside
        a live reading no button counts as seen up, so one held through this fires no press."""
        self._filtered = None
        if status != "dead-man":
            self._up_seen = frozenset()
        changed = status != self._status
        self._status = status
        return Tick(np.zeros(3), status=status, notice=notice if changed else None)

    def close(self) -> None:
        """Close the device."""
        if not self._lost:
            self.device.close()
