"""Simulated users (docs/design.md §5.3): people scripted for headless runs.

The pilot drives the pick with a 3D joystick like a person would; it sees the world through
:func:`observe` (object and gripper poses only), so it works with any controller that has the
runtime's tick interface (the SCT runtime or the unconstrained baseline). The corrector adapts
an SCT in correction mode, looking at the table, the object and the live bent constraint.
"""

from sct_sim.users.corrector import (
    CORRECTION_SETTINGS,
    CORRECTOR_PRESETS,
    Corrector,
    CorrectorParams,
    TableView,
    run_correction,
)
from sct_sim.users.pilot import PRESETS, Observation, Pilot, PilotParams, get_preset, observe

__all__ = [
    "CORRECTION_SETTINGS",
    "CORRECTOR_PRESETS",
    "PRESETS",
    "Corrector",
    "CorrectorParams",
    "Observation",
    "Pilot",
    "PilotParams",
    "TableView",
    "get_preset",
    "observe",
    "run_correction",
]
