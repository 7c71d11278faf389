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
from sct_sim.resources import default_sct, shown_path
from sct_sim.sct import (
    DirectTeleop,
    Runtime,
    SharedControlTemplate,
    check_command,
    xyzw_to_wxyz,
)
from sct_sim.sct.correction import CorrectionSettings
from sct_sim.sct.skills import SKILLS, Skill
from sct_sim.sct.template import anchor_site
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import UserTrigger
from sct_sim.sim import SCENARIOS, SimUnstable, get_scenario, load_scenario
from sct_sim.sim.recording import APPROACH, LIFT, DemoRecorder
from sct_sim.trials import Outcome, OutcomeJudge, Sample
from sct_sim.trials.drink_judge import (
    MAX_FACE_FORCE_N,
    MOUTH_REGION_M,
    SPILL_TILT_DEG,
    DrinkJudge,
    DrinkSample,
)
from sct_sim.trials.runner import DRINK_LEASH_M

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

#: A recording takes samples for at most this long by default, and ``--max-record-s`` may
#: allow at most the second, s (a recording holds ~0.2 MB per second).
MAX_RECORD_S = 600.0
MAX_RECORD_LIMIT_S = 3600.0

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
#: The same for a drink (the drink trials' judge, :mod:`sct_sim.trials.drink_judge`).
DRINK_NOTICES = {
    "success": "drunk and brought back in {t:.1f} s",
    "finger_table_contact": OUTCOME_NOTICES["finger_table_contact"],
    "face_contact": f"pressed on the face: more than {MAX_FACE_FORCE_N:g} N at {{t:.1f}} s; "
                    "press Reset to try again",
    "knocked_over": "the cup was knocked over at {t:.1f} s; press Reset to try again",
    "spilled": f"spilled: the cup tipped beyond {SPILL_TILT_DEG:g}° farther than "
               f"{100 * MOUTH_REGION_M:g} cm from the mouth at {{t:.1f}} s; "
               "press Reset to try again",
    "dropped": "the cup was dropped at {t:.1f} s; press Reset to try again",
}
#: Each task's outcome notices, by the judge's reason.
NOTICES = {"pick": OUTCOME_NOTICES, "drink": DRINK_NOTICES}
#: What to do in a state whose constraint does not show it alone, by (skill, state). The
#: pick's states have none: its arrow and its end say it all.
STATE_HINTS = {
    ("drink", "lift"): "lift: push up",
    ("drink", "carry"): "carry: push along the arrow toward your mouth",
    ("drink", "return"): "return: push along the arrow, press Next at its end",
}
#: How a joystick component and sign read to the user: (what to do, the axis's label).
STICK_WORDS = {
    (0, +1): ("push forward", "+x"), (0, -1): ("pull back", "−x"),
    (1, +1): ("push left", "+y"), (1, -1): ("push right", "−y"),
    (2, +1): ("push up", "+z"), (2, -1): ("push down", "−z"),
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
    tilt_deg: float | None = None  # the commanded tilt in a hand-coded tilt state
    has_constraint: bool = True  # False in a hand-coded state: nothing to draw
    stick_mode: str | None = None  # "translation" or "rotation" while recording
    recording_phase: str | None = None  # the phase being recorded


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


def _write_demo(new: DemoSet, text: str | Path) -> tuple[bool, str]:
    """Save the browser demo set ``new`` (one demonstration) to a file, appending to a browser
    demo file of the same scene and phases.

    Returns:
        Whether it was written, and the one-line notice to show.
    """
    path: Path | str = str(text).strip() or "(no path)"
    demos = list(new.demos)
    try:
        path = _user_path(text)
        if path.exists():
            old = DemoSet.load(path)
            same = (old.scene, old.source, old.state_names, old.site_names) == (
                new.scene, "browser", new.state_names, new.site_names)
            if not same:
                return False, (f"{path} holds {old.source} demos of {old.scene} "
                               f"({', '.join(old.state_names)}); not overwritten, choose "
                               "another path")
            demos = [*old.demos, *demos]
        DemoSet(demos=demos, scene=new.scene, source="browser", state_names=new.state_names,
                site_names=new.site_names).save(path)
    except PATH_ERRORS as exc:
        return False, f"could not save the demonstration to {path}: {_reason(exc)}"
    return True, f"saved demonstration {len(demos)} to {path}{_missing_phases(new)}"


def _missing_phases(demos: DemoSet) -> str:
    """The notice's tail naming the phases a recording lacks (learning needs every one)."""
    seen = set(np.unique(demos.demos[-1].phase).tolist())
    missing = [n for k, n in enumerate(demos.state_names) if k not in seen]
    return f" (phases not recorded: {', '.join(missing)})" if missing else ""


def _task(scenario: str) -> str:
    """The task of a scenario ("pick" or "drink"); InvalidInputError for an unknown name."""
    return get_scenario(scenario).task


def check_skill(sct: SharedControlTemplate, path: str | Path, scenario: str) -> None:
    """Raise a one-line InvalidInputError unless the SCT's skill is the scenario's task."""
    task = _task(scenario)
    if sct.name != task:
        raise InvalidInputError(
            f"{shown_path(path)}: an SCT for the {sct.name!r} skill cannot run the {task!r} "
            f"task of scenario {scenario!r} (its shipped SCT: {shown_path(default_sct(task))})"
        )


def tilt_hint(state: TiltState) -> str:
    """The tilt's hint, in the words of its joystick mapping (its axis and direction)."""
    tip, label = STICK_WORDS[(state.axis, int(state.direction))]
    back, _ = STICK_WORDS[(state.axis, -int(state.direction))]
    return f"{state.name}: {tip} ({label}) to tip the cup, {back} to bring it upright"


def skill_sites(skill: Skill) -> tuple[str, ...]:
    """The scene sites a skill's states are placed at (recorded with every sample)."""
    sites: list[str] = []
    for spec in skill.states:
        site = spec.site if isinstance(spec, TiltState) else anchor_site(spec.anchor)
        if site is not None and site not in sites:
            sites.append(site)
    return tuple(sites)


class TeleopApp:
    """One teleop session: a scenario's simulation driven by an SCT from browser commands.

    Args:
        scenario: Scenario name (see :data:`sct_sim.sim.SCENARIOS`).
        sct_path: SCT file to load (default: the shipped SCT of the scenario's task,
            :func:`~sct_sim.resources.default_sct`). Its skill must be the scenario's task.
        seed: Seed of every reset (the same start each time).
        correction: Settings of correction mode.
        max_record_s: Simulated seconds a recording takes samples for; then it stops taking
            them, says so, and keeps what it has for *Stop & save demo*.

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
        sct_path: str | Path | None = None,
        seed: int = 0,
        correction: CorrectionSettings | None = None,
        max_record_s: float = MAX_RECORD_S,
    ) -> None:
        self.lock = threading.RLock()
        self.max_record_s = float(max_record_s)
        if sct_path is None:
            sct_path = default_sct(_task(scenario))
        self.sct = SharedControlTemplate.load(sct_path)
        check_skill(self.sct, sct_path, scenario)
        # The SCT's corrections when it was loaded or last saved: a switch to another task's
        # SCT is refused while they are not the ones it has (unsaved work).
        self._saved = self._corrections()
        self._switch = False  # the mode button, for the next tick of free teleoperation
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
        self._unsaved: DemoSet | None = None  # a recorded demo (with its scene and phases)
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
        self.task = _task(scenario)
        self.runtime = Runtime(self.sim, self.sct, correction=self.correction_settings)
        self._direct: DirectTeleop | None = None
        self._recorder: DemoRecorder | None = None
        self._skill: Skill = SKILLS[self.task]
        self._phase = APPROACH
        self._trigger = self._switch = False
        self._playback: Demo | None = None
        self._playback_index = 0
        self._playing = False
        self._resume_state: np.ndarray | None = None
        self.scene_version += 1
        self._new_attempt()
        self._bump_geometry()

    def _new_attempt(self) -> None:
        """Start judging a new attempt (after a load or a reset) as the trials do."""
        drink = self.task == "drink"
        self._judge: OutcomeJudge | DrinkJudge = (DrinkJudge if drink else OutcomeJudge)(
            time_limit=NO_TIME_LIMIT_S)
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

    def switch_mode(self, client: int) -> bool:
        """The mode button of free teleoperation (recording): the next tick switches the stick
        between translating and rotating the gripper (:class:`~sct_sim.sct.DirectTeleop`)."""
        with self.lock:
            if not self.is_pilot(client):
                return False
            if self._direct is None:
                self.notice = "the mode button works while recording (free teleoperation)"
                return False
            self._switch = True
            return True

    def next_phase(self, client: int) -> bool:
        """While recording: label the samples from now on with the skill's next phase (the
        gripper's first close ends the approach; this advances the phases after it)."""
        with self.lock:
            if not self.is_pilot(client):
                return False
            names = self._skill.state_names
            if self._recorder is None:
                self.notice = "Next phase works while recording a demonstration"
                return False
            if self._phase == APPROACH:
                self.notice = (f"the {names[0]} ends with the grasp: close the gripper "
                               "(Grasp / next) first")
                return False
            if self._phase >= len(names) - 1:
                self.notice = f"{names[-1]} is the last phase: Stop & save demo ends it"
                return False
            self._phase += 1
            self.notice = f"recording the {names[self._phase]} phase"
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
            switch, self._switch = self._switch, False
            try:
                try:
                    u = check_command(self._command())
                except (InvalidInputError, ValueError, TypeError) as exc:
                    self.notice = f"joystick input ignored: {one_line(exc)}"
                    self._knob, u = np.zeros(3), np.zeros(3)
                if self._direct is not None:
                    self._direct.tick(u, trigger, switch)
                else:
                    self.runtime.tick(u, trigger)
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
                self._judge_attempt()
            if self._recorder is not None and self._direct is not None:
                if self._direct.closed and self._phase == APPROACH:
                    self._phase = LIFT  # the first gripper close ends the approach
                d = self._direct
                limit = self.max_record_s - 1e-9  # (a float multiple of control_dt)
                if len(self._recorder) * self.sim.control_dt < limit:
                    self._recorder.record(d.target, d.target_quat, float(d.closed), u,
                                          self._phase)
                    if len(self._recorder) * self.sim.control_dt >= limit:  # said once
                        self.notice = (f"recording stopped at its {self.max_record_s:g} s "
                                       "limit: Stop & save demo keeps it")
            self._check_geometry()
            return True

    def _judge_attempt(self) -> None:
        """Tell the user how the pick or drink goes, with the trials' judgement of the task
        (one notice each)."""
        rt, sim = self.runtime, self.sim
        if len(rt.events) > self._events_seen:  # a transition: does the new state grip?
            self._events_seen = len(rt.events)
            closes = not rt.done and rt.state.gripper == "closed" and rt.state_index > 0 \
                and rt.sct.states[rt.state_index - 1].gripper == "open"
            if closes:
                self._grasp_check_at = rt.events[-1][0] + rt.close_time
        if self._grasp_check_at is not None and sim.time >= self._grasp_check_at - 1e-9:
            self._grasp_check_at = None  # the fingers have had the runtime's close time
            if not sim.grasped():
                self.notice = ("the gripper closed on nothing: press Reset, and bring the "
                               "object between the fingers before Grasp")
        if self.outcome is not None:
            return
        outcome = self._judge.update(self._sample())  # type: ignore[arg-type]
        notices = NOTICES[self.task]
        if outcome is not None and outcome.reason in notices:
            self.outcome = outcome
            self.notice = notices[outcome.reason].format(t=outcome.time)

    def _sample(self) -> Sample | DrinkSample:
        """What the task's judge looks at after this tick."""
        sim = self.sim
        finger_table = sim.contacts().finger_table
        if self.task == "drink":
            return DrinkSample(sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(),
                               float(sim.rim_distance("mouth")), float(sim.person_force()),
                               finger_table)
        return Sample(sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(), finger_table)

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
                try:
                    rt.enter_correction()
                except InvalidInputError as exc:  # a hand-coded state has nothing to bend
                    self.notice = one_line(exc)
                    return False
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
        self._knob, self._leases, self._trigger, self._switch = np.zeros(3), {}, False, False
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
            owner, saved = self.sct, self._corrections()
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
            if ok and self.sct is owner:  # (not if another task's SCT came meanwhile)
                self._saved = saved
        return ok

    def _corrections(self) -> tuple[tuple[Any, ...], ...]:
        """Every state's committed corrections (caller holds the lock)."""
        return tuple(tuple(getattr(state, "corrections", ())) for state in self.sct.states)

    @property
    def unsaved_corrections(self) -> bool:
        """True if the SCT's corrections are not the ones it was loaded or last saved with
        (a commit undone again leaves none unsaved)."""
        with self.lock:
            now, saved = self._corrections(), self._saved
            return len(now) != len(saved) or any(
                len(a) != len(b) or any(x is not y for x, y in zip(a, b, strict=True))
                for a, b in zip(now, saved, strict=True))

    def _sct_for(self, name: str) -> str | None:
        """Before loading scenario ``name``: swap in its task's shipped SCT if the task differs
        (caller holds the lock). A swap is refused while the SCT has unsaved corrections.

        Returns:
            None if refused (the notice says why), else what the notice adds ("" for a
            same-task scenario: the SCT is kept with its corrections).
        """
        task = _task(name)
        if task == self.task:
            return ""
        path = default_sct(task)
        if self.unsaved_corrections:
            self.notice = (f"the {self.sct.name} SCT has unsaved corrections: save it (Files, "
                           f"Save SCT) before loading {name}, which runs the {task} SCT")
            return None
        try:
            sct = SharedControlTemplate.load(path)
        except SctSimError as exc:
            self.notice = f"cannot load {name}: {one_line(exc)}"
            return None
        self.sct = sct
        self._saved = self._corrections()
        return f" with the shipped {task} SCT {shown_path(path)}"

    def set_scenario(self, client: int, name: str) -> bool:
        """Load another scenario (ends playback). One of the same task keeps the SCT; one of
        another task runs that task's shipped SCT, refused while corrections are unsaved."""
        with self.lock:
            if not self.is_pilot(client):
                return False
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

    # ------------------------------------------------------------------ recording
    def start_recording(self, client: int) -> bool:
        """Reset the arm and record free teleoperation (no constraint) as a demonstration.

        The TCP starts with the orientation the SCT's approach ends with; the mode button
        (:meth:`switch_mode`) turns the stick to rotating it and back; the trigger toggles
        the gripper. The phase label follows the scenario's skill: its first state until the
        first close, its second after, and :meth:`next_phase` moves on through the rest. A
        drink's target is leashed to the TCP, as in the drink trials' baseline, and the
        samples record where the skill's sites (the mouth) are.
        """
        with self.lock:
            if not self.is_pilot(client) or self._busy("recording", "playback", "correction"):
                return False
            self.sim.reset(seed=self.seed)
            learned = self.sct.learned_states
            if not learned:
                self.notice = "this SCT has no learned state to take the grasp orientation from"
                return False
            grasp = xyzw_to_wxyz(learned[0].orientations[-1])  # where the approach ends
            leash = DRINK_LEASH_M if self.task == "drink" else None
            self._direct = DirectTeleop(self.sim, grasp, v_max=self.sct.v_max, leash_m=leash)
            self._recorder = DemoRecorder(self.sim, site_names=skill_sites(self._skill))
            self._phase = APPROACH
            self._knob, self._leases, self._trigger = np.zeros(3), {}, False
            self._switch = False
            more = ", Next phase moves on" if len(self._skill.states) > 2 else ""
            self.notice = f"recording: drive freely, grasp toggles the gripper{more}"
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
                    self._unsaved = DemoSet(
                        demos=[recorder.finish()], scene=self.scenario, source="browser",
                        state_names=self._skill.state_names, site_names=recorder.site_names)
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
        ok, notice = _write_demo(unsaved, path)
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
            with_sct: str | None = ""
            if demos.scene != self.scenario:
                with_sct = self._sct_for(demos.scene)
                if with_sct is None:
                    return False
                self._load(demos.scene)
            demo = demos.demos[index]
            if demo.mj_state.shape[1] != self.sim.state_size:
                self.notice = f"{path}: states do not fit the scenario {self.scenario}"
                return False
            self._resume_state = self.sim.state()
            self._playback = demo
            self._trigger = False
            self.seek(client, 0)
            self.notice = (f"playback of demo {index} from {path}: {len(demo)} samples"
                           + (f"; {demos.scene} runs{with_sct}" if with_sct else ""))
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
                outcome=None if self.outcome is None else NOTICES[self.task][
                    self.outcome.reason].format(t=self.outcome.time),
                hint=self._hint(),
                travel_direction=self._travel_direction(),
                names=dict(self.names),
                tilt_deg=None if self._direct else rt.tilt_deg,
                has_constraint=rt.preview_constraint is not None,
                stick_mode=self._direct.mode if self._direct else None,
                recording_phase=None if self._recorder is None else
                self._skill.state_names[self._phase],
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
        if not self._shared_control():
            return None
        state = rt.state
        if isinstance(state, TiltState):  # hand-coded: no constraint, no arrow
            return tilt_hint(state) if rt.holding else "nothing held to tilt"
        if rt.entering:
            return "the arm is outside the constraint: push along the arrow to join it"
        if isinstance(state.transition, UserTrigger) and rt.at_end:
            following = rt.sct.states[rt.state_index + 1 :]
            if following and state.gripper == "open" and following[0].gripper == "closed":
                return "at the grasp pose: press Grasp"
            return f"at the end of the {state.name} constraint: press Grasp / next"
        return STATE_HINTS.get((rt.sct.name, state.name))

    def _travel_direction(self) -> np.ndarray | None:
        """The way along the constraint from the target (the page's arrow), if it goes on."""
        if not self._shared_control() or self.runtime.at_end:
            return None
        return self.runtime.travel_direction

    def display_constraint(self) -> tuple[int, GeneralizedCylinder | None]:
        """The constraint to draw (the live bent one while correcting; None in a hand-coded
        state) and its version."""
        with self.lock:
            return self.geometry_version, self.runtime.preview_constraint
