"""The simulated people by name: what a trial needs of a pilot and adapting of a corrector
(docs/design.md §2.4).

A pilot is built for a task (:class:`PilotTask`) by the factory registered under its name in
:data:`PILOTS`; a corrector likewise from :data:`CORRECTORS`. ``sct-sim trials``, ``sweep`` and
``adapt`` take their ``--user`` names from here. A new behaviour is a class whose constructor
takes the task, and one line::

    class Hesitant(Pilot):
        def __init__(self, task: PilotTask) -> None:
            super().__init__(task.grasp_height, PRESETS["novice"])
        ...

    PILOTS.register("hesitant", Hesitant)

The shipped names (``expert``, ``novice``, ``low-bandwidth``) are the presets of
:class:`~sct_sim.users.Pilot` (with their :class:`~sct_sim.users.drink_pilot.DrinkPilot`
characteristics on a drinking task) and of :class:`~sct_sim.users.Corrector`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.registry import Registry
from sct_sim.users.corrector_presets import CORRECTOR_PRESETS
from sct_sim.users.pilot import PRESETS, Observation, Pilot

# The drinking pilot and the corrector are imported when one is built: naming the people
# (``--user`` and its --help) costs neither the drinking scene nor correction mode.
if TYPE_CHECKING:
    from sct_sim.users.corrector import CorrectableRuntime, Corrector, TableView


@dataclass(frozen=True)
class PilotTask:
    """What a pilot is made for.

    Attributes:
        task: The scenario's task, ``"pick"`` or ``"drink"`` (a drink trial needs a
            :class:`~sct_sim.users.drink_pilot.DrinkPilot`).
        grasp_height: Where on the object the person grabs it, above its base, m.
        mode_switching: The pilot drives the baseline's translation / rotation mode button
            (a drink without an SCT).
    """

    task: str
    grasp_height: float
    mode_switching: bool = False


class SimulatedUser(Protocol):
    """A simulated person at the joystick, trial after trial (docs/design.md §5.3)."""

    #: Observation time of the decision to press the grasp trigger, None before it.
    trigger_time: float | None

    def reset(self, seed: int | Sequence[int]) -> None:
        """Start a new trial; the same seed gives the same behaviour."""
        ...

    def __call__(self, obs: Observation) -> tuple[np.ndarray, bool]:
        """The joystick command (3,) in [−1, 1] and the trigger for this control tick."""
        ...


@dataclass(frozen=True)
class CorrectorTask:
    """What a corrector is made for: the scene as the person sees it, and their seed."""

    table: TableView
    object_pos: np.ndarray
    grasp_height: float
    seed: int = 0


class SimulatedCorrector(Protocol):
    """A simulated person in correction mode (docs/design.md §5.3): one command per tick
    until ``done``."""

    done: bool

    def satisfied(self, runtime: CorrectableRuntime) -> bool:
        """No problem is left in the live constraint."""
        ...

    def command(self, runtime: CorrectableRuntime) -> np.ndarray:
        """The joystick command (3,) for this tick."""
        ...


#: Pilots by name: a factory (a class, or a function) from the task to a pilot.
PILOTS: Registry[Callable[[PilotTask], SimulatedUser]] = Registry("pilot")
#: Correctors by name: a factory from the scene to a corrector.
CORRECTORS: Registry[Callable[[CorrectorTask], SimulatedCorrector]] = Registry("corrector")


@dataclass(frozen=True)
class PresetPilot:
    """The factory of a named preset: a :class:`Pilot`, or a :class:`DrinkPilot` with the
    preset's drinking characteristics on a drinking task."""

    preset: str

    def __call__(self, task: PilotTask) -> Pilot:
        from sct_sim.users.drink_pilot import DrinkPilot

        if task.task == "drink":
            return DrinkPilot.from_preset(self.preset, task.grasp_height,
                                          mode_switching=task.mode_switching)
        return Pilot.from_preset(self.preset, task.grasp_height)


@dataclass(frozen=True)
class PresetCorrector:
    """The factory of a named :class:`Corrector` preset."""

    preset: str

    def __call__(self, task: CorrectorTask) -> Corrector:
        from sct_sim.users.corrector import Corrector

        return Corrector(task.table, task.object_pos, task.grasp_height,
                         CORRECTOR_PRESETS[self.preset], seed=task.seed)


for _name in PRESETS:
    PILOTS.register(_name, PresetPilot(_name))
for _name in CORRECTOR_PRESETS:
    CORRECTORS.register(_name, PresetCorrector(_name))


def pilot_for(name: str, task: PilotTask) -> SimulatedUser:
    """The pilot registered as ``name``, built for ``task``.

    Raises:
        InvalidInputError: an unknown name (the message lists the known ones), or a pilot
            that cannot do the task (a drink needs a DrinkPilot).
    """
    from sct_sim.users.drink_pilot import DrinkPilot

    pilot = PILOTS[name](task)
    if task.task == "drink" and not isinstance(pilot, DrinkPilot):
        raise InvalidInputError(
            f"pilot {name!r} cannot drink: a drinking trial needs a DrinkPilot, got "
            f"{type(pilot).__name__}"
        )
    return pilot
