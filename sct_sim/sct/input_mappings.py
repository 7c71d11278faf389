"""Input mappings of learned states: how a joystick command moves the target (paper §III-A,
docs/design.md §4.2, §2.4).

A learned state's mapping turns the command u ∈ [−1, 1]³, held for one control period dt, into
the displacement of the TCP target before it is projected into the state's constraint. Each
mapping is a small frozen dataclass with a ``type`` (its file name, ``{"type": ...}`` plus its
fields in the state's ``"input_mapping"`` entry), registered in :data:`INPUT_MAPPINGS`: a new
one is such a class and one ``INPUT_MAPPINGS.register(Cls.type, Cls)`` line. (A hand-coded
state's stick, such as the tilt's, is part of that state's own definition.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from sct_sim.registry import Registry, from_tagged_dict


class InputMapping(Protocol):
    """From the joystick command to the target's displacement."""

    #: The mapping's name in the file and in :data:`INPUT_MAPPINGS`.
    type: ClassVar[str]

    def step(self, u: np.ndarray, v_max: float, dt: float) -> np.ndarray:
        """The target's displacement (3,) for command ``u`` (3,) held ``dt`` seconds, with
        the SCT's gain ``v_max`` (m/s at full deflection)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """The file form: ``{"type": ..., field: value, ...}``."""
        ...


@dataclass(frozen=True)
class Translation:
    """v = v_max · u: a Cartesian translation in the robot base frame (the paper's)."""

    type: ClassVar[str] = "translation"

    def step(self, u: np.ndarray, v_max: float, dt: float) -> np.ndarray:
        return v_max * dt * u

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type}


#: Learned states' input mappings by their file name (``"type"``).
INPUT_MAPPINGS: Registry[type[InputMapping]] = Registry("input mapping")
INPUT_MAPPINGS.register(Translation.type, Translation)


def input_mapping_from_dict(d: Any, where: str) -> InputMapping:
    """Read a mapping's file form; one-line errors name the entry by ``where``."""
    return from_tagged_dict(INPUT_MAPPINGS, d, where)
