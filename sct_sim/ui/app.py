"""The browser teleop session without the browser: runtime, sim thread and handlers
(docs/design.md §8).

:class:`TeleopApp` owns the simulation, the SCT runtime, the real-time sim thread and one
method per control on the page. The page (:mod:`sct_sim.ui.page`) is a thin layer that calls
these methods from viser callbacks and draws :meth:`TeleopApp.snapshot`; everything here can be
driven and tested without a browser. Its parts: the shared state and who steers
(:mod:`sct_sim.ui.session`, :mod:`sct_sim.ui.roles`), recording (:mod:`sct_sim.ui.recording`),
playback (:mod:`sct_sim.ui.playback`), files (:mod:`sct_sim.ui.files`) and the words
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

from sct_sim.constraints import Constraint
from sct_sim.devices import PRESETS, STALE_AFTER_S, Button, Tick, apply_profile
from sct_sim.errors import InvalidInputError, one_line
from sct_sim.sct import SharedControlTemplate, check_command
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import UserTrigger
from sct_sim.sim import SCENARIOS, SimUnstable
from sct_sim.ui.calibration import CalibrationControls
from sct_sim.ui.files import PATH_ERRORS, is_sct, reason, user_path
from sct_sim.ui.playback import PlaybackControls
from sct_sim.ui.recording import RecordingControls, skill_sites
from sct_sim.ui.roles import pilot_only
from sct_sim.ui.session import MODES
from sct_sim.ui.snapshot import Snapshot
from sct_sim.ui.status import (
    MODE_HINTS,
    STATE_HINTS,
    arrow_hint,
    input_words,
    recording_hint,
    tilt_hint,
)
from sct_sim.ui.ticking import MAX_LAG_S, STOP_TIMEOUT_S, ErrorLog, pace

#: Names other modules, tests and scripts import from here.
__all__ = ["HOLD_LEASE_S", "KEY_LEASE_S", "MAX_LAG_S", "MODES", "STOP_TIMEOUT_S", "ErrorLog",
           "Snapshot", "TeleopApp", "pace", "skill_sites", "tilt_hint"]

#: How long one hold-button message keeps its axis deflected, s. The button's release ends it
#: at once (:meth:`TeleopApp.release`); the lease only bounds a lost release, and it is long
#: because a browser busy with software WebGL sends the 20 Hz hold messages up to ~1 s apart.
HOLD_LEASE_S = 1.5
#: How long one hotkey press keeps its axis deflected, s (browser key repeat renews it), when
#: the page's input script is not paired (it sends real key-up: :meth:`TeleopApp.hold`).
KEY_LEASE_S = 0.3
#: A hold button's (or hotkey's) deflection when it slides the red sphere in correction mode
#: (pushes mostly along the path): at full deflection the sphere crossed half the path in
#: ~1.5 s, too fast to stop where one means to. A push that bends keeps full deflection; the
#: knob gives any deflection up to full.
CORRECTION_HOLD = 0.25
#: A push across the path that has moved it less than this fraction of ``gain`` per
#: command-second after this many command-seconds is at a stiff place (:meth:`_watch_stiffness`).
STIFF_FRACTION = 0.25
STIFF_AFTER_CS = 1.0
STIFF_NOTICE = ("the path barely moves here: the demonstrations agree closely (bend where "
                "the tube is wider, or push longer)")


class TeleopApp(RecordingControls, PlaybackControls, CalibrationControls):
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

    @property
    def holding(self) -> bool:
        """True while a hold button or hotkey deflects an axis: its lease still runs, or the
        pilot's input script holds something."""
        with self.lock:
            now = time.monotonic()
            return (any(expiry > now for _, expiry, _ in self._leases.values())
                    or self.inputs.holds(self.pilot))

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

    # ------------------------------------------------------------------ joystick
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

    # ------------------------------------------------------------------ display
    def snapshot(self) -> Snapshot:
        """A consistent copy of everything the page shows."""
        with self.lock:
            rt, d = self.runtime, self.sim.data
            corr = rt.correction
            if corr is not None:
                modulation: float | None = corr.modulation_time
            else:
                last = rt.last_correction
                modulation = last.get("modulation_time_s") if last else None
            driver = self._direct or rt
            notice, notice_at = self._shown_notice()
            return Snapshot(
                mode=self.mode,
                scenario=self.scenario,
                state=self._state_name(),
                s_hat=None if corr is None else corr.s_hat,
                deformation_pct=float(rt.deformation_pct),
                modulation_time_s=modulation,
                sim_time=self.sim.time,
                tcp_pos=self.sim.tcp_pose()[0],
                target=np.array(driver.target, dtype=float),
                target_quat=np.array(driver.target_quat, dtype=float),
                correction_point=rt.correction_point,
                body_xpos=d.xpos.copy(),
                body_xmat=d.xmat.copy(),
                notice=notice,
                notice_at=notice_at,
                pilot=self.pilot,
                geometry_version=self.geometry_version,
                scene_version=self.scene_version,
                playback_index=self._playback_index,
                playback_length=0 if self._playback is None else len(self._playback),
                playing=self._playing,
                recorded_samples=0 if self._recorder is None else len(self._recorder),
                outcome=self.result(),
                hint=self._hint(),
                travel_direction=self._travel_direction(),
                names=dict(self.names),
                tilt_deg=None if self._direct else rt.tilt_deg,
                has_constraint=rt.has_constraint,
                stick_mode=self._direct.mode if self._direct else None,
                recording_phase=None if self._recorder is None else
                self._skill.state_names[self._phase],
                input_line=self._input_line(),
                calibrating=self._calibration is not None,
            )

    def _input_line(self) -> str:
        """Which input steers, for the status (caller holds the lock)."""
        device = self.device
        if device is None:
            return input_words(None, "live", None if self.profile is None else
                               self.profile.name, True, STALE_AFTER_S)
        return input_words(device.device.name, device.status, device.profile.name,
                           self.pilot is not None, STALE_AFTER_S)

    def _state_name(self) -> str:
        """The state (or phase) the status names: the demonstration's own phase while one is
        played back, the phase being recorded, else the SCT's state."""
        if self._playback is not None:
            return self._playback_names[int(self._playback.phase[self._playback_index])]
        if self._direct is not None:
            return self._direct.state_name
        return self.runtime.state.name

    def _shared_control(self) -> bool:
        """True while the SCT drives the arm (not correcting, recording, playing or done)."""
        # A target that is not finite (never made by a tick, but a snapshot must not raise
        # on one) has no place along the constraint.
        finite = bool(np.all(np.isfinite(self.runtime.target)))
        return self.mode == "teleop" and self._direct is None and finite

    def _hint(self) -> str | None:
        """What to do next, in every mode and state (caller holds the lock)."""
        rt = self.runtime
        if self._recorder is not None:
            return recording_hint(self._skill.state_names, self._phase)
        if self.mode in MODE_HINTS:
            return MODE_HINTS[self.mode]
        if not self._shared_control():
            return None
        state = rt.state
        if isinstance(state, TiltState):  # hand-coded: no constraint, no arrow
            return tilt_hint(state) if rt.holding else "nothing held to tilt"
        if rt.entering:
            return "the arm is outside the constraint: push along the arrow to join it"
        following = rt.sct.states[rt.state_index + 1 :]
        grasps = bool(following) and state.gripper == "open" and following[0].gripper == "closed"
        if rt.at_end:
            if not isinstance(state.transition, UserTrigger):
                return f"at the end of the {state.name}: hold still, it goes on by itself"
            if grasps:
                return "at the grasp pose: press Grasp"
            return f"at the end of the {state.name} constraint: press Grasp / next"
        return STATE_HINTS.get((rt.sct.name, state.name)) or arrow_hint(state.name, grasps)

    def _travel_direction(self) -> np.ndarray | None:
        """The way along the constraint from the target (the page's arrow), if it goes on."""
        if not self._shared_control() or self.runtime.at_end:
            return None
        return self.runtime.travel_direction

    def display_constraint(self) -> tuple[int, Constraint | None]:
        """The constraint to draw (the live bent one while correcting; None in a hand-coded
        state) and its version."""
        with self.lock:
            return self.geometry_version, self.runtime.preview_constraint
