"""The browser teleop session without the browser: runtime, sim thread and handlers
(docs/design.md §8).

:class:`TeleopApp` owns the simulation, the SCT runtime, the real-time sim thread and one
method per control on the page. The page (:mod:`sct_sim.ui.page`) is a thin layer that calls
these methods from viser callbacks and draws :meth:`TeleopApp.snapshot`; everything here can be
driven and tested without a browser. Its parts: the shared state and who steers
(:mod:`sct_sim.ui.session`, :mod:`sct_sim.ui.roles`), the joystick (:mod:`sct_sim.ui.joystick`),
recording (:mod:`sct_sim.ui.recording`), playback (:mod:`sct_sim.ui.playback`), what the page
shows (:mod:`sct_sim.ui.view`), files (:mod:`sct_sim.ui.files`) and the words
(:mod:`sct_sim.ui.status`).

Threads. The sim thread ticks every ``control_dt`` of wall-clock time; GUI callbacks run in
viser's thread pool; the page redraws from its own thread. All of them take :attr:`lock`
(re-entrant) before touching the sim or the runtime. File reads and writes run outside it, on
data copied under it, so a slow disk never stalls the sim thread.

Who steers. Clients are identified by viser's integer client ids. The first to connect is the
pilot; every handler taking a ``client`` argument ignores (returns False for) the others until
the pilot hands over or disconnects (:func:`~sct_sim.ui.roles.pilot_only`). Handlers report
problems as a one-line :attr:`notice` and return False; they never raise at the GUI.
"""

from __future__ import annotations

import copy
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.devices import PRESETS, Button, Tick, apply_profile
from sct_sim.errors import InvalidInputError, one_line
from sct_sim.sct import SharedControlTemplate, check_command
from sct_sim.sim import SCENARIOS, SimUnstable
from sct_sim.ui.calibration import CalibrationControls
from sct_sim.ui.files import PATH_ERRORS, is_sct, reason, user_path
from sct_sim.ui.joystick import HOLD_LEASE_S, KEY_LEASE_S, JoystickControls
from sct_sim.ui.playback import PlaybackControls
from sct_sim.ui.recording import RecordingControls, skill_sites
from sct_sim.ui.roles import pilot_only
from sct_sim.ui.session import MODES
from sct_sim.ui.snapshot import Snapshot
from sct_sim.ui.status import (
    tilt_hint,
)
from sct_sim.ui.ticking import MAX_LAG_S, STOP_TIMEOUT_S, ErrorLog, pace
from sct_sim.ui.view import SessionView

#: Names other modules, tests and scripts import from here.
__all__ = ["HOLD_LEASE_S", "KEY_LEASE_S", "MAX_LAG_S", "MODES", "STOP_TIMEOUT_S", "ErrorLog",
           "Snapshot", "TeleopApp", "pace", "skill_sites", "tilt_hint"]

#: A push across the path that has moved it less than this fraction of ``gain`` per
#: command-second after this many command-seconds is at a stiff place (:meth:`_watch_stiffness`).
STIFF_FRACTION = 0.25
STIFF_AFTER_CS = 1.0
STIFF_NOTICE = ("the path barely moves here: the demonstrations agree closely (bend where "
                "the tube is wider, or push longer)")


