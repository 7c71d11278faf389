"""Shared Control Templates: the state machine, its learned constraints and its runtime.

May import numpy, scipy, :mod:`sct_sim.learning` and :mod:`sct_sim.constraints`; never viser or
:mod:`sct_sim.ui`. The runtime drives a simulation through its public methods only.
"""

from typing import TYPE_CHECKING

from sct_sim.lazy import lazy_exports

if TYPE_CHECKING:
    from sct_sim.sct.learn import learn_sct, learn_state
    from sct_sim.sct.quaternions import wxyz_to_xyzw, xyzw_to_wxyz
    from sct_sim.sct.runtime import Runtime
    from sct_sim.sct.skills import SKILLS, LearnedSpec, Skill, skill_for
    from sct_sim.sct.teleop import DirectTeleop, check_command
    from sct_sim.sct.template import Anchor, GripperMode, SctState, SharedControlTemplate
    from sct_sim.sct.tilt import TiltState
    from sct_sim.sct.transitions import (
        LiftedAndHeld,
        Reached,
        TiltedAndBack,
        Transition,
        UserTrigger,
    )

__all__ = [
    "SKILLS",
    "Anchor",
    "DirectTeleop",
    "GripperMode",
    "LearnedSpec",
    "LiftedAndHeld",
    "Reached",
    "Runtime",
    "SctState",
    "SharedControlTemplate",
    "Skill",
    "TiltState",
    "TiltedAndBack",
    "Transition",
    "UserTrigger",
    "check_command",
    "learn_sct",
    "learn_state",
    "skill_for",
    "wxyz_to_xyzw",
    "xyzw_to_wxyz",
]

__getattr__, __dir__ = lazy_exports(globals())
