"""Simulated users: a pilot that drives the pick with a 3D joystick like a person would.

May import numpy only; a pilot sees the world through :func:`observe` (object and gripper
poses), so it works with any controller that has the runtime's tick interface.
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
