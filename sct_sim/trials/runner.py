"""One trial, run headless: reset, a simulated pilot drives, the judge decides
(docs/design.md §6.1; a drinking scenario's trial: :mod:`sct_sim.trials.drink_trial`).

A trial resets the scenario (object and start-pose jitter from the trial's seed), lets a
:class:`~sct_sim.users.Pilot` drive either the SCT runtime or the unconstrained baseline
(:class:`~sct_sim.sct.DirectTeleop`), and classifies the outcome with
:class:`~sct_sim.trials.judge.OutcomeJudge`. Seeding: see :mod:`sct_sim.trials.stats`.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from threadpoolctl import ThreadpoolController, threadpool_limits

from sct_sim.errors import InvalidInputError
from sct_sim.pairing import check_pairing
from sct_sim.resources import DEFAULT_SCT, default_sct
from sct_sim.sct import (
    DirectTeleop,
    Runtime,
    SctState,
    SharedControlTemplate,
    xyzw_to_wxyz,
)
from sct_sim.sim import SimUnstable, get_scenario, load_scenario
from sct_sim.sim.placement import placement_checker
from sct_sim.trials.drink_judge import DRINK_FAILURE_REASONS
from sct_sim.trials.drink_trial import run_drink_trial
from sct_sim.trials.judge import FAILURE_REASONS, OutcomeJudge, Sample
from sct_sim.users import PilotTask, SimulatedUser, observe, pilot_for
from sct_sim.users.drink_pilot import DrinkPilot

#: The drink baseline's target stays this near the measured TCP, m: two ticks of the arm's
#: fastest motion, enough for it to follow at full speed.
DRINK_LEASH_M = 0.03
#: The SCT state whose last orientation the baseline holds (the demonstrations' grasp).
GRASP_STATE = "approach"


def grasp_quat(sct: SharedControlTemplate, path: object = None) -> np.ndarray:
    """The demonstrations' grasp orientation (w, x, y, z): the last orientation of the SCT's
    ``approach`` state, stored scalar-last (xyzw) in the file.

    Raises:
        InvalidInputError: If the SCT has no ``approach`` state (the pilot and the baseline
            both rely on it).
    """
    names = [s.name for s in sct.states]
    if GRASP_STATE not in names:
        where = f"{path}: " if path is not None else ""
        raise InvalidInputError(
            f"{where}trials need an SCT state named {GRASP_STATE!r} (the approach to the grasp), "
            f"this one has {names}"
        )
    state = sct.state(GRASP_STATE)
    if not isinstance(state, SctState):
        where = f"{path}: " if path is not None else ""
        raise InvalidInputError(f"{where}the {GRASP_STATE!r} state must be a learned one")
    return xyzw_to_wxyz(state.orientations[-1])


@dataclass(frozen=True)
class TrialConfig:
    """What a run of trials does.

    Attributes:
        scenario: Scenario name.
        user: Pilot name (:data:`~sct_sim.users.PILOTS`).
        sct: SCT file to drive through, or None for the baseline (direct teleoperation with the
            orientation and speed of the scenario's shipped SCT, :func:`default_sct`; for a
            drink, with the mode button that switches the stick to rotations).
        time_limit: Trial length, s.
        object_xy: Fixed object (x, y), or None for the scenario's placement with jitter.
    """

    scenario: str = "cup-edge"
    user: str = "expert"
    sct: str | None = str(DEFAULT_SCT)
    time_limit: float = 30.0
    object_xy: tuple[float, float] | None = None

    def validate(self) -> None:
        """Raise a one-line :class:`~sct_sim.errors.SctSimError` on anything wrong, before any
        worker starts: scenario, user, time limit, SCT file and states, object placement."""
        get_scenario(self.scenario)
        make_pilot(self)
        if not (math.isfinite(self.time_limit) and self.time_limit > 0):
            raise InvalidInputError(
                f"time limit must be a finite number > 0 s, got {self.time_limit}"
            )
        path = self.sct if self.sct is not None else default_sct(get_scenario(self.scenario).task)
        sct = SharedControlTemplate.load(path)
        grasp_quat(sct, path)
        check_pairing(sct, path, self.scenario)
        if self.object_xy is not None:
            placement_checker(self.scenario).check(self.object_xy)

    def runner_key(self) -> TrialConfig:
        """The configuration without the placement: one runner serves every placement."""
        return replace(self, object_xy=None)


def make_pilot(config: TrialConfig) -> SimulatedUser:
    """The configuration's pilot, made for its scenario's task (one-line errors: an unknown
    name, a pilot that cannot do the task)."""
    scenario = get_scenario(config.scenario)
    task = PilotTask(scenario.task, scenario.grasp_height, mode_switching=config.sct is None)
    return pilot_for(config.user, task)


def failure_reasons(scenario: str) -> tuple[str, ...]:
    """The failure reasons of a scenario's task, in its judge's order."""
    return DRINK_FAILURE_REASONS if get_scenario(scenario).task == "drink" else FAILURE_REASONS


class TickObserver(Protocol):
    """Watches a trial without changing it (``sct-sim trials --record``, ``--video``): called
    once the trial is reset, after every control tick with the pilot's command, and with the
    record when it ends."""

    def start(self, sim: Any, ctl: Runtime | DirectTeleop) -> None: ...

    def tick(self, u: np.ndarray) -> None: ...

    def finish(self, record: dict[str, Any]) -> None: ...


def _observed(observer: TickObserver | None, record: dict[str, Any]) -> dict[str, Any]:
    if observer is not None:
        observer.finish(record)
    return record


class TrialRunner:
    """Loads a scenario, SCT and pilot once and runs trials on them.

    Args:
        config: The run's configuration.
    """

    def __init__(self, config: TrialConfig) -> None:
        with threadpool_limits(limits=1):  # see run()
            self._load(config)
        self._threadpools = ThreadpoolController()
        self._modules_seen = len(sys.modules)

    def _load(self, config: TrialConfig) -> None:
        self.config = config
        self.sim = load_scenario(config.scenario)
        path = config.sct if config.sct else default_sct(get_scenario(config.scenario).task)
        self.sct = SharedControlTemplate.load(path)
        self.grasp_quat = grasp_quat(self.sct, path)
        self.pilot = make_pilot(config)

    def run(self, seed: int, object_xy: tuple[float, float] | None = None,
            observer: TickObserver | None = None) -> dict[str, Any]:
        """One trial; returns its record (see :func:`~sct_sim.trials.run_trials` for the
        fields). ``object_xy`` overrides the configuration's placement; ``observer`` watches.

        BLAS and OpenMP run single-threaded here and while the runner loads: the thread count
        changes the order of the floating-point sums in the SCT's linear algebra and Ray's
        workers have one thread, so this keeps records bit-identical whichever executor runs
        them (and one trial per worker already keeps the cores busy). The thread pools are
        found once (finding them takes milliseconds, a few % of a trial), again only after
        something new was imported (an observer's renderer, say).
        """
        if len(sys.modules) != self._modules_seen:
            self._threadpools = ThreadpoolController()
            self._modules_seen = len(sys.modules)
        with self._threadpools.limit(limits=1):
            return self._run(seed, object_xy, observer)

    def _run(self, seed: int, object_xy: tuple[float, float] | None,
             observer: TickObserver | None = None) -> dict[str, Any]:
        sim, cfg = self.sim, self.config
        sim.reset(seed=seed, object_xy=object_xy if object_xy is not None else cfg.object_xy)
        start_xy = sim.object_pose()[0][:2]
        if cfg.sct is None:
            # The drink's baseline drives near the person and the joint limits: a leash keeps
            # its target from running away where the arm cannot follow.
            leash = DRINK_LEASH_M if sim.scenario.task == "drink" else None
            ctl: Runtime | DirectTeleop = DirectTeleop(sim, self.grasp_quat, self.sct.v_max,
                                                       leash_m=leash)
        else:
            ctl = Runtime(sim, self.sct)
        self.pilot.reset([seed, 1])
        if observer is not None:
            observer.start(sim, ctl)
        if isinstance(self.pilot, DrinkPilot):
            record = run_drink_trial(sim, ctl, self.pilot, cfg.time_limit, observer)
            return _observed(observer, {"seed": int(seed), **record,
                                        "object_xy": [round(float(v), 6) for v in start_xy]})
        judge = OutcomeJudge(time_limit=cfg.time_limit)
        prev = sim.tcp_position()
        path = max_lift = max_tilt = 0.0
        contacts = 0
        outcome = None
        while outcome is None:
            at_end = isinstance(ctl, Runtime) and ctl.at_end  # the page's "press Grasp"
            u, press = self.pilot(observe(sim, at_end))
            try:
                ctl.tick(u, press)
            except SimUnstable:
                outcome = judge.unstable(sim.time)
                break
            if observer is not None:
                observer.tick(u)
            c = sim.contacts()
            tcp = sim.tcp_position()
            moved_by = tcp - prev
            path += math.sqrt(moved_by.dot(moved_by))  # np.linalg.norm's value, cheaper
            prev = tcp
            sample = Sample(
                sim.time,
                sim.lift_height(),
                c.grasped,
                sim.tilt_deg(),
                c.finger_table,
            )
            contacts += sample.finger_table
            max_lift = max(max_lift, sample.lift_height)
            max_tilt = max(max_tilt, sample.tilt_deg)
            outcome = judge.update(sample)
        moved = float(np.linalg.norm(sim.object_pose()[0][:2] - start_xy))
        return _observed(observer, {
            "seed": int(seed),
            "success": outcome.success,
            "reason": outcome.reason,
            "time_s": round(outcome.time, 6),
            "path_length_m": round(path, 6),
            "finger_table_contacts": contacts,
            "trigger_time_s": self.pilot.trigger_time,
            "max_lift_m": round(max_lift, 6),
            "max_tilt_deg": round(max_tilt, 3),
            "object_xy": [round(float(v), 6) for v in start_xy],
            "object_moved_m": round(moved, 6),
        })


__all__ = ["DEFAULT_SCT", "TickObserver", "TrialConfig", "TrialRunner", "grasp_quat",
           "placement_checker"]
