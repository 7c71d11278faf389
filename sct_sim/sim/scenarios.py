"""The named scenarios (docs/design.md §5.1): a scene file, where its object stands and, in the
drinking scenes, where the seated person's head is."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sct_sim.errors import unknown_name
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
        rim_radius: Radius of the object's top rim circle, m (where a drink is taken from).
        object_height: Height of that rim above the object's base, m.
        head_offset: Added to the mocap head's keyframe position at reset, m (scenes with a
            ``head`` body only).
        task: What a pilot does in the scenario: ``"pick"`` (grasp and lift the object) or
            ``"drink"`` (bring the cup to the person's mouth, tilt it, bring it back).
        head_jitter: Half-width of the uniform per-axis jitter of the head at reset, m, drawn
            from the reset's seed after every other draw (so scenes without a head draw
            exactly what they drew before heads existed).
    """

    name: str
    file: str
    object_kind: str
    grasp_height: float
    description: str
    rim_radius: float = 0.038
    object_height: float = 0.10
    head_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    head_jitter: float = 0.0
    task: str = "pick"

    @property
    def path(self) -> Path:
        """Absolute path of the scene file."""
        return SCENES_DIR / self.file


#: Cup grasp: the TCP at 5.5 cm, a little above the cup's centre of mass.
CUP_GRASP_HEIGHT = 0.055
#: Thermos grasp: on the narrow body, well above the 0.12 m foot.
THERMOS_GRASP_HEIGHT = 0.19
#: The cup's rim (the top of its 0.038 m x 0.10 m cylinder) and the thermos's (the top of its
#: 0.04 m body, 0.25 m up), as in the scene files.
CUP_RIM_RADIUS, CUP_HEIGHT = 0.038, 0.10
THERMOS_RIM_RADIUS, THERMOS_HEIGHT = 0.04, 0.25
#: How far the seated person's head moves between resets of the drinking scenarios, m per axis
#: (half-width): people do not sit exactly the same way twice.
DRINK_HEAD_JITTER = 0.01

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "cup-edge",
            "cup_edge.xml",
            "cup",
            CUP_GRASP_HEIGHT,
            "cup 0.10 m behind the table's near edge, as in the demonstrations",
            CUP_RIM_RADIUS,
            CUP_HEIGHT,
        ),
        Scenario(
            "cup-center",
            "cup_center.xml",
            "cup",
            CUP_GRASP_HEIGHT,
            "cup moved 0.25 m toward the table centre (+x)",
            CUP_RIM_RADIUS,
            CUP_HEIGHT,
        ),
        Scenario(
            "thermos",
            "thermos.xml",
            "thermos",
            THERMOS_GRASP_HEIGHT,
            "0.25 m thermos at the cup-edge place; its wide foot allows only a high grasp",
            THERMOS_RIM_RADIUS,
            THERMOS_HEIGHT,
        ),
        Scenario(
            "drink",
            "drink.xml",
            "cup",
            CUP_GRASP_HEIGHT,
            "the cup-edge cup with a person in the chair, to be brought to the mouth",
            CUP_RIM_RADIUS,
            CUP_HEIGHT,
            head_jitter=DRINK_HEAD_JITTER,
            task="drink",
        ),
        Scenario(
            "drink-head-forward",
            "drink.xml",
            "cup",
            CUP_GRASP_HEIGHT,
            "as drink, the person's head 0.05 m further forward",
            CUP_RIM_RADIUS,
            CUP_HEIGHT,
            head_offset=(0.05, 0.0, 0.0),
            head_jitter=DRINK_HEAD_JITTER,
            task="drink",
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
        raise unknown_name("scenario", name, SCENARIOS) from None
