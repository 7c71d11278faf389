"""Where a learned state's frame is put (docs/design.md §4.1, §2.4): its anchor.

A state stores its anchor as text, ``"<kind>"`` or ``"<kind>:<argument>"`` (``"object"``,
``"entry"``, ``"site:mouth"``); :func:`parse_anchor` reads it through :data:`ANCHORS`, the
registry of kinds, each a class whose constructor takes the argument (``""`` when there is
none). A new kind is a class with :class:`AnchorKind`'s members and one
``ANCHORS.register(name, Class)`` line; the learner and the runtime ask it where the frame is.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.registry import Registry

if TYPE_CHECKING:
    from sct_sim.constraints import Constraint
    from sct_sim.sct.interfaces import SimulationView

#: A scene site's position by name.
SitePos = Callable[[str], np.ndarray]


class AnchoredState(Protocol):
    """What an anchor needs of the state it places (:class:`~sct_sim.sct.SctState` has it)."""

    @property
    def constraint(self) -> Constraint: ...

    def situate(self, start_offset: np.ndarray) -> None: ...


class AnchorKind(Protocol):
    """Where a state's frame is, in the demonstrations and when the runtime enters it."""

    #: The scene sites the anchor reads (a scene without one cannot run the state).
    sites: tuple[str, ...]

    def origin(self, object_pos: np.ndarray, site_pos: SitePos) -> np.ndarray:
        """The frame's origin given the object's position and the scene's sites: where a
        demonstration's samples are expressed from when the state is learned."""
        ...

    def enter(self, world: SimulationView, start: np.ndarray, state: AnchoredState) -> np.ndarray:
        """Situate ``state`` for a TCP target starting at ``start`` (world) and return the
        frame's origin in the world."""
        ...


class _FixedAnchor(ABC):
    """An anchor whose origin the scene gives (the object, a site), wherever the arm is."""

    sites: tuple[str, ...] = ()

    @abstractmethod
    def origin(self, object_pos: np.ndarray, site_pos: SitePos) -> np.ndarray: ...

    def enter(self, world: SimulationView, start: np.ndarray, state: AnchoredState) -> np.ndarray:
        pos = self.origin(world.object_pose()[0], world.site_pos)
        state.situate(start - pos)
        return pos


def _no_argument(kind: str, argument: str) -> None:
    if argument:
        raise InvalidInputError(f"the {kind!r} anchor takes no argument, got '{kind}:{argument}'")


class ObjectAnchor(_FixedAnchor):
    """``"object"``: the object's position when the state is entered (the approach)."""

    def __init__(self, argument: str = "") -> None:
        _no_argument("object", argument)

    def origin(self, object_pos: np.ndarray, site_pos: SitePos) -> np.ndarray:
        return object_pos


class EntryAnchor(ObjectAnchor):
    """``"entry"``: the frame that puts the directrix's start at the TCP target the previous
    state ended with (the lift: learned relative to the grasp, so a grasp made higher lifts
    just as far). It is learned in the object frame (only its shape matters), and is never
    task-parameterised, so there is nothing to situate."""

    def __init__(self, argument: str = "") -> None:
        _no_argument("entry", argument)

    def enter(self, world: SimulationView, start: np.ndarray, state: AnchoredState) -> np.ndarray:
        return start - state.constraint.centers[0]


class SiteAnchor(_FixedAnchor):
    """``"site:<name>"``: a site of the scene (the carry to the mouth: ``"site:mouth"``)."""

    def __init__(self, site: str) -> None:
        if not site:
            raise InvalidInputError("a 'site' anchor needs a site name: site:<name>")
        self.site = site
        self.sites = (site,)

    def origin(self, object_pos: np.ndarray, site_pos: SitePos) -> np.ndarray:
        return site_pos(self.site)


#: Anchor kinds by name: a class built from the text after ``":"``.
ANCHORS: Registry[Callable[[str], AnchorKind]] = Registry("anchor")
ANCHORS.register("object", ObjectAnchor)
ANCHORS.register("entry", EntryAnchor)
ANCHORS.register("site", SiteAnchor)


def parse_anchor(text: object) -> AnchorKind:
    """The anchor a state's ``"anchor"`` entry names.

    Raises:
        InvalidInputError: not a string, an unknown kind (the message lists the known ones),
            or an argument the kind refuses.
    """
    if not isinstance(text, str):
        raise InvalidInputError(f"an anchor is a string, got {text!r:.60}")
    kind, _, argument = text.partition(":")
    return ANCHORS[kind](argument)


def check_anchor(state: str, anchor: object) -> None:
    """A one-line error naming ``state`` unless ``anchor`` is a registered anchor."""
    try:
        parse_anchor(anchor)
    except InvalidInputError as exc:
        raise InvalidInputError(f"state {state!r}: {exc}") from None


def anchor_site(anchor: str) -> str | None:
    """The site an anchor reads (``"site:mouth"`` → ``"mouth"``), None if it reads none."""
    return next(iter(parse_anchor(anchor).sites), None)
