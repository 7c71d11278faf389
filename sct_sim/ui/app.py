"""The browser teleop session without the browser: runtime, sim thread and handlers
(docs/design.md §8).

:class:`TeleopApp` owns the simulation, the SCT runtime, the real-time sim thread and one
method per control on the page. The page (:mod:`sct_sim.ui.page`) is a thin layer that calls
these methods from viser callbacks and draws :meth:`TeleopApp.snapshot`; everything here can be
driven and tested without a browser.

Threads. The sim thread ticks every ``control_dt`` of wall-clock time; GUI callbacks run in
viser's thread pool; the page redraws from its own thread. All of them take :attr:`lock`
(re-entrant) before touching the sim or the runtime. File reads and writes run outside it, on
data copied under it, so a slow disk never stalls the sim thread.

Who steers. Clients are identified by viser's integer client ids. The first to connect is the
pilot; every handler taking a ``client`` argument ignores (returns False for) the others until
the pilot hands over or disconnects. Handlers report problems as a one-line :attr:`notice`
and return False; they never raise at the GUI.
"""

from __future__ import annotations

import copy
import logging
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.demos import Demo, DemoSet
from sct_sim.errors import InvalidInputError, SctSimError, one_line
from sct_sim.resources import DEFAULT_SCT
from sct_sim.sct import (
    DirectTeleop,
    Runtime,
    SharedControlTemplate,
    check_command,
    xyzw_to_wxyz,
)
from sct_sim.sct.correction import CorrectionSettings
from sct_sim.sct.transitions import UserTrigger
from sct_sim.sim import SCENARIOS, SimUnstable, load_scenario
from sct_sim.sim.recording import APPROACH, LIFT, DemoRecorder
from sct_sim.trials import Outcome, OutcomeJudge, Sample

#: How long one hold-button message keeps its axis deflected, s. The button's release ends it
#: at once (:meth:`TeleopApp.release`); the lease only bounds a lost release, and it is long
#: because a browser busy with software WebGL sends the 20 Hz hold messages up to ~1 s apart.
HOLD_LEASE_S = 1.5
#: How long one hotkey press keeps its axis deflected, s (browser key repeat renews it).
KEY_LEASE_S = 0.3
#: How long stopping waits for the sim (or redraw) thread to finish its tick, s. Generous: on
#: a loaded machine a tick can take a second, and exiting while a thread is still inside
#: MuJoCo or numpy can crash the interpreter at shutdown.
STOP_TIMEOUT_S = 30.0
#: If the sim thread falls this far behind the wall clock it stops trying to catch up, s.
MAX_LAG_S = 0.25

MODES = ("teleop", "correction", "done", "recording", "playback")
#: A teleop session has no time limit; the trials' judge needs a finite one.
NO_TIME_LIMIT_S = 1e12
#: What the page says when the trials' judge decides how the pick went ({t}: sim seconds).
OUTCOME_NOTICES = {
    "success": "picked: the object is lifted and held, {t:.1f} s after the reset",
    "finger_table_contact": "a finger touched the table at {t:.1f} s; press Reset to try again",
    "knocked_over": "the object was knocked over at {t:.1f} s; press Reset to try again",
    "dropped": "the object was dropped at {t:.1f} s; press Reset to try again",
}
#: A repeating error is summarised in one line at most this often, s (its traceback is logged
#: once): a persistent tick error must not print a traceback 100 times a second.
ERROR_PERIOD_S = 10.0

log = logging.getLogger("sct_sim.ui")


def pace(deadline: float, now: float, dt: float) -> tuple[float, float]:
    """The sim thread's schedule after a tick that was due at ``deadline``: (the next tick's
    deadline, seconds to wait for it). Ahead of the wall clock it waits; behind it by up to
    MAX_LAG_S it keeps the schedule and runs on without waiting, so the ticks catch up; further
    behind (a slow machine) it restarts the schedule from ``now`` instead of racing."""
    deadline += dt
    if deadline - now < -MAX_LAG_S:
        return now, 0.0
    return deadline, max(deadline - now, 0.0)


