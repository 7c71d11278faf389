"""MuJoCo world, mink controller and scripted motions (docs/design.md §5.1, §5.2).

Quaternions are MuJoCo's ``(w, x, y, z)`` everywhere in this package.
"""

from typing import TYPE_CHECKING

from sct_sim.lazy import lazy_exports

if TYPE_CHECKING:
    from sct_sim.sim.contacts import Contacts
    from sct_sim.sim.controller import ARM_JOINTS, DiffIKController, arm_model
    from sct_sim.sim.scenarios import SCENARIOS, Scenario, get_scenario
    from sct_sim.sim.scripted import (
        PickLog,
        Waypoint,
        densify,
        gripper_quat,
        nominal_approach,
        pick_waypoints,
        run_targets,
        scripted_pick,
    )
    from sct_sim.sim.simulation import Simulation, SimUnstable, load_scenario

__all__ = [
    "ARM_JOINTS",
    "SCENARIOS",
    "Contacts",
    "DiffIKController",
    "PickLog",
    "Scenario",
    "SimUnstable",
    "Simulation",
    "Waypoint",
    "arm_model",
    "densify",
    "get_scenario",
    "gripper_quat",
    "load_scenario",
    "nominal_approach",
    "pick_waypoints",
    "run_targets",
    "scripted_pick",
]

__getattr__, __dir__ = lazy_exports(globals())
