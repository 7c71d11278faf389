"""One drinking trial, run headless (docs/design.md §6.6): a
:class:`~sct_sim.users.drink_pilot.DrinkPilot` drives the drink SCT's runtime, or without an
SCT the mode-switching baseline (:class:`~sct_sim.sct.DirectTeleop` with its mode button), and
:class:`~sct_sim.trials.drink_judge.DrinkJudge` decides.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sct_sim.sct import DirectTeleop, Runtime
from sct_sim.sim import SimUnstable
from sct_sim.trials.drink_judge import DrinkJudge, DrinkSample
from sct_sim.users.drink_pilot import DrinkPilot, observe_drink

#: The site a cup is brought to.
MOUTH = "mouth"


def run_drink_trial(sim, ctl: Runtime | DirectTeleop, pilot: DrinkPilot,
                    time_limit: float, observer: Any = None) -> dict[str, Any]:
    """Run one trial from a reset simulation and controller; the trial's record (without its
    seed and placement, which the caller adds). ``observer`` (a
    :class:`~sct_sim.trials.runner.TickObserver`, started by the caller) sees every tick."""
    judge = DrinkJudge(time_limit=time_limit)
    prev = sim.tcp_position()
    path = max_lift = max_tilt = max_force = 0.0
    closest = np.inf
    outcome = None
    while outcome is None:
        if isinstance(ctl, Runtime):  # what the page shows
            at_end, state = ctl.at_end, None if ctl.done else ctl.state.name
            arrow = ctl.travel_direction if not ctl.done and not at_end else None
        else:
            at_end, state, arrow = False, None, None
        u, press, switch = pilot.command(observe_drink(sim, at_end, state, arrow))
        try:
            if isinstance(ctl, Runtime):
                ctl.tick(u, press)
            else:
                ctl.tick(u, press, switch)
        except SimUnstable:
            outcome = judge.unstable(sim.time)
            break
        if observer is not None:
            observer.tick(u)
        tcp = sim.tcp_position()
        path += float(np.linalg.norm(tcp - prev))
        prev = tcp
        rim = float(sim.rim_distance(MOUTH))
        force = float(sim.person_force())
        sample = DrinkSample(sim.time, sim.lift_height(), sim.grasped(), sim.tilt_deg(), rim,
                             force, sim.contacts().finger_table)
        max_lift = max(max_lift, sample.lift_height)
        max_tilt = max(max_tilt, sample.tilt_deg)
        max_force = max(max_force, force)
        if sample.grasped:
            closest = min(closest, rim)
        outcome = judge.update(sample)
    return {
        "success": outcome.success,
        "reason": outcome.reason,
        "time_s": round(outcome.time, 6),
        "path_length_m": round(path, 6),
        "trigger_time_s": pilot.trigger_time,
        "drunk_at_s": None if judge.drunk_at is None else round(judge.drunk_at, 6),
        "max_lift_m": round(max_lift, 6),
        "max_tilt_deg": round(max_tilt, 3),
        "closest_rim_to_mouth_m": None if not np.isfinite(closest) else round(closest, 6),
        "max_face_force_n": round(max_force, 3),
        "mode_switches": getattr(ctl, "switches", 0),
        "pilot_phase": pilot.phase,
    }
