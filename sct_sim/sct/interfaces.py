"""What the SCT code needs of a simulation, as protocols: the runtime never imports the
simulator (:class:`sct_sim.sim.Simulation` has all of it), so it runs on any object that has
these methods, e.g. a stand-in in a test."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class WorldView(Protocol):
    """What a transition condition reads of the simulation."""

    @property
    def time(self) -> float:
        """Simulation time, s."""
        ...

    def lift_height(self) -> float:
        """Object height above its rest height, m."""
        ...

    def grasped(self) -> bool:
        """Both fingers on the object."""
        ...

    def tilt_deg(self) -> float:
        """Tilt of the object's axis from vertical, degrees."""
        ...

    def site_pos(self, name: str) -> np.ndarray:
        """World position of a named site of the scene (e.g. ``"mouth"``)."""
        ...

    def rim_point(self, toward: np.ndarray) -> np.ndarray:
        """The point of the object's top rim nearest ``toward`` (world frame)."""
        ...

    def rim_distance(self, site: str) -> float:
        """Distance from a named site to the nearest point of the object's rim, m."""
        ...


class SimulationView(WorldView, Protocol):
    """What the runtime drives: a simulation stepped with TCP targets."""

    control_dt: float

    def step(
        self, target_pos: np.ndarray, target_quat: np.ndarray, gripper: bool | float = False
    ) -> None:
        """One control period toward a TCP pose (quaternion w, x, y, z)."""
        ...

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured TCP position and orientation (w, x, y, z)."""
        ...

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Object position and orientation (w, x, y, z)."""
        ...
