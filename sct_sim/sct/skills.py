"""The skills an SCT can be learned for: their states in order, and what each state is
(docs/design.md §4.4).

A skill is data, not code: each state is either learned from the demonstrations (a
:class:`LearnedSpec`: gripper, transition, anchor) or hand-coded (a state object such as
:class:`~sct_sim.sct.tilt.TiltState`, copied into the SCT as it is). The learner finds the skill
from the demonstrations' phase labels (:func:`skill_for`), so a demonstration file says what
it demonstrates, and the SCT file then carries every state's definition on its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sct_sim.errors import InvalidInputError
from sct_sim.sct.anchors import check_anchor
from sct_sim.sct.template import GripperMode
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import (
    LiftedAndHeld,
    Reached,
    TiltedAndBack,
    Transition,
    UserTrigger,
    check_transition,
)


@dataclass(frozen=True)
class LearnedSpec:
    """A state learned from the demonstrations' samples labelled with its name."""

    name: str
    gripper: GripperMode
    transition: Transition
    anchor: str

    def __post_init__(self) -> None:
        check_transition(self.name, self.transition)
        check_anchor(self.name, self.anchor)


#: A skill's state: learned, or hand-coded.
StateSpec = LearnedSpec | TiltState


@dataclass(frozen=True)
class Skill:
    """A named sequence of states."""

    name: str
    states: tuple[StateSpec, ...]

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def learned(self) -> tuple[LearnedSpec, ...]:
        return tuple(s for s in self.states if isinstance(s, LearnedSpec))

    def spec(self, name: str) -> StateSpec:
        for s in self.states:
            if s.name == name:
                return s
        raise InvalidInputError(
            f"the {self.name} skill has no state {name!r} (it has {list(self.state_names)})"
        )


#: Where the cup is brought to drink.
MOUTH = "mouth"

SKILLS: dict[str, Skill] = {
    k.name: k
    for k in (
        # Paper §V-A: approach to the grasp (the user's trigger closes the gripper), then lift.
        Skill("pick", (
            LearnedSpec("approach", "open", UserTrigger(), "object"),
            LearnedSpec("lift", "closed", LiftedAndHeld(height=0.10, hold_s=1.0), "entry"),
        )),
        # Drinking: lift a little, carry the cup to the mouth (learned where the mouth is),
        # tilt it there (hand-coded), and bring it back until the user says done.
        Skill("drink", (
            LearnedSpec("approach", "open", UserTrigger(), "object"),
            LearnedSpec("lift", "closed", LiftedAndHeld(height=0.05, hold_s=0.3), "entry"),
            LearnedSpec("carry", "closed", Reached(MOUTH, radius=0.03, hold_s=0.5),
                        f"site:{MOUTH}"),
            # At most 45°: beyond it the full cup turns in the fingers (a novice's overshoot
            # to 50° slipped 15° and went on tipping on the way back).
            TiltState("tilt", TiltedAndBack(angle_deg=30.0, hold_s=1.0, upright_deg=5.0),
                      site=MOUTH, max_deg=45.0),
            LearnedSpec("return", "closed", UserTrigger(), "entry"),
        )),
    )
}


def skill_for(state_names: Sequence[str]) -> Skill:
    """The skill whose states the demonstrations are labelled with (in any order: the labels
    are an index table; the skill gives the order).

    Raises:
        InvalidInputError: No skill has exactly these states.
    """
    names = tuple(state_names)
    for skill in SKILLS.values():
        if sorted(skill.state_names) == sorted(names):
            return skill
    known = "; ".join(f"{k.name}: {', '.join(k.state_names)}" for k in SKILLS.values())
    raise InvalidInputError(
        f"the demonstrations' phases {list(names)} are no skill's states (skills: {known})"
    )
