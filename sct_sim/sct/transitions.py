"""Transition conditions of SCT states (paper §III-A): when a state hands over to the next.

Each condition is a small frozen class with its own check and its own file form
(``{"type": ...}`` plus its parameters, see :mod:`sct_sim.sct.template`). A check is pure: the
runtime keeps the one piece of memory a condition needs (since when it has held) and passes it
back in on the next tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from sct_sim.errors import InvalidInputError
from sct_sim.sct.interfaces import WorldView

#: A held condition counts once held this much less than asked, s: the sim clock adds control
#: periods in floating point, so 100 ticks of 0.01 s can sum to 0.99999999.
_CLOCK_EPS = 1e-9


@dataclass(frozen=True)
class UserTrigger:
    """Fires when the user presses the grasp / next button."""

    type: ClassVar[str] = "user_trigger"

    def check(
        self, world: WorldView, trigger: bool, held_since: float | None
    ) -> tuple[bool, float | None]:
        """(fired, held since): fired on the trigger; nothing is held."""
        return bool(trigger), None

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type}


@dataclass(frozen=True)
class LiftedAndHeld:
    """Fires once the object has been grasped at least ``height`` above its rest height for
    ``hold_s`` seconds without a break.

    Attributes:
        height: Lift above the rest height, m (> 0).
        hold_s: Time it must be held there, s (>= 0).
    """

    height: float
    hold_s: float
    type: ClassVar[str] = "lifted"

    def __post_init__(self) -> None:
        ok = all(isinstance(v, int | float) and math.isfinite(v) for v in (self.height,
                                                                          self.hold_s))
        if not (ok and self.height > 0 and self.hold_s >= 0):
            raise InvalidInputError(
                "a 'lifted' transition needs a finite height > 0 and hold_s >= 0, got "
                f"height={self.height!r}, hold_s={self.hold_s!r}"
            )

    def check(
        self, world: WorldView, trigger: bool, held_since: float | None
    ) -> tuple[bool, float | None]:
        """(fired, held since): the time the object has been up and grasped since, or None
        when it is not (a break restarts the count)."""
        if not (world.lift_height() >= self.height and world.grasped()):
            return False, None
        since = world.time if held_since is None else held_since
        return world.time - since >= self.hold_s - _CLOCK_EPS, since

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type, "height": self.height, "hold_s": self.hold_s}


#: A state's transition condition.
Transition = UserTrigger | LiftedAndHeld
#: The condition classes by their file name (``"type"``).
TRANSITIONS: dict[str, type[UserTrigger] | type[LiftedAndHeld]] = {
    UserTrigger.type: UserTrigger,
    LiftedAndHeld.type: LiftedAndHeld,
}
