"""A hand-coded SCT state: tilt the held object about its rim, driven by one joystick axis
(docs/design.md §4.4).

The paper's outlook (§VI) asks for hybrid templates in which some states are learned and
others hand-coded. Drinking needs one: once the cup's rim is at the mouth, the user tips the
cup toward it. A translation constraint cannot express that, and a demonstration adds nothing
a person does not already know, so the state is a rotation written down:

* the pivot is the point of the object's rim nearest the site (the mouth) when the state is
  entered, and the axis is horizontal, perpendicular to the way from the object's axis to the
  site, so that a positive angle tips the object's top toward the site about that rim point
  (which stays where it is);
* one joystick component drives the angle, ``θ̇ = direction · rate · u[axis]``, clipped to
  ``[−upright_deg, max_deg]`` (a little past the start, so that a cup that turned in the
  fingers can be righted); the other components are ignored;
* orientation is part of the constraint: beyond ``upright_deg`` the angle grows only while
  the rim is within ``region_m`` of the site (the cup never pours away from the mouth);
* nothing held, nothing tilts: without a grasp the command is ignored.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np
from scipy.spatial.transform import Rotation

from sct_sim.errors import InvalidInputError
from sct_sim.sct.quaternions import wxyz_to_xyzw, xyzw_to_wxyz
from sct_sim.sct.transitions import TiltedAndBack, Transition, check_transition, finite_number


class TiltWorld(Protocol):
    """What the tilt reads of the simulation."""

    def site_pos(self, name: str) -> np.ndarray: ...

    def rim_point(self, toward: np.ndarray) -> np.ndarray: ...

    def rim_distance(self, site: str) -> float: ...

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]: ...

    def grasped(self) -> bool: ...


@dataclass
class TiltState:
    """A hand-coded state that tilts the held object toward a site (module docstring).

    Attributes:
        name: State name (``"tilt"``).
        transition: When the state hands over (by default: tilted ≥ 30° for 1 s, then back
            to ≤ 5°).
        site: The site the object is tilted toward.
        axis: Joystick component that drives the angle (0 x, 1 y, 2 z).
        direction: +1 or −1: the sign of that component that tilts more (−1 on x: pull
            toward yourself to tip the cup toward your mouth).
        rate_dps: Tilt speed at full deflection, degrees per second.
        max_deg: Largest tilt, degrees.
        upright_deg: Largest tilt allowed while the rim is away from the site, degrees.
        region_m: The rim counts as at the site within this distance, m.
    """

    name: str
    transition: Transition = field(default_factory=lambda: TiltedAndBack(30.0, 1.0, 5.0))
    site: str = "mouth"
    axis: int = 0
    direction: float = -1.0
    rate_dps: float = 30.0
    max_deg: float = 60.0
    upright_deg: float = 10.0
    region_m: float = 0.05
    kind: ClassVar[str] = "tilt"
    #: A tilt holds the object: the gripper stays closed.
    gripper: ClassVar[str] = "closed"

    def __post_init__(self) -> None:
        check_transition(self.name, self.transition)
        if not (isinstance(self.site, str) and self.site):
            raise InvalidInputError(f"state {self.name!r}: site must be a name, got {self.site!r}")
        if type(self.axis) is not int or self.axis not in (0, 1, 2):
            raise InvalidInputError(
                f"state {self.name!r}: input axis must be 0, 1 or 2, got {self.axis!r:.30}"
            )
        if not finite_number(self.direction) or self.direction not in (-1, 1):
            raise InvalidInputError(
                f"state {self.name!r}: input direction must be +1 or -1, got "
                f"{self.direction!r:.30}"
            )
        self.direction = float(self.direction)
        numbers = {"rate_dps": self.rate_dps, "max_deg": self.max_deg,
                   "upright_deg": self.upright_deg, "region_m": self.region_m}
        for key, v in numbers.items():
            if not finite_number(v):
                raise InvalidInputError(f"state {self.name!r}: {key} must be a finite number, "
                                        f"got {v!r:.30}")
        if not (0 < self.upright_deg < self.max_deg <= 170 and 0 < self.rate_dps <= 360
                and 0 < self.region_m <= 1):
            raise InvalidInputError(
                f"state {self.name!r}: needs 0 < upright_deg < max_deg <= 170, rate_dps in "
                f"(0, 360] and region_m in (0, 1], got {numbers}"
            )
        if isinstance(self.transition, TiltedAndBack) and self.transition.angle_deg > self.max_deg:
            raise InvalidInputError(
                f"state {self.name!r}: its transition asks for {self.transition.angle_deg:g}° "
                f"but the tilt stops at max_deg {self.max_deg:g}°: it could never hand over"
            )

    # ------------------------------------------------------------------ file form
    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "gripper": self.gripper,
            "transition": self.transition.to_dict(),
            "input_mapping": {"type": "tilt", "axis": self.axis, "direction": self.direction,
                              "rate_dps": self.rate_dps, "max_deg": self.max_deg},
            "site": self.site,
            "upright_deg": self.upright_deg,
            "region_m": self.region_m,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], where: str, transition: Transition) -> TiltState:
        """Read the file form (the caller has read ``name`` and ``transition``)."""
        if d.get("gripper", cls.gripper) != cls.gripper:
            raise InvalidInputError(
                f"{where}.gripper: a tilt state holds the object, 'closed', got "
                f"{d.get('gripper')!r:.30}"
            )
        mapping = d.get("input_mapping")
        if not isinstance(mapping, dict) or mapping.get("type") != "tilt":
            raise InvalidInputError(
                f"{where}.input_mapping: a tilt state needs {{\"type\": \"tilt\", ...}}, got "
                f"{mapping!r:.60}"
            )
        values = {}
        for source, keys, place in ((mapping, ("axis", "direction", "rate_dps", "max_deg"),
                                     f"{where}.input_mapping"),
                                    (d, ("site", "upright_deg", "region_m"), where)):
            for key in keys:
                if key not in source:
                    raise InvalidInputError(f"missing entry '{place}.{key}'")
                values[key] = source[key]
        try:
            return cls(name=d["name"], transition=transition, **values)
        except InvalidInputError as exc:
            raise InvalidInputError(f"{where}: {exc}") from None


class TiltMotion:
    """The runtime side of a :class:`TiltState`: from the entry pose and the joystick to the
    TCP target (module docstring).

    Args:
        state: The state.
        world: The simulation (site, rim, object pose and grasp).
        start: TCP target position at entry (3,).
        start_quat: TCP target orientation at entry (w, x, y, z).

    Attributes:
        angle_deg: The commanded tilt, degrees (0 at entry).
        pivot: The rim point the object turns about, world frame.
        axis: The horizontal rotation axis (unit, world frame).
        held: False while the last command was ignored because nothing is held.
    """

    def __init__(self, state: TiltState, world: TiltWorld, start: np.ndarray,
                 start_quat: np.ndarray) -> None:
        self.state = state
        self.world = world
        site = np.asarray(world.site_pos(state.site), dtype=float)
        self.pivot = np.asarray(world.rim_point(site), dtype=float)
        toward = site - np.asarray(world.object_pose()[0], dtype=float)
        toward[2] = 0.0
        if np.linalg.norm(toward) < 1e-9:  # the site straight above: tip toward the pivot
            toward = self.pivot - np.asarray(world.object_pose()[0], dtype=float)
            toward[2] = 0.0
        toward /= max(float(np.linalg.norm(toward)), 1e-12)
        self.axis = np.cross([0.0, 0.0, 1.0], toward)  # +θ turns +z toward the site
        self._start = np.asarray(start, dtype=float).copy()
        self._start_rot = Rotation.from_quat(wxyz_to_xyzw(np.asarray(start_quat, dtype=float)))
        self.angle_deg = 0.0
        self.held = True

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """TCP target (position, (w, x, y, z)) at the current angle: the entry pose turned
        about the pivot."""
        turn = Rotation.from_rotvec(np.radians(self.angle_deg) * self.axis)
        pos = self.pivot + turn.apply(self._start - self.pivot)
        return pos, xyzw_to_wxyz((turn * self._start_rot).as_quat())

    def move(self, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Integrate one command (already checked, in [−1, 1]³) over ``dt``; the new target."""
        st = self.state
        self.held = bool(self.world.grasped())
        if self.held:
            angle = self.angle_deg + st.direction * st.rate_dps * float(u[st.axis]) * dt
            limit = st.max_deg
            if self.world.rim_distance(st.site) > st.region_m:
                limit = max(st.upright_deg, min(self.angle_deg, st.max_deg))  # never more
            # Down to −upright_deg: a cup that turned in the fingers is righted by tipping
            # the hand a little past where it started.
            self.angle_deg = float(np.clip(angle, -st.upright_deg, limit))
        return self.pose()

    @property
    def progress(self) -> float:
        """The angle as a fraction of the state's largest tilt (0 at or before the start)."""
        return max(0.0, self.angle_deg) / self.state.max_deg
