"""What the runtime, correction mode and the page need of an active constraint
(docs/design.md §2.4).

:class:`~sct_sim.constraints.GeneralizedCylinder` (paper §IV-A) is the one the SCT learns;
anything else with these members can stand in its place: the runtime projects the target into
it, asks where along it the target is and which way it goes on, correction mode reads its
directrix, and the page draws its directrix and its mesh. Positions are in the constraint's
own frame (:meth:`Constraint.transformed` moves it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import trimesh

    from sct_sim.constraints.cylinder import GeneralizedCylinder


class Constraint(Protocol):
    """An active constraint around a directrix sampled at N equally spaced inputs s ∈ [0, 1]."""

    @property
    def centers(self) -> np.ndarray:
        """The directrix points, (N, 3): where the state leads, drawn as its line."""
        ...

    @property
    def tangents(self) -> np.ndarray:
        """Unit directions of the directrix at its points, (N, 3), toward its end."""
        ...

    @property
    def length(self) -> float:
        """Arc length of the directrix, m."""
        ...

    def project(self, p: ArrayLike) -> np.ndarray:
        """The admissible point for a target p (3,) or (K, 3): p itself if inside; a projected
        point passes :meth:`contains`, and projecting it again changes nothing."""
        ...

    def contains(self, p: ArrayLike, tol: float = 1e-9) -> bool | np.ndarray:
        """Whether points (3,) or (K, 3) are admissible (``tol``: slack on the boundary)."""
        ...

    def closest(self, p: ArrayLike) -> tuple[Any, Any, np.ndarray]:
        """(s, index, offset): the place of p along the directrix (s ∈ [0, 1], continuous in
        p), the nearest directrix point's index, and p minus the directrix point at s."""
        ...

    def orientation(self, p: ArrayLike, quaternions: ArrayLike) -> np.ndarray:
        """The orientation at p's place, interpolated in a table of one scalar-last
        quaternion per directrix point (N, 4)."""
        ...

    def transformed(self, rotation: ArrayLike, translation: ArrayLike) -> Constraint:
        """The same constraint moved rigidly: x ↦ R x + t."""
        ...

    def to_trimesh(self, n_around: int = 32) -> trimesh.Trimesh:
        """A watertight triangle mesh of the admissible region, for display."""
        ...


if TYPE_CHECKING:

    def _generalized_cylinder_is_a_constraint(c: GeneralizedCylinder) -> Constraint:
        return c  # mypy checks that the learned constraint has every member above