class ErrorLog:
    """Log the first traceback of each kind of error, then one line per period while it repeats.

    A kind is the exception type and the line it was raised at. Safe to call from any thread.

    Args:
        what: What failed, the start of every line ("simulation error", "page error").
        period_s: Least time between two lines about the same kind.
        clock: Monotonic time source (tests pass their own).
    """

    def __init__(self, what: str, period_s: float = ERROR_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.what, self.period_s, self.clock = what, period_s, clock
        self._lock = threading.Lock()
        self._seen: dict[tuple[str, str, int], list[float]] = {}  # kind -> [last line, repeats]
        self.count = 0  # errors reported in all

    def report(self, exc: BaseException) -> None:
        frames = traceback.extract_tb(exc.__traceback__)
        where = (frames[-1].filename, frames[-1].lineno or 0) if frames else ("", 0)
        key = (type(exc).__name__, *where)
        now = self.clock()
        text = f"{type(exc).__name__}: {_reason(exc)}"
        with self._lock:
            self.count += 1
            entry = self._seen.get(key)
            if entry is None:
                self._seen[key] = [now, 0]
                repeats = -1
            else:
                entry[1] += 1
                if now - entry[0] < self.period_s:
                    return
                repeats, entry[0], entry[1] = int(entry[1]), now, 0
        if repeats < 0:
            log.error("%s: %s", self.what, text, exc_info=exc)
        else:
            log.error("%s: %s (again, %d times in the last %.0f s; traceback logged once)",
                      self.what, text, repeats, self.period_s)


@dataclass(frozen=True)
class Snapshot:
    """What the page shows, copied under the lock so drawing never reads a moving sim."""

    mode: str
    scenario: str
    state: str
    s_hat: float | None
    deformation_pct: float
    modulation_time_s: float | None
    sim_time: float
    tcp_pos: np.ndarray
    target: np.ndarray
    target_quat: np.ndarray
    correction_point: np.ndarray | None
    body_xpos: np.ndarray
    body_xmat: np.ndarray
    notice: str
    pilot: int | None
    geometry_version: int
    scene_version: int
    playback_index: int
    playback_length: int
    playing: bool
    recorded_samples: int
    outcome: str | None = None
    hint: str | None = None
    travel_direction: np.ndarray | None = None
    names: dict[int, str] | None = None


#: What a path typed into the page can raise before any file is touched: ``~nosuchuser/x``
#: (RuntimeError from expanduser), a NUL byte (ValueError), plus the usual file errors.
PATH_ERRORS = (OSError, RuntimeError, ValueError, SctSimError)


def _user_path(text: str | Path) -> Path:
    """The path typed into the page, ``~`` expanded; ValueError if it is blank."""
    text = str(text).strip()
    if not text:
        raise ValueError("no path given")
    return Path(text).expanduser()


def _reason(exc: BaseException) -> str:
    """One line saying why a file operation failed."""
    strerror = getattr(exc, "strerror", None)
    return strerror.splitlines()[0] if strerror else one_line(exc)


def _is_sct(path: Path) -> bool:
    """True if ``path`` loads as an SCT (only such a file may be replaced by Save SCT)."""
    try:
        SharedControlTemplate.load(path)
    except SctSimError:
        return False
    return True


def _write_demo(demo: Demo, scene: str, text: str | Path) -> tuple[bool, str]:
    """Save ``demo`` to a browser demo file (appending to one of the same scene).

    Returns:
        Whether it was written, and the one-line notice to show.
    """
    path: Path | str = str(text).strip() or "(no path)"
    demos = [demo]
    try:
        path = _user_path(text)
        if path.exists():
            old = DemoSet.load(path)
            if old.scene != scene or old.source != "browser":
                return False, (f"{path} holds {old.source} demos of {old.scene}; "
                               "not overwritten, choose another path")
            demos = [*old.demos, demo]
        DemoSet(demos=demos, scene=scene, source="browser").save(path)
    except PATH_ERRORS as exc:
        return False, f"could not save the demonstration to {path}: {_reason(exc)}"
    return True, f"saved demonstration {len(demos)} to {path}"


class TeleopApp:
    """One teleop session: a scenario's simulation driven by an SCT from browser commands.

    Args:
        scenario: Scenario name (see :data:`sct_sim.sim.SCENARIOS`).
        sct_path: SCT file to load (default: the shipped pick SCT).
        seed: Seed of every reset (the same start each time).
        correction: Settings of correction mode.

    Attributes:
        lock: Re-entrant lock guarding the sim, the runtime and the session state.
        sct: The template being executed and corrected.
        sim: The current scenario's simulation.
        runtime: The SCT runtime on :attr:`sim`.
        clients: Connected client ids, in connection order.
        pilot: The client that steers, or None when nobody is connected.
        notice: The last one-line message for the page.
        refused_inputs: Inputs from browsers that do not steer, ignored (see is_pilot).
        geometry_version: Incremented whenever the constraint to draw changes.
        scene_version: Incremented whenever the scenario (the MuJoCo model) is reloaded.
    """

    def __init__(
        self,
        scenario: str = "cup-edge",
        sct_path: str | Path = DEFAULT_SCT,
        seed: int = 0,
        correction: CorrectionSettings | None = None,
    ) -> None:
        self.lock = threading.RLock()
        self.sct = SharedControlTemplate.load(sct_path)
        self.seed = int(seed)
        self.correction_settings = correction
        self.clients: list[int] = []
        self.pilot: int | None = None
        self.notice = ""
        self.refused_inputs = 0
        self.geometry_version = 0
        self.scene_version = 0
        self._knob: Any = np.zeros(3)
        self._leases: dict[int, tuple[float, float]] = {}  # axis -> (sign, expiry)
        self._trigger = False
        self._geom_key: tuple[Any, Any] = (None, None)
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.names: dict[int, str] = {}  # client id -> "browser k", k in order of arrival
        self._arrivals = 0
        self._unsaved: tuple[Demo, str] | None = None  # (demo, the scene it was recorded on)
        self.tick_errors = ErrorLog("simulation error")
        self._load(scenario)

    # ------------------------------------------------------------------ scenario
    def _load(self, scenario: str) -> None:
        """(Re)load a scenario. Callers refuse while recording; an open correction is dropped.

        Kept across the reload: the SCT with its committed corrections and their records (they
        belong to the SCT, not the scene) and an unsaved demonstration with its own scene.
        """
        self.sim = load_scenario(scenario, control_dt=0.01)
        self.sim.reset(seed=self.seed)
        self.scenario = scenario
        self.runtime = Runtime(self.sim, self.sct, correction=self.correction_settings)
        self._direct: DirectTeleop | None = None
        self._recorder: DemoRecorder | None = None
        self._phase = APPROACH
        self._trigger = False
        self._playback: Demo | None = None
        self._playback_index = 0
        self._playing = False
        self._resume_state: np.ndarray | None = None
        self.scene_version += 1
        self._new_attempt()
        self._bump_geometry()

    def _new_attempt(self) -> None:
        """Start judging a new pick (after a load or a reset) as the trials do."""
        self._judge = OutcomeJudge(time_limit=NO_TIME_LIMIT_S)
        self.outcome: Outcome | None = None
        self._events_seen = 0
        self._grasp_check_at: float | None = None  # sim time to check that the grasp holds

    def _bump_geometry(self) -> None:
        rt = self.runtime
        self._geom_key = (rt.constraint, rt.correction.preview if rt.correction else None)
        self.geometry_version += 1

    def _check_geometry(self) -> None:
        rt = self.runtime
        key = (rt.constraint, rt.correction.preview if rt.correction else None)
        if any(a is not b for a, b in zip(key, self._geom_key, strict=True)):
            self._bump_geometry()

    @property
    def mode(self) -> str:
        """One of :data:`MODES`."""
        if self._playback is not None:
            return "playback"
        if self._recorder is not None:
            return "recording"
        return self.runtime.mode

    # ------------------------------------------------------------------ clients
    def connect(self, client: int) -> None:
        """A browser connected; the first one becomes the pilot."""
        with self.lock:
            if client not in self.clients:
                self.clients.append(client)
            if client not in self.names:
                self._arrivals += 1
                self.names[client] = f"browser {self._arrivals}"
            if self.pilot is None:
                self.pilot = client

    def disconnect(self, client: int) -> None:
        """A browser left. A pilot leaving mid-correction discards that correction."""
        with self.lock:
            if client in self.clients:
                self.clients.remove(client)
            self.names.pop(client, None)
            if client != self.pilot:
                return
            self._knob, self._leases = np.zeros(3), {}
            if self.runtime.correction is not None:
                self.runtime.leave_correction(commit=False)
                self._check_geometry()
                self.notice = "the pilot left during a correction: it was discarded"
            self.pilot = self.clients[0] if self.clients else None

    def name(self, client: int | None) -> str:
        """The human name of a client: ``browser k`` for the k-th browser to connect."""
        return self.names.get(client, "nobody") if client is not None else "nobody"

    def is_pilot(self, client: int | None) -> bool:
        """True if ``client`` steers. Every input handler asks this first (under the lock), so
        a False for a browser counts in ``refused_inputs``: a watcher's input that arrived
        and was ignored."""
        if client is not None and client == self.pilot:
            return True
        if client is not None:
            self.refused_inputs += 1
        return False

    @property
    def holding(self) -> bool:
        """True while a hold button or hotkey deflects an axis (its lease still runs)."""
        with self.lock:
            now = time.monotonic()
            return any(expiry > now for _, expiry in self._leases.values())

    def hand_over(self, client: int) -> bool:
        """The pilot gives control to the next connected client."""
        with self.lock:
            if not self.is_pilot(client):
                return False
            others = [c for c in self.clients if c != client]
            if not others:
                self.notice = "no other browser is connected"
                return False
            i = self.clients.index(client)
            later = [c for c in self.clients[i + 1 :] if c != client]
            self.pilot = (later or others)[0]
            self._knob, self._leases = np.zeros(3), {}
            self.notice = f"control handed over to {self.name(self.pilot)}"
            return True

    # ------------------------------------------------------------------ joystick
    def set_command(self, client: int, u: Any) -> bool:
        """The knob's command (three numbers in [−1, 1]); held until the next call.

        Not validated here: the sim thread rejects bad values (NaN, wrong shape) with a notice
        and sends zeros instead, so garbage from a browser can never stop it.
        """
        with self.lock:
            if not self.is_pilot(client):
                return False
            self._knob = u
            return True

    def hold(self, client: int, axis: int, sign: float, lease_s: float = HOLD_LEASE_S) -> bool:
        """Deflect one axis fully for ``lease_s`` seconds (called repeatedly while held)."""
        with self.lock:
            if not self.is_pilot(client) or axis not in (0, 1, 2):
                return False
            self._leases[axis] = (float(np.sign(sign)), time.monotonic() + lease_s)
            return True

    def release(self, client: int, axis: int) -> bool:
        """End a hold of ``axis`` (the button was released)."""
        with self.lock:
            if not self.is_pilot(client):
                return False
            self._leases.pop(axis, None)
            return True

    def _command(self) -> Any:
        now = time.monotonic()
        self._leases = {a: v for a, v in self._leases.items() if v[1] > now}
        if not self._leases:
            return self._knob
        held = np.zeros(3)
        for axis, (sign, _) in self._leases.items():
            held[axis] = sign
        return np.asarray(self._knob, dtype=float) + held  # garbage raises or stays NaN

    def trigger(self, client: int) -> bool:
        """Grasp / next state (SCT) or toggle the gripper (recording); used by the next tick."""
        with self.lock:
            if not self.is_pilot(client):
                return False
            if self.mode == "correction":
                self.notice = "leave correction mode first"
                return False
            if self._busy("playback", "done"):  # a trigger kept for later would fire then
                return False
            self._trigger = True
            return True

    # ------------------------------------------------------------------ sim thread
    def step_once(self) -> bool:
        """One control period of the current mode; False if the sim is paused (playback)."""
        with self.lock:
            if self._playback is not None:
                if self._playing:  # one recorded sample per control period: real time
                    k = min(self._playback_index + 1, len(self._playback) - 1)
                    self.sim.set_state(self._playback.mj_state[k])
                    self._playback_index = k
                    self._playing = k < len(self._playback) - 1
                return False
            trigger, self._trigger = self._trigger, False
            driver: Runtime | DirectTeleop = self._direct or self.runtime
            try:
                try:
                    u = check_command(self._command())
                except (InvalidInputError, ValueError, TypeError) as exc:
                    self.notice = f"joystick input ignored: {one_line(exc)}"
                    self._knob, u = np.zeros(3), np.zeros(3)
                driver.tick(u, trigger)
            except SimUnstable as exc:
                dropped = ""
                if self._recorder is not None:
                    # A demonstration ending in a physics blow-up is not one to learn from:
                    # drop it rather than keep a recording the user may save unawares.
                    self._recorder, self._direct = None, None
                    dropped = "; the recording was dropped"
                self.notice = f"{one_line(exc)}; the scene was reset{dropped}"
                self._reset_locked()
                return True
            if self._direct is None:
                self._judge_pick()
            if self._recorder is not None and self._direct is not None:
                if self._direct.closed:
                    self._phase = LIFT  # 0 before the first gripper close, 1 after
                d = self._direct
                self._recorder.record(d.target, d.target_quat, float(d.closed), u, self._phase)
            self._check_geometry()
            return True

    def _judge_pick(self) -> None:
        """Tell the user how the pick goes, with the trials' judgement (one notice each)."""
        rt, sim = self.runtime, self.sim
        if len(rt.events) > self._events_seen:  # a transition: does the new state grip?
            self._events_seen = len(rt.events)
            if not rt.done and rt.state.gripper == "closed":
                self._grasp_check_at = rt.events[-1][0] + rt.close_time
        if self._grasp_check_at is not None and sim.time >= self._grasp_check_at - 1e-9:
            self._grasp_check_at = None  # the fingers have had the runtime's close time
            if not sim.grasped():
                self.notice = ("the gripper closed on nothing: press Reset, and bring the "
                               "object between the fingers before Grasp")
        if self.outcome is not None:
            return
        sample = Sample(sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(),
                        sim.contacts().finger_table)
        outcome = self._judge.update(sample)
        if outcome is not None and outcome.reason in OUTCOME_NOTICES:
            self.outcome = outcome
            self.notice = OUTCOME_NOTICES[outcome.reason].format(t=outcome.time)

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
                    self.notice = f"simulation error: {_reason(exc)}"
            next_t, delay = pace(next_t, time.monotonic(), self.sim.control_dt)
            if delay > 0:
                self._stop.wait(delay)

    # ------------------------------------------------------------------ SCT controls
    def _busy(self, *modes: str) -> bool:
        if self.mode in modes:
            self.notice = f"not possible in {self.mode} mode"
            return True
        return False

    def toggle_correction(self, client: int) -> bool:
        """Enter correction mode, or leave it committing the correction."""
        with self.lock:
            if not self.is_pilot(client) or self._busy("recording", "playback"):
                return False
            rt = self.runtime
            if rt.correction is None:
                rt.enter_correction()
                self._trigger = False
                self.notice = "correction mode: slide along the path, push across it to bend"
            else:
                record = rt.leave_correction(commit=True)
                self.notice = (
                    "correction left without changes" if record is None else
                    f"correction committed: deformation {record['deformation_pct']:.1f} %, "
                    f"{record['modulation_time_s']:.1f} s"
                )
            self._check_geometry()
            return True

    def undo(self, client: int) -> bool:
        """In correction mode discard the open bend; otherwise undo the last committed one.

        The status panel then shows the modulation time of the correction before it (the
        state drops the undone one with its record).
        """
        with self.lock:
            if not self.is_pilot(client) or self._busy("recording", "playback"):
                return False
            correcting = self.runtime.correction is not None
            done = self.runtime.undo_correction()
            if correcting:
                self.notice = "the open bend was discarded" if done else "nothing bent yet"
            else:
                self.notice = "last correction undone" if done else "no correction to undo"
            self._check_geometry()
            return done

    def _reset_locked(self) -> None:
        self.sim.reset(seed=self.seed)
        self.runtime.reset()
        self._new_attempt()
        self._knob, self._leases, self._trigger = np.zeros(3), {}, False
        self._check_geometry()

    def reset(self, client: int) -> bool:
        """Put the arm back at rest and restart the SCT at its first state."""
        with self.lock:
            if not self.is_pilot(client) or self._busy("recording", "playback"):
                return False
            self._reset_locked()
            self.notice = "reset"
            return True

    def save(self, client: int, path: str | Path) -> bool:
        """Write the SCT (with its committed corrections) atomically to ``path``.

        An existing file is replaced only if it is an SCT. The file work runs on a copy taken
        under the lock, so a slow disk never stalls the sim thread.
        """
        with self.lock:
            if not self.is_pilot(client):
                return False
            sct = copy.deepcopy(self.sct)
            extra = " (the open correction is not included)" if self.mode == "correction" else ""
        target: Path | str = str(path).strip() or "(no path)"
        try:
            target = _user_path(path)
            if target.exists() and not _is_sct(target):  # the same rule as the demo save
                notice, ok = f"{target} is not an SCT file; not overwritten", False
            else:
                sct.save(target)
                notice, ok = f"saved the SCT to {target}{extra}", True
        except PATH_ERRORS as exc:
            notice, ok = f"could not save the SCT to {target}: {_reason(exc)}", False
        with self.lock:
            self.notice = notice
        return ok

    def set_scenario(self, client: int, name: str) -> bool:
        """Load another scenario (ends recording and playback; keeps the SCT)."""
        with self.lock:
            if not self.is_pilot(client):
                return False
            if self._busy("recording"):
                return False
            if name not in SCENARIOS:
                self.notice = f"unknown scenario {name!r}; valid: {', '.join(SCENARIOS)}"
                return False
            dropped = self.runtime.correction is not None
            self._load(name)
            self.notice = f"loaded scenario {name}" + (
                "; the open correction was discarded" if dropped else "")
            return True

    # ------------------------------------------------------------------ recording
    def start_recording(self, client: int) -> bool:
        """Reset the arm and record free teleoperation (no constraint) as a demonstration.

        The TCP keeps the orientation the SCT's approach ends with; the trigger toggles the
        gripper; the phase label is 0 before the first close and 1 after.
        """
        with self.lock:
            if not self.is_pilot(client) or self._busy("recording", "playback", "correction"):
                return False
            self.sim.reset(seed=self.seed)
            grasp = xyzw_to_wxyz(self.sct.states[0].orientations[-1])
            self._direct = DirectTeleop(self.sim, grasp, v_max=self.sct.v_max)
            self._recorder = DemoRecorder(self.sim)
            self._phase = APPROACH
            self._knob, self._leases, self._trigger = np.zeros(3), {}, False
            self.notice = "recording: drive freely, grasp toggles the gripper"
            return True

    def stop_recording(self, client: int, path: str | Path) -> bool:
        """Stop recording (if recording) and save the demonstration to a ``.npz`` file.

        An existing browser demonstration file of the same scene gets the demo appended; any
        other existing file is left untouched and reported. A demo that could not be saved is
        kept, so calling this again with another path retries.
        """
        with self.lock:
            if not self.is_pilot(client):
                return False
            if self._recorder is not None:
                recorder, self._recorder, self._direct = self._recorder, None, None
                try:
                    self._unsaved = (recorder.finish(), self.scenario)
                except InvalidInputError as exc:
                    self.notice = f"nothing recorded: {exc}"
                    self._reset_locked()
                    return False
                self._reset_locked()
            if self._unsaved is None:
                self.notice = "no recorded demonstration to save"
                return False
            # Taken out while the file is written (outside the lock), so a second click
            # cannot append it twice; put back for a retry if the write fails.
            unsaved, self._unsaved = self._unsaved, None
        ok, notice = _write_demo(*unsaved, path)
        with self.lock:
            if not ok and self._unsaved is None:
                self._unsaved = unsaved
                notice += "; the demonstration is kept: give another path and save again"
            self.notice = notice
        return ok

    # ------------------------------------------------------------------ playback
    def load_playback(self, client: int, path: str | Path, index: int = 0) -> bool:
        """Pause the sim and show demonstration ``index`` of a file at its first sample.

        A file recorded on another known scenario loads that scenario first.
        """
        with self.lock:
            if not self.is_pilot(client) or self._busy("recording", "correction"):
                return False
        try:  # read outside the lock: a slow disk must not stall the sim thread
            path = _user_path(path)
            demos: DemoSet | None = DemoSet.load(path)
        except PATH_ERRORS as exc:
            demos, reason = None, _reason(exc)
        with self.lock:  # the session may have changed meanwhile: check again
            if not self.is_pilot(client) or self._busy("recording", "correction"):
                return False
            if demos is None:
                self.notice = f"could not load the demonstrations: {reason}"
                return False
            if not 0 <= index < len(demos.demos):
                count = len(demos.demos)
                self.notice = (f"{path} has {count} demo{'s' if count != 1 else ''}; "
                               f"index {index} is out of range")
                return False
            if demos.scene not in SCENARIOS:
                self.notice = f"{path} was recorded on an unknown scene {demos.scene!r}"
                return False
            if self._playback is not None:
                self.stop_playback(client)
            if demos.scene != self.scenario:
                self._load(demos.scene)
            demo = demos.demos[index]
            if demo.mj_state.shape[1] != self.sim.state_size:
                self.notice = f"{path}: states do not fit the scenario {self.scenario}"
                return False
            self._resume_state = self.sim.state()
            self._playback = demo
            self._trigger = False
            self.seek(client, 0)
            self.notice = f"playback of demo {index} from {path}: {len(demo)} samples"
            return True

    def seek(self, client: int, index: int) -> bool:
        """Show sample ``index`` (clipped) of the demonstration being played back."""
        with self.lock:
            if not self.is_pilot(client) or self._playback is None:
                return False
            k = int(np.clip(int(index), 0, len(self._playback) - 1))
            self.sim.set_state(self._playback.mj_state[k])
            self._playback_index = k
            self._playing = False
            return True

    def play(self, client: int, on: bool = True) -> bool:
        """Run the playback forward in real time from the current sample (or pause it)."""
        with self.lock:
            if not self.is_pilot(client) or self._playback is None:
                return False
            self._playing = bool(on) and self._playback_index < len(self._playback) - 1
            return True

    def stop_playback(self, client: int) -> bool:
        """Leave playback: the sim resumes exactly where it was paused."""
        with self.lock:
            if not self.is_pilot(client) or self._playback is None:
                return False
            assert self._resume_state is not None
            self.sim.set_state(self._resume_state)
            self._playback, self._resume_state, self._playing = None, None, False
            self._trigger = False
            self.notice = "playback stopped"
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
            return Snapshot(
                mode=self.mode,
                scenario=self.scenario,
                state=self._direct.state_name if self._direct else rt.state.name,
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
                notice=self.notice,
                pilot=self.pilot,
                geometry_version=self.geometry_version,
                scene_version=self.scene_version,
                playback_index=self._playback_index,
                playback_length=0 if self._playback is None else len(self._playback),
                playing=self._playing,
                recorded_samples=0 if self._recorder is None else len(self._recorder),
                outcome=None if self.outcome is None else OUTCOME_NOTICES[
                    self.outcome.reason].format(t=self.outcome.time),
                hint=self._hint(),
                travel_direction=self._travel_direction(),
                names=dict(self.names),
            )

    def _shared_control(self) -> bool:
        """True while the SCT drives the arm (not correcting, recording, playing or done)."""
        # A target that is not finite (never made by a tick, but a snapshot must not raise
        # on one) has no place along the constraint.
        finite = bool(np.all(np.isfinite(self.runtime.target)))
        return self.mode == "teleop" and self._direct is None and finite

    def _hint(self) -> str | None:
        """What to do next, when the constraint alone does not show it (caller holds the lock)."""
        rt = self.runtime
        if self._shared_control() and rt.entering:
            return "the arm is outside the constraint: push along the arrow to join it"
        if not self._shared_control() or not isinstance(rt.state.transition, UserTrigger):
            return None
        if not rt.at_end:
            return None
        following = rt.sct.states[rt.state_index + 1 :]
        if following and rt.state.gripper == "open" and following[0].gripper == "closed":
            return "at the grasp pose: press Grasp"
        return f"at the end of the {rt.state.name} constraint: press Grasp / next state"

    def _travel_direction(self) -> np.ndarray | None:
        """The way along the constraint from the target (the page's arrow), if it goes on."""
        if not self._shared_control() or self.runtime.at_end:
            return None
        return self.runtime.travel_direction

    def display_constraint(self) -> tuple[int, GeneralizedCylinder]:
        """The constraint to draw (the live bent one while correcting) and its version."""
        with self.lock:
            return self.geometry_version, self.runtime.preview_constraint
