"""The state a teleop session shares between its controls: the scenario's simulation, the SCT
and its runtime, who steers, the notice, and what a reload or a reset puts back
(docs/design.md §8).

:class:`Session` is the base of :class:`~sct_sim.ui.app.TeleopApp`; the joystick
(:mod:`sct_sim.ui.joystick`), recording (:mod:`sct_sim.ui.recording`), playback
(:mod:`sct_sim.ui.playback`) and calibration controls and the page's view
(:mod:`sct_sim.ui.view`) build on it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sct_sim.demos import Demo, DemoSet
from sct_sim.devices import DeviceInput, Profile
from sct_sim.errors import SctSimError, one_line
from sct_sim.pairing import check_pairing
from sct_sim.resources import default_sct, shown_path
from sct_sim.sct import DirectTeleop, Runtime, SharedControlTemplate
from sct_sim.sct.correction import CorrectionSettings
from sct_sim.sct.skills import SKILLS, Skill
from sct_sim.sim import get_scenario, load_scenario
from sct_sim.sim.recording import APPROACH, DemoRecorder
from sct_sim.trials import Outcome, OutcomeJudge, Sample
from sct_sim.trials.drink_judge import DrinkJudge, DrinkSample
from sct_sim.ui.input_channel import InputChannels
from sct_sim.ui.limits import MAX_RECORD_S
from sct_sim.ui.roles import Roles
from sct_sim.ui.status import NOTICES
from sct_sim.ui.ticking import ErrorLog

if TYPE_CHECKING:
    from sct_sim.ui.calibration import Calibration

MODES = ("teleop", "correction", "done", "recording", "playback")
#: A teleop session has no time limit; the trials' judge needs a finite one.
NO_TIME_LIMIT_S = 1e12
#: How long a notice stays on the page, s of wall-clock time: long enough to read a line twice.
NOTICE_S = 12.0


def task_of(scenario: str) -> str:
    """The task of a scenario ("pick" or "drink"); InvalidInputError for an unknown name."""
    return get_scenario(scenario).task


class Session:
    """The shared state of one teleop session (see :class:`~sct_sim.ui.app.TeleopApp`).

    Args:
        scenario: Scenario name (see :data:`sct_sim.sim.SCENARIOS`).
        sct_path: SCT file to load (default: the shipped SCT of the scenario's task,
            :func:`~sct_sim.resources.default_sct`). Its skill must be the scenario's task.
        seed: Seed of every reset (the same start each time).
        correction: Settings of correction mode.
        max_record_s: Simulated seconds a recording takes samples for; then it stops taking
            them, says so, and keeps what it has for *Stop & save demo*.
        device: A device on this machine that steers instead of the page's knob, buttons and
            keys, while a browser pilot is connected (docs/design.md §11); None: the page steers.
        profile: The person's input profile for the page's command (None: none, the command as
            the page gives it); a ``device`` has its own.

    Attributes:
        lock: Re-entrant lock guarding the sim, the runtime and the session state.
        sct: The template being executed and corrected.
        sim: The current scenario's simulation.
        runtime: The SCT runtime on :attr:`sim`.
        roles: Who is connected and who steers (:class:`~sct_sim.ui.roles.Roles`).
        notice: The last one-line message for the page (shown for :data:`NOTICE_S`).
        clock: Wall-clock source of the notices' times (tests pass their own).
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
        device: DeviceInput | None = None,
        profile: Profile | None = None,
    ) -> None:
        self.lock = threading.RLock()
        self.max_record_s = float(max_record_s)
        self.device = device
        self.profile = profile
        self._page_filter: np.ndarray | None = None  # the profile's smoothing of the page
        self._calibration: Calibration | None = None  # a calibration running (the page's)
        if sct_path is None:
            sct_path = default_sct(task_of(scenario))
        self.sct = SharedControlTemplate.load(sct_path)
        check_pairing(self.sct, sct_path, scenario)
        # The SCT's corrections when it was loaded or last saved: a switch to another task's
        # SCT is refused while they are not the ones it has (unsaved work).
        self._saved = self._corrections()
        self._switch = False  # the mode button, for the next tick of free teleoperation
        self.seed = int(seed)
        self.correction_settings = correction
        self.roles = Roles()
        # The page script's held keys and gamepad, per browser (sct_sim/ui/input_channel.py).
        self.inputs = InputChannels(steers=self._input_steers)
        self.clock: Callable[[], float] = time.monotonic
        self.notice = ""
        self.geometry_version = 0
        self.scene_version = 0
        self._knob: Any = np.zeros(3)
        # axis -> (sign, expiry, press id); (client, axis) -> the last press id released there:
        # a hold of that press or an older one, arriving late, moves nothing (TeleopApp.hold).
        self._leases: dict[int, tuple[float, float, int | None]] = {}
        self._released: dict[tuple[int, int], int] = {}
        self._trigger = False
        self._geom_key: tuple[Any, Any] = (None, None)
        self._unsaved: DemoSet | None = None  # a recorded demo (with its scene and phases)
        self.tick_errors = ErrorLog("simulation error")
        self._thread: threading.Thread | None = None  # the sim thread (TeleopApp.start)
        self._stop = threading.Event()
        self._load(scenario)

    # ------------------------------------------------------------------ the notice
    @property
    def notice(self) -> str:
        """The last one-line message for the page."""
        return self._notice

    @notice.setter
    def notice(self, text: str) -> None:
        self._notice, self._notice_at = text, self.clock()

    def _shown_notice(self) -> tuple[str, float]:
        """(the notice while it is fresh, else "", when it was said) (caller holds the lock)."""
        fresh = self.clock() - self._notice_at < NOTICE_S
        return (self._notice if fresh else ""), self._notice_at

    # ------------------------------------------------------------------ who steers
    @property
    def clients(self) -> list[int]:
        """Connected client ids, in connection order."""
        return self.roles.clients

    @property
    def pilot(self) -> int | None:
        """The client that steers, or None when nobody is connected."""
        return self.roles.pilot

    @property
    def names(self) -> dict[int, str]:
        """Client id -> ``browser k``, k in order of arrival."""
        return self.roles.names

    @property
    def refused_inputs(self) -> int:
        """Inputs from browsers that do not steer, ignored (see :meth:`is_pilot`)."""
        return self.roles.refused_inputs

    def name(self, client: int | None) -> str:
        """The human name of a client: ``browser k`` for the k-th browser to connect."""
        return self.roles.name(client)

    def is_pilot(self, client: int | None) -> bool:
        """True if ``client`` steers. Every input handler asks this first (under the lock,
        :func:`~sct_sim.ui.roles.pilot_only`), so a False for a browser counts in
        ``refused_inputs``: a watcher's input that arrived and was ignored."""
        return self.roles.is_pilot(client)

    def _input_steers(self, client: int) -> bool:
        """:meth:`is_pilot` for the input channel's thread."""
        with self.lock:
            return self.is_pilot(client)

    def _release_stick(self) -> None:
        """Drop the knob's command and every held axis (caller holds the lock)."""
        self._knob, self._leases, self._page_filter = np.zeros(3), {}, None

    # ------------------------------------------------------------------ scenario
    def _load(self, scenario: str) -> None:
        """(Re)load a scenario. Callers refuse while recording; an open correction is dropped.

        Kept across the reload: the SCT with its committed corrections and their records (they
        belong to the SCT, not the scene) and an unsaved demonstration with its own scene.
        """
        self.sim = load_scenario(scenario, control_dt=0.01)
        self.sim.reset(seed=self.seed)
        self.scenario = scenario
        self.task = task_of(scenario)
        self.runtime = Runtime(self.sim, self.sct, correction=self.correction_settings)
        self._direct: DirectTeleop | None = None
        self._recorder: DemoRecorder | None = None
        self._skill: Skill = SKILLS[self.task]
        self._phase = APPROACH
        self._trigger = self._switch = False
        self._playback: Demo | None = None
        self._playback_names: tuple[str, ...] = ()  # the phases of the demo played back
        self._playback_index = 0
        self._playing = False
        self._resume_state: np.ndarray | None = None
        self._push: tuple[np.ndarray, float] | None = None  # (the path before, command-s)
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
        self._first_move_at: float | None = None  # sim time of the pilot's first command

    def _judge_attempt(self) -> None:
        """Judge how the pick or drink goes (SCT or recording) as the trials do: the result
        line of the status says it (:meth:`result`); a grasp on nothing gets a notice."""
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
        if outcome is not None and outcome.reason in NOTICES[self.task]:
            self.outcome = outcome

    def result(self) -> str | None:
        """How the attempt went, once judged, timed from the pilot's first command after the
        load or reset (caller holds the lock)."""
        if self.outcome is None:
            return None
        t = max(self.outcome.time - (self._first_move_at or 0.0), 0.0)
        return NOTICES[self.task][self.outcome.reason].format(t=t)

    def _sample(self) -> Sample | DrinkSample:
        """What the task's judge looks at after this tick."""
        sim = self.sim
        finger_table = sim.contacts().finger_table
        if self.task == "drink":
            return DrinkSample(sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(),
                               float(sim.rim_distance("mouth")), float(sim.person_force()),
                               finger_table)
        return Sample(sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(), finger_table)

    def _reset_locked(self) -> None:
        self.sim.reset(seed=self.seed)
        self.runtime.reset()
        self._new_attempt()
        self._release_stick()
        self._trigger = self._switch = False
        self._check_geometry()

    def _geometry_key(self) -> tuple[Any, Any]:
        """What the drawn geometry is made of: the constraint and, in correction mode, the
        bent directrix (replaced by each bend; the bent tube is built only when the page
        draws it, not every tick)."""
        rt = self.runtime
        return rt.constraint, rt.correction.mean if rt.correction else None

    def _bump_geometry(self) -> None:
        self._geom_key = self._geometry_key()
        self.geometry_version += 1

    def _check_geometry(self) -> None:
        if any(a is not b for a, b in zip(self._geometry_key(), self._geom_key, strict=True)):
            self._bump_geometry()

    @property
    def mode(self) -> str:
        """One of :data:`MODES`."""
        if self._playback is not None:
            return "playback"
        if self._recorder is not None:
            return "recording"
        return self.runtime.mode

    def _busy(self, *modes: str) -> bool:
        if self.mode in modes:
            self.notice = f"not possible in {self.mode} mode"
            return True
        return False

    # ------------------------------------------------------------------ the SCT's corrections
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
        task = task_of(name)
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
