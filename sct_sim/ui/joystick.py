"""The page's joystick (docs/design.md §8): the knob's command, the hold buttons' and hotkeys'
leases, and the command a tick takes from them and the input channel's keys."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from sct_sim.ui.roles import pilot_only
from sct_sim.ui.session import Session

#: How long one hold-button message keeps its axis deflected, s. The button's release ends it
#: at once (:meth:`JoystickControls.release`); the lease only bounds a lost release, and it is long
#: because a browser busy with software WebGL sends the 20 Hz hold messages up to ~1 s apart.
HOLD_LEASE_S = 1.5
#: How long one hotkey press keeps its axis deflected, s (browser key repeat renews it), when
#: the page's input script is not paired (it sends real key-up: :meth:`JoystickControls.hold`).
KEY_LEASE_S = 0.3
#: A hold button's (or hotkey's) deflection when it slides the red sphere in correction mode
#: (pushes mostly along the path): at full deflection the sphere crossed half the path in
#: ~1.5 s, too fast to stop where one means to. A push that bends keeps full deflection; the
#: knob gives any deflection up to full.
CORRECTION_HOLD = 0.25


class JoystickControls(Session):
    """The session's joystick controls (the knob, the hold buttons, the hotkeys) and the
    command they make for a tick."""

    @property
    def holding(self) -> bool:
        """True while a hold button or hotkey deflects an axis: its lease still runs, or the
        pilot's input script holds something."""
        with self.lock:
            now = time.monotonic()
            return (any(expiry > now for _, expiry, _ in self._leases.values())
                    or self.inputs.holds(self.pilot))

    @pilot_only
    def set_command(self, client: int, u: Any) -> bool:
        """The knob's command (three numbers in [−1, 1]); held until the next call.

        Not validated here: the sim thread rejects bad values (NaN, wrong shape) with a notice
        and sends zeros instead, so garbage from a browser can never stop it.
        """
        self._knob = u
        return True

    @pilot_only
    def hold(self, client: int, axis: int, sign: float, lease_s: float = HOLD_LEASE_S,
             press: int | None = None) -> bool:
        """Deflect one axis fully for ``lease_s`` seconds (called repeatedly while held).

        ``press`` numbers the presses of the axis's buttons (the page counts them, in the
        order the browser sent them): a hold of a press already released (:meth:`release`),
        arriving late, is refused, so a release ends its press whatever order the two messages
        reach the session in. None (the hotkeys, which have no release): a new lease.

        While the browser's input script is paired, viser's hold messages are refused: the
        script sends the buttons' real press and release (viser's release comes up to 0.36 s
        late on a busy page), and a lease would move the axis twice. A hotkey's lease is not:
        the script takes the move keys before viser's hotkeys see them, so one then comes
        from the command palette's *Move* entry, a step the user chose
        (:meth:`~sct_sim.ui.page.TeleopPage._build_commands`).
        """
        if axis not in (0, 1, 2):
            return False
        if press is not None and (press <= self._released.get((client, axis), 0)
                                  or self.inputs.paired(client)):
            return False
        self._leases[axis] = (float(np.sign(sign)), time.monotonic() + lease_s, press)
        return True

    @pilot_only
    def release(self, client: int, axis: int, press: int | None = None) -> bool:
        """End a hold of ``axis`` (the button was released): press ``press`` and every older
        one (None: whatever holds the axis). A newer press that is already held goes on."""
        if press is not None:
            key = (client, axis)
            self._released[key] = max(self._released.get(key, 0), press)
            held = self._leases.get(axis)
            if held is not None and held[2] is not None and held[2] > press:
                return True
        self._leases.pop(axis, None)
        return True

    def _command(self, keys: np.ndarray) -> Any:
        """The page's command this tick: the knob, plus the held buttons' and the input
        channel's ``keys`` (held keys and the gamepad), clipped."""
        now = time.monotonic()
        self._leases = {a: v for a, v in self._leases.items() if v[1] > now}
        if not self._leases and not np.any(keys):
            return self._knob
        held = np.zeros(3)
        for axis, (sign, _, _) in self._leases.items():
            held[axis] = sign
        held = np.clip(held + keys, -1.0, 1.0)
        corr = self.runtime.correction
        if corr is not None:  # a held slide (no bend) goes slower, to place the red sphere
            along, across = corr.split(held)
            if np.any(along) and not np.any(across):
                held = CORRECTION_HOLD * held
        return np.asarray(self._knob, dtype=float) + held  # garbage raises or stays NaN
