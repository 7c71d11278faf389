"""The named scenarios (docs/design.md §5.1): a scene file and where its object stands."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sct_sim.errors import InvalidInputError
from sct_sim.resources import SCENES_DIR


@dataclass(frozen=True)
class Scenario:
    """A scenario: a scene file with one graspable object on the table.

    Attributes:
        name: Scenario name used on the command line.
        file: Scene file name inside :data:`SCENES_DIR`.
        object_kind: ``"cup"`` or ``"thermos"``.
        grasp_height: Height above the object's base where the gripper closes for a grasp
            that holds (the TCP height of the nominal grasp), metres.
        description: One line for help texts.
    """

    name: str
    file: str
    object_kind: str
    grasp_height: float
    description: str

    @property
    def path(self) -> Path:
        """Absolute path of the scene file."""
        return SCENES_DIR / self.file


#: Cup grasp: the TCP at 5.5 cm, a little above the cup's centre of mass.
CUP_GRASP_HEIGHT = 0.055
#: Thermos grasp: on the narrow body, well above the 0.12 m foot.
THERMOS_GRASP_HEIGHT = 0.19

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "cup-edge",
            "cup_edge.xml",
            "cup",
            CUP_GRASP_HEIGHT,
            "cup 0.10 m behind the table's near edge, as in the demonstrations",
        ),
        Scenario(
            "cup-center",
            "cup_center.xml",
            "cup",
            CUP_GRASP_HEIGHT,
            "cup moved 0.25 m toward the table centre (+x)",
        ),
        Scenario(
            "thermos",
            "thermos.xml",
            "thermos",
            THERMOS_GRASP_HEIGHT,
            "0.25 m thermos at the cup-edge place; its wide foot allows only a high grasp",
        ),
    )
}


def get_scenario(name: str) -> Scenario:
    """Look a scenario up by name.

    Raises:
        InvalidInputError: If ``name`` is not one of :data:`SCENARIOS`.
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        valid = ", ".join(SCENARIOS)
        raise InvalidInputError(f"unknown scenario {name!r}; valid scenarios: {valid}") from None
