"""The page's calibration step (#27 item 2, docs/design.md §11): the pilot moves the stick to
its limits every way and lets it go; the session measures each axis's range, centre and the
dead zone with :func:`~sct_sim.devices.profile.calibrate` and saves the profile, which
``sct-sim teleop --profile PATH`` loads.

What is measured is the raw reading before any profile: the browser gamepad's sticks (without
held keys or buttons, :meth:`~sct_sim.ui.input_channel.InputChannels.sticks`) or a local
device's reading (:attr:`~sct_sim.devices.Tick.raw`). The readings of the last
:data:`REST_S` before *Finish* are the stick at rest, all of them its limits. The arm holds
still throughout (:meth:`~sct_sim.ui.app.TeleopApp.step_once` gives zero command and drops
presses while a calibration runs).
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace
from pathlib import Path
from typing import Literal

import numpy as np

from sct_sim.devices import PRESETS, Profile, Tick, save_profile
from sct_sim.devices.profile import AXIS_NAMES, PROFILE_FILE, calibrate
from sct_sim.errors import InvalidInputError
from sct_sim.fileio import check_outputs
from sct_sim.ui.files import PATH_ERRORS, reason, user_path
from sct_sim.ui.roles import pilot_only
from sct_sim.ui.session import Session

#: Where the page saves a calibrated profile unless told otherwise (under ``out/`` of the
#: folder the server was started in, like the page's other saves).
PROFILE_SAVE_PATH = "out/input_profile.json"
#: The last seconds of readings before *Finish*: the stick let go.
REST_S = 0.5
#: Fewest readings at rest (at the 100 Hz control rate, a fifth of REST_S).
MIN_REST_READINGS = 10
#: Readings kept at most (two minutes at 100 Hz): a calibration left running keeps its memory
#: bounded and its oldest readings go.
MAX_READINGS = 12000
#: A dead zone above this means the stick was still moving in the rest window (a resting stick
#: measures ~0.02): the calibration is refused rather than saved.
MAX_DEAD_ZONE = 0.5


class Calibration:
    """The readings of one calibration run.

    Args:
        source: What is calibrated, as the notices say it ("the browser gamepad", a device's
            name).
        base: The profile the calibration changes (its other settings stay).
    """

    def __init__(self, source: str, base: Profile) -> None:
        self.source, self.base = source, base
        self._readings: deque[tuple[float, np.ndarray]] = deque(maxlen=MAX_READINGS)

    def __len__(self) -> int:
        return len(self._readings)

    def add(self, at: float, raw: np.ndarray | None) -> None:
        """One reading (3,) at time ``at`` (None: the device gave none this tick)."""
        if raw is not None:
            self._readings.append((float(at), np.asarray(raw, dtype=float).copy()))

    def finish(self, now: float, name: str) -> Profile:
        """The profile calibrated from the readings, named ``name``.

        Raises:
            InvalidInputError: Too few readings at rest, no axis moved to its limits both ways,
                or the stick still moving at the end (one line saying what to do).
        """
        times = np.array([t for t, _ in self._readings])
        values = np.array([v for _, v in self._readings]).reshape(-1, 3)
        rest = values[times >= now - REST_S] if len(times) else values
        if len(rest) < MIN_REST_READINGS:
            raise InvalidInputError(
                f"calibration of {self.source}: too few readings in the last {REST_S:g} s "
                "(is the gamepad connected and the page in front?)")
        fitted = calibrate(self.base, rest, values)
        if fitted.dead_zone > MAX_DEAD_ZONE:
            raise InvalidInputError(
                f"calibration of {self.source}: the stick still moved in the last {REST_S:g} s; "
                "let go of it, then finish again")
        return replace(fitted, name=name)


def measured_words(profile: Profile) -> str:
    """What a calibration measured, for the notice: each raw axis's range and centre, and the
    dead zone."""
    axes = ", ".join(
        f"{AXIS_NAMES[i]} {profile.low[i]:+.2f}…{profile.high[i]:+.2f} (centre "
        f"{profile.centre[i]:+.2f})" for i in range(3))
    return f"{axes}, dead zone {profile.dead_zone:.2f}"


class CalibrationControls(Session):
    """The session's *Calibrate* / *Finish calibration* button and the calibration's part of a
    tick."""

    @property
    def calibrating(self) -> bool:
        """True while a calibration runs (the arm holds still)."""
        return self._calibration is not None

    @pilot_only
    def start_calibration(self, client: int) -> bool:
        """Start measuring the local device, or else this browser's gamepad, from the next
        tick; the arm holds still until :meth:`finish_calibration`."""
        if self._calibration is not None:
            self.notice = "a calibration is running: press Finish calibration"
            return False
        if self._busy("recording", "playback", "correction"):
            return False
        if self.device is not None:
            source, base = self.device.device.name, self.device.profile
        elif self.inputs.paired(client):
            source, base = "the browser gamepad", self.profile or PRESETS["default"]
        else:
            self.notice = ("calibration needs the page's input script (it did not load in this "
                           "browser) or a --device")
            return False
        self._calibration = Calibration(source, base)
        self.notice = (f"calibrating {source}: move the stick(s) to their limits every way, let "
                       "go, then press Finish calibration (the arm holds still)")
        return True

    def finish_calibration(self, client: int, path: str | Path) -> bool:
        """Measure, save the profile atomically to ``path`` (replacing only a profile file) and
        use it from the next tick. The file work runs outside the lock."""
        job = self._calibrated(client, path)
        if job is False:
            return False
        run, profile, target = job
        try:
            check_outputs([("the profile file", target, PROFILE_FILE)])
            save_profile(profile, target)
            notice, ok = (f"calibrated {run.source}: {measured_words(profile)}; saved to "
                          f"{target} (sct-sim teleop --profile {target}), in use now"), True
        except (InvalidInputError, *PATH_ERRORS) as exc:
            notice, ok = f"could not save the profile to {target}: {reason(exc)}", False
        with self.lock:
            self.notice = notice
            if ok:
                self._use_profile(profile)
        return ok

    @pilot_only
    def _calibrated(self, client: int, path: str | Path
                    ) -> tuple[Calibration, Profile, Path] | Literal[False]:
        """End the run: (it, the profile measured, the absolute path) or False with a notice
        (the run ends either way: pressing Calibrate again starts a new one)."""
        run, self._calibration = self._calibration, None
        if run is None:
            self.notice = "no calibration is running: press Calibrate first"
            return False
        try:
            target = user_path(path)
            return run, run.finish(self.sim.time, target.stem), target
        except (InvalidInputError, *PATH_ERRORS) as exc:
            self.notice = reason(exc)
            return False

    def _use_profile(self, profile: Profile) -> None:
        """The calibrated profile steers what it was measured on (caller holds the lock)."""
        if self.device is not None:
            self.device.profile = profile
        else:
            self.profile, self._page_filter = profile, None

    def _calibration_tick(self, tick: Tick | None) -> bool:
        """While a calibration runs: take this tick's raw reading and say so (the caller then
        gives the arm zero command and drops presses). Caller holds the lock."""
        run = self._calibration
        if run is None:
            return False
        run.add(self.sim.time, self.inputs.sticks(self.pilot) if tick is None else tick.raw)
        return True
