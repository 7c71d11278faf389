"""Simulated users (docs/design.md §5.3): people scripted for headless runs.

The pilot drives the pick with a 3D joystick like a person would; it sees the world through
:func:`observe` (object and gripper poses only), so it works with any controller that has the
runtime's tick interface (the SCT runtime or the unconstrained baseline). The corrector adapts
an SCT in correction mode, looking at the table, the object and the live bent constraint.
Both are found by name in :data:`PILOTS` and :data:`CORRECTORS` (:mod:`sct_sim.users.registry`).
"""

from typing import TYPE_CHECKING

from sct_sim.lazy import lazy_exports

if TYPE_CHECKING:
    from sct_sim.users.corrector import (
        CORRECTION_SETTINGS,
        Corrector,
        TableView,
        run_correction,
    )
    from sct_sim.users.corrector_presets import CORRECTOR_PRESETS, CorrectorParams
    from sct_sim.users.pilot import PRESETS, Observation, Pilot, PilotParams, get_preset, observe
    from sct_sim.users.registry import (
        CORRECTORS,
        PILOTS,
        CorrectorTask,
        PilotTask,
        SimulatedCorrector,
        SimulatedUser,
        pilot_for,
    )

__all__ = [
    "CORRECTION_SETTINGS",
    "CORRECTORS",
    "CORRECTOR_PRESETS",
    "PILOTS",
    "PRESETS",
    "Corrector",
    "CorrectorParams",
    "CorrectorTask",
    "Observation",
    "Pilot",
    "PilotParams",
    "PilotTask",
    "SimulatedCorrector",
    "SimulatedUser",
    "TableView",
    "get_preset",
    "observe",
    "pilot_for",
    "run_correction",
]

__getattr__, __dir__ = lazy_exports(globals())
