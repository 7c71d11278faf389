"""Shared Control Templates: the state machine, its learned constraints and its runtime.

May import numpy, scipy, :mod:`sct_sim.learning` and :mod:`sct_sim.constraints`; never viser or
:mod:`sct_sim.ui`. The runtime drives a simulation through its public methods only.
"""

from sct_sim.sct.learn import PICK_STATES, learn_pick_sct, learn_state
from sct_sim.sct.quaternions import wxyz_to_xyzw, xyzw_to_wxyz
from sct_sim.sct.runtime import DirectTeleop, Runtime, check_command
from sct_sim.sct.template import Anchor, GripperMode, SctState, SharedControlTemplate
from sct_sim.sct.transitions import LiftedAndHeld, Transition, UserTrigger

__all__ = [
    "Anchor",
    "DirectTeleop",
    "GripperMode",
    "LiftedAndHeld",
    "PICK_STATES",
    "Runtime",
    "SctState",
    "SharedControlTemplate",
    "Transition",
    "UserTrigger",
    "check_command",
    "learn_pick_sct",
    "learn_state",
    "wxyz_to_xyzw",
    "xyzw_to_wxyz",
]