class TeleopApp(JoystickControls, RecordingControls, PlaybackControls, CalibrationControls,
                SessionView):
    """One teleop session: a scenario's simulation driven by an SCT from browser commands.

    Its arguments (scenario, SCT file, seed, correction settings, recording limit) and
    attributes (``lock``, ``sct``, ``sim``, ``runtime``, ``clients``, ``pilot``, ``notice``,
    ...) are :class:`~sct_sim.ui.session.Session`'s.
    """

    # ------------------------------------------------------------------ clients
    def connect(self, client: int) -> None:
        """A browser connected; the first one becomes the pilot."""
        with self.lock:
            self.roles.connect(client)

    def disconnect(self, client: int) -> None:
        """A browser left. A pilot leaving mid-correction discards that correction, and one
        leaving mid-calibration that calibration."""
        self.inputs.forget(client)
        with self.lock:
            if not self.roles.disconnect(client):
                return
            self._release_stick()
            if self._calibration is not None:
                self._calibration = None
                self.notice = "the pilot left during a calibration: it was discarded"
            if self.runtime.correction is not None:
                self.runtime.leave_correction(commit=False)
                self._check_geometry()
                self.notice = "the pilot left during a correction: it was discarded"

    @pilot_only
    def hand_over(self, client: int) -> bool:
        """The pilot gives control to the next connected client."""
        if self.roles.hand_over(client) is None:
            self.notice = "no other browser is connected"
            return False
        self._release_stick()
        # A calibration measures one person's stick: the next pilot's is not it.
        dropped = "; the calibration was discarded" if self._calibration is not None else ""
        self._calibration = None
        self.notice = f"control handed over to {self.name(self.pilot)}{dropped}"
        return True

    # ------------------------------------------------------------------ grasp / next
    @pilot_only
    def trigger(self, client: int) -> bool:
        """Grasp / next state (SCT) or toggle the gripper (recording); used by the next tick."""
        return self._trigger_locked()

    def _trigger_locked(self) -> bool:
        """:meth:`trigger` without the pilot check (caller holds the lock)."""
        if self.mode == "correction":
            self.notice = "leave correction mode first"
            return False
        if self._busy("playback", "done"):  # a trigger kept for later would fire then
            return False
        self._trigger = True
        return True

    # ------------------------------------------------------------------ sim thread
    def step_once(self) -> bool:
        """One control period of the current mode; False if the sim is paused (playback, or
        no browser is connected: the sim waits for one, so a first attempt is not timed from
        start-up)."""
        with self.lock:
            tick = self._read_device()
            if self._playback is not None:
                self._playback_tick()
                return False
            if self.pilot is None:
                return False
            keys, pressed = self.inputs.take(self.pilot, self.sim.control_dt)
            # A pad's sticks rest near, not at, zero: without a profile of the person's, the
            # page script's input gets the default one's dead zone, as a local gamepad does.
            if self.profile is None:
                keys = apply_profile(PRESETS["default"], keys)[0]
            calibrating = self._calibration_tick(tick)  # then the arm holds still
            if not calibrating:
                self._press(pressed if tick is None else tick.pressed)
            trigger, self._trigger = self._trigger and not calibrating, False
            switch, self._switch = self._switch and not calibrating, False
            try:
                try:
                    u = check_command(self._command(keys) if tick is None else tick.command)
                    if tick is None and self.profile is not None:
                        u, self._page_filter = apply_profile(
                            self.profile, u, self._page_filter, self.sim.control_dt)
                except (InvalidInputError, ValueError, TypeError) as exc:
                    self.notice = f"joystick input ignored: {one_line(exc)}"
                    self._knob, u = np.zeros(3), np.zeros(3)
                if calibrating:
                    u = np.zeros(3)
                if self._first_move_at is None and (trigger or np.any(u)):
                    self._first_move_at = self.sim.time  # the attempt's clock starts
                if self._direct is not None:
                    self._direct.tick(u, trigger, switch)
                else:
                    self.runtime.tick(u, trigger)
            except SimUnstable as exc:
                # A demonstration ending in a physics blow-up is not one to learn from: drop
                # it rather than keep a recording the user may save unawares.
                dropped = self._drop_recording()
                self.notice = f"{one_line(exc)}; the scene was reset{dropped}"
                self._reset_locked()
                return True
            self._judge_attempt()
            if self.runtime.correction is not None:
                self._watch_stiffness(u)
            if self._recorder is not None and self._direct is not None:
                self._record_tick(u)
            self._check_geometry()
            return True

    def _read_device(self) -> Tick | None:
        """The local device's input for this tick (None: the page steers). It is read every
        tick, steering or not, so that a press made while nobody watches is spent then and a
        lost device is said at once (caller holds the lock)."""
        if self.device is None:
            return None
        tick = self.device.tick()
        if tick.notice:
            self.notice = tick.notice
        return tick

    def _press(self, pressed: frozenset[Button]) -> None:
        """A local device's button presses: the page's buttons' actions, with their checks
        (caller holds the lock)."""
        if Button.CORRECT in pressed:
            self._toggle_correction_locked()
        if Button.GRASP in pressed:
            self._trigger_locked()
        if Button.MODE in pressed:
            self._switch_mode_locked()
        if Button.NEXT_PHASE in pressed:
            self._next_phase_locked()

    def _watch_stiffness(self, u: np.ndarray) -> None:
        """Say so when a push across the path barely bends it (caller holds the lock).

        Correction moves the softest place of the path ``gain`` metres per command-second and
        a place where the demonstrations agree proportionally less (docs/design.md §4.3): after
        :data:`STIFF_AFTER_CS` command-seconds of one push that moved the path less than
        :data:`STIFF_FRACTION` of that, the page says why instead of showing a bare 0.2 %.
        """
        corr = self.runtime.correction
        assert corr is not None
        _, across = corr.split(np.asarray(u, dtype=float))
        if not np.any(across):
            self._push = None
            return
        if self._push is None:
            self._push = (corr.mean.copy(), 0.0)
        start, pushed = self._push
        pushed += float(np.linalg.norm(across)) * self.sim.control_dt
        self._push = (start, pushed)
        moved = float(np.max(np.linalg.norm(corr.mean - start, axis=1)))
        if pushed >= STIFF_AFTER_CS and moved < STIFF_FRACTION * corr.settings.gain * pushed:
            self.notice = STIFF_NOTICE

    def start(self) -> None:
        """Run the sim in a background thread, paced by the wall clock."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="sct-sim", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the sim thread (returns once it has ended)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=STOP_TIMEOUT_S)
        self._thread = None

    def _loop(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                self.step_once()
            except Exception as exc:  # the session must survive anything a tick throws
                self.tick_errors.report(exc)
                with self.lock:
                    self.notice = f"simulation error: {reason(exc)}"
            next_t, delay = pace(next_t, time.monotonic(), self.sim.control_dt)
            if delay > 0:
                self._stop.wait(delay)


    # ------------------------------------------------------------------ SCT controls
    @pilot_only
    def toggle_correction(self, client: int) -> bool:
        """Enter correction mode, or leave it committing the correction."""
        return self._toggle_correction_locked()

    def _toggle_correction_locked(self) -> bool:
        """:meth:`toggle_correction` without the pilot check (caller holds the lock)."""
        if self._busy("recording", "playback"):
            return False
        rt = self.runtime
        if rt.correction is None:
            try:
                rt.enter_correction()
            except InvalidInputError as exc:  # a hand-coded state has nothing to bend
                self.notice = one_line(exc)
                return False
            self._trigger, self._push = False, None
            self.notice = "correction mode: the arm holds still while you bend its path"
        else:
            record = rt.leave_correction(commit=True)
            self.notice = (
                "correction left without changes" if record is None else
                f"correction committed: deformation {record['deformation_pct']:.1f} %, "
                f"{record['modulation_time_s']:.1f} s"
            )
        self._check_geometry()
        return True

    @pilot_only
    def undo(self, client: int) -> bool:
        """In correction mode discard the open bend; otherwise undo the last committed one.

        The status panel then shows the modulation time of the correction before it (the
        state drops the undone one with its record).
        """
        if self._busy("recording", "playback"):
            return False
        correcting = self.runtime.correction is not None
        done = self.runtime.undo_correction()
        if correcting:
            self.notice = "the open bend was discarded" if done else "nothing bent yet"
        else:
            self.notice = "last correction undone" if done else "no correction to undo"
        self._check_geometry()
        return done

    @pilot_only
    def reset(self, client: int) -> bool:
        """Put the arm back at rest and restart the SCT at its first state."""
        if self._busy("recording", "playback"):
            return False
        self._reset_locked()
        self.notice = "reset"
        return True

    def save(self, client: int, path: str | Path) -> bool:
        """Write the SCT (with its committed corrections) atomically to ``path``.

        An existing file is replaced only if it is an SCT. The file work runs on a copy taken
        under the lock, so a slow disk never stalls the sim thread.
        """
        job = self._sct_to_save(client)
        if job is False:
            return False
        owner, saved, sct, extra = job
        target: Path | str = str(path).strip() or "(no path)"
        try:
            target = user_path(path)
            if target.exists() and not is_sct(target):  # the same rule as the demo save
                notice, ok = f"{target} is not an SCT file; not overwritten", False
            else:
                sct.save(target)
                notice, ok = f"saved the SCT to {target}{extra}", True
        except PATH_ERRORS as exc:
            notice, ok = f"could not save the SCT to {target}: {reason(exc)}", False
        with self.lock:
            self.notice = notice
            if ok and self.sct is owner:  # (not if another task's SCT came meanwhile)
                self._saved = saved
        return ok

    @pilot_only
    def _sct_to_save(self, client: int) -> tuple[SharedControlTemplate, Any,
                                                  SharedControlTemplate, str]:
        """(the SCT, its corrections now, a copy of it to write, the notice's tail)."""
        extra = " (the open correction is not included)" if self.mode == "correction" else ""
        return self.sct, self._corrections(), copy.deepcopy(self.sct), extra

    @pilot_only
    def set_scenario(self, client: int, name: str) -> bool:
        """Load another scenario (ends playback). One of the same task keeps the SCT; one of
        another task runs that task's shipped SCT, refused while corrections are unsaved."""
        if self._busy("recording"):
            return False
        if name not in SCENARIOS:
            self.notice = f"unknown scenario {name!r}; valid: {', '.join(SCENARIOS)}"
            return False
        dropped = self.runtime.correction is not None
        with_sct = self._sct_for(name)
        if with_sct is None:
            return False
        self._load(name)
        self.notice = f"loaded scenario {name}{with_sct}" + (
            "; the open correction was discarded" if dropped else "")
        return True
