"""Transition conditions of SCT states (paper §III-A): when a state hands over to the next.

Each condition is a small frozen dataclass with its own check and its own file form
(``{"type": ...}`` plus its fields, see :mod:`sct_sim.sct.template`), registered in
:data:`TRANSITIONS` under its ``type``: a new condition is such a class and one
``TRANSITIONS.register(Cls.type, Cls)`` line (docs/design.md §2.4). A check is pure: the
runtime keeps the one piece of memory a condition needs (e.g. since when it has held) and
passes it back in on the next tick: ``check(world, trigger, memo) -> (fired, memo)``, the memo
None when a state is entered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

from sct_sim.errors import InvalidInputError
from sct_sim.registry import Registry, from_tagged_dict
from sct_sim.sct.interfaces import WorldView

#: A held condition counts once held this much less than asked, s: the sim clock adds control
#: periods in floating point, so 100 ticks of 0.01 s can sum to 0.99999999.
_CLOCK_EPS = 1e-9


class Transition(Protocol):
    """A state's transition condition: when it hands over to the next state."""

    #: The condition's name in the file (``{"type": ...}``) and in :data:`TRANSITIONS`.
    type: ClassVar[str]

    def check(self, world: WorldView, trigger: bool, memo: Any) -> tuple[bool, Any]:
        """(fired, memo): whether the condition holds now, and the memory for the next tick
        (None when the state is entered)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """The file form: ``{"type": ..., field: value, ...}``."""
        ...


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
        _check_numbers(self.type, height=self.height, hold_s=self.hold_s)
        if not (self.height > 0 and self.hold_s >= 0):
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


#: Bound on a condition's numbers: metres, seconds and degrees of order 1e-3 to 1e2; anything
#: beyond is a corrupt file.
MAX_VALUE = 1e6


def finite_number(v: object) -> bool:
    """``v`` is an int or float (not a bool) within ±:data:`MAX_VALUE` (compared exactly, so a
    400-digit integer is refused, not overflowed)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    return (not isinstance(v, float) or math.isfinite(v)) and -MAX_VALUE <= v <= MAX_VALUE


def _check_numbers(kind: str, **values: float) -> None:
    """Every value a finite number, or a one-line error naming the condition and the values."""
    if not all(finite_number(v) for v in values.values()):
        shown = ", ".join(f"{k}={v!r:.30}" for k, v in values.items())
        raise InvalidInputError(
            f"a {kind!r} transition needs finite numbers within ±{MAX_VALUE:g}, got {shown}"
        )


@dataclass(frozen=True)
class Reached:
    """Fires once the held object's rim has been within ``radius`` of a scene site for
    ``hold_s`` seconds without a break (the cup brought to the mouth).

    Attributes:
        site: Name of the site (``"mouth"``).
        radius: Distance from the site to the nearest point of the object's rim, m (> 0).
        hold_s: Time it must stay there, s (>= 0).
    """

    site: str
    radius: float
    hold_s: float
    type: ClassVar[str] = "reached"

    def __post_init__(self) -> None:
        _check_numbers(self.type, radius=self.radius, hold_s=self.hold_s)
        if not (isinstance(self.site, str) and self.site and self.radius > 0
                and self.hold_s >= 0):
            raise InvalidInputError(
                f"a 'reached' transition needs a site name, radius > 0 and hold_s >= 0, got "
                f"site={self.site!r}, radius={self.radius!r}, hold_s={self.hold_s!r}"
            )

    def check(
        self, world: WorldView, trigger: bool, held_since: float | None
    ) -> tuple[bool, float | None]:
        """(fired, held since): the time the rim has been near the site (object grasped)
        since, or None when it is not."""
        if not (world.grasped() and world.rim_distance(self.site) <= self.radius):
            return False, None
        since = world.time if held_since is None else held_since
        return world.time - since >= self.hold_s - _CLOCK_EPS, since

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type, "site": self.site, "radius": self.radius,
                "hold_s": self.hold_s}


@dataclass(frozen=True)
class TiltedAndBack:
    """Fires once the held object has been tilted at least ``angle_deg`` for ``hold_s``
    seconds without a break and then brought back to within ``upright_deg`` of upright (a
    sip taken: the state that tilts hands over only once the cup can be carried again).

    Attributes:
        angle_deg: Tilt from vertical that counts as pouring, degrees, in (0, 180).
        hold_s: Time it must be held, s (>= 0).
        upright_deg: Tilt below which the object counts as upright again, in (0, angle_deg).
    """

    angle_deg: float
    hold_s: float
    upright_deg: float
    type: ClassVar[str] = "tilted"

    def __post_init__(self) -> None:
        _check_numbers(self.type, angle_deg=self.angle_deg, hold_s=self.hold_s,
                       upright_deg=self.upright_deg)
        if not (0 < self.upright_deg < self.angle_deg < 180 and self.hold_s >= 0):
            raise InvalidInputError(
                "a 'tilted' transition needs 0 < upright_deg < angle_deg < 180 and hold_s >= 0, "
                f"got angle_deg={self.angle_deg!r}, hold_s={self.hold_s!r}, "
                f"upright_deg={self.upright_deg!r}"
            )

    def check(
        self, world: WorldView, trigger: bool, memo: float | bool | None
    ) -> tuple[bool, float | bool | None]:
        """(fired, memo): the memo is None (not tilted), the time the tilt has been held
        since, or True once it was held long enough."""
        tilt = world.tilt_deg()
        if memo is True:
            return tilt <= self.upright_deg and world.grasped(), True
        if tilt < self.angle_deg or not world.grasped():
            return False, None
        since = world.time if memo is None else float(memo)
        return False, True if world.time - since >= self.hold_s - _CLOCK_EPS else since

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type, "angle_deg": self.angle_deg, "hold_s": self.hold_s,
                "upright_deg": self.upright_deg}


#: The condition classes by their file name (``"type"``).
TRANSITIONS: Registry[type[Transition]] = Registry("transition")
for _cls in (UserTrigger, LiftedAndHeld, Reached, TiltedAndBack):
    TRANSITIONS.register(_cls.type, _cls)


def check_transition(state: str, transition: object) -> None:
    """A one-line error unless ``transition`` is an instance of a registered condition."""
    if not isinstance(transition, TRANSITIONS.entries()):
        raise InvalidInputError(
            f"state {state!r}: transition must be one of "
            f"{', '.join(c.__name__ for c in TRANSITIONS.entries())}, got {transition!r:.80}"
        )


def transition_from_dict(d: Any, where: str) -> Transition:
    """Read a condition's file form ``{"type": ..., parameters}``; one-line errors name the
    entry by ``where``."""
    return from_tagged_dict(TRANSITIONS, d, where)
