"""Simulated users (DESIGN §2): people scripted for headless runs.

The pilot drives the pick with a 3D joystick like a person would; it sees the world through
:func:`observe` (object and gripper poses only), so it works with any controller that has the
runtime's tick interface (the SCT runtime or the unconstrained baseline).
"""

from sct_sim.users.pilot import PRESETS, Observation, Pilot, PilotParams, get_preset, observe

__all__ = [
    "PRESETS",
    "Observation",
    "Pilot",
    "PilotParams",
    "get_preset",
    "observe",
]
