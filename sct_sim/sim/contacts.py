"""Which groups of a scene's geoms touch: the gripper, the arm, the table, the wheelchair, the
object, the seated person (docs/design.md §5.1).

:class:`ContactGroups` sorts a model's geoms into the groups by body once; at each tick it
reads MuJoCo's active contacts and answers with one immutable :class:`Contacts`. The
:class:`~sct_sim.sim.Simulation` asks it (``contacts()``, ``grasped()``, ``geom_ids()``,
``person_force()``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from sct_sim.compiled import compiled
from sct_sim.errors import InvalidInputError


@dataclass(frozen=True)
class Contacts:
    """Which groups of geoms touch right now.

    ``finger`` means any gripper geom (fingers, pads, palm); ``arm`` means the arm links;
    ``person`` the seated person's body and head (scenes without a person never touch it).
    """

    finger_table: bool
    arm_table: bool
    arm_wheelchair: bool
    finger_wheelchair: bool
    left_finger_object: bool
    right_finger_object: bool
    finger_person: bool = False
    arm_person: bool = False
    object_person: bool = False

    @property
    def grasped(self) -> bool:
        """Both fingers on the object: what counts as holding it, everywhere."""
        return self.left_finger_object and self.right_finger_object


#: Each field of :class:`Contacts`: the two geom groups whose touching it reports.
CONTACT_GROUPS: dict[str, tuple[str, str]] = {
    "finger_table": ("finger", "table"),
    "arm_table": ("arm", "table"),
    "arm_wheelchair": ("arm", "wheelchair"),
    "finger_wheelchair": ("finger", "wheelchair"),
    "left_finger_object": ("left", "object"),
    "right_finger_object": ("right", "object"),
    "finger_person": ("finger", "person"),
    "arm_person": ("arm", "person"),
    "object_person": ("object", "person"),
}


@compiled
def _touching(geom: np.ndarray, bits: np.ndarray, first: np.ndarray, second: np.ndarray) -> int:
    """Bit i set when a contact (a row geom1, geom2 of ``geom``) joins a geom of group bits
    ``first[i]`` and one of ``second[i]`` (either way round)."""
    touching = 0
    for c in range(geom.shape[0]):
        p, q = bits[geom[c, 0]], bits[geom[c, 1]]
        for i in range(first.shape[0]):
            x, y = first[i], second[i]
            if (p & x and q & y) or (p & y and q & x):
                touching |= 1 << i
    return touching


class ContactGroups:
    """A model's geom groups, and which of them touch in a data.

    Groups (by body): ``finger`` (palm, fingers, pads), ``arm`` (links 0–7), ``table``,
    ``wheelchair``, ``object``, ``left`` / ``right`` (one finger each), ``person`` (the bodies
    ``person`` and ``head``; empty in scenes without them).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        m = model
        names = {m.body(b).name for b in range(m.nbody)}

        def body_geoms(*bodies: str) -> np.ndarray:
            ids = {m.body(b).id for b in bodies}
            return np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] in ids], dtype=int)

        self._groups = {
            "finger": body_geoms("palm", "finger_left", "finger_right"),
            "arm": body_geoms(*(f"link{i}" for i in range(8))),
            "table": body_geoms("table"),
            "wheelchair": body_geoms("wheelchair"),
            "object": body_geoms("object"),
            "left": body_geoms("finger_left"),
            "right": body_geoms("finger_right"),
            "person": body_geoms(*(b for b in ("person", "head") if b in names)),
        }
        # One bit per group and geom; touching() reads them in a compiled loop over the contacts.
        self._bit = {k: 1 << i for i, k in enumerate(self._groups)}
        bits = np.zeros(m.ngeom, dtype=np.int64)
        for k, ids in self._groups.items():
            bits[ids] |= self._bit[k]
        self._bits_array = bits
        self._geom_bits: list[int] = bits.tolist()
        self._first = np.array([self._bit[x] for x, _ in CONTACT_GROUPS.values()], dtype=np.int64)
        self._second = np.array([self._bit[y] for _, y in CONTACT_GROUPS.values()], dtype=np.int64)
        self._contacts_of: dict[int, Contacts] = {}

    def touching(self, data: mujoco.MjData) -> Contacts:
        """Which groups are in contact in ``data`` (its contacts from the last step)."""
        # A C-ordered copy: MuJoCo's view is strided from two contacts on and would compile a
        # second version of _touching.
        geom = np.ascontiguousarray(data.contact.geom[: data.ncon])
        touching = _touching(geom, self._bits_array, self._first, self._second)
        seen = self._contacts_of.get(touching)
        if seen is None:  # Contacts is immutable: one instance per set of touching groups
            seen = self._contacts_of[touching] = Contacts(
                **{name: bool(touching >> i & 1) for i, name in enumerate(CONTACT_GROUPS)}
            )
        return seen

    def geom_ids(self, group: str) -> np.ndarray:
        """Geom ids of a group (see the class docstring), a copy.

        Raises:
            InvalidInputError: An unknown group; the message lists the valid ones.
        """
        try:
            return self._groups[group].copy()
        except KeyError:
            valid = ", ".join(self._groups)
            raise InvalidInputError(f"unknown geom group {group!r}; valid: {valid}") from None

    def in_contact(self, group: str, data: mujoco.MjData) -> bool:
        """Whether any of a group's geoms touches a geom outside it in ``data``."""
        bit = self._bit[group]
        bits = self._geom_bits
        return any(bool(bits[g1] & bit) != bool(bits[g2] & bit)
                   for g1, g2 in data.contact.geom[: data.ncon].tolist())

    def force_on(self, group: str, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Total normal contact force on a group's geoms from every other geom, N: the sum of
        ``mj_contactForce``'s normal component over the contacts between the group and the
        rest. ``data``'s acceleration stage must be current."""
        bit = self._bit[group]
        bits = self._geom_bits
        total = 0.0
        force = np.zeros(6)
        for i in range(data.ncon):
            g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
            if bool(bits[g1] & bit) != bool(bits[g2] & bit):
                mujoco.mj_contactForce(model, data, i, force)
                total += abs(float(force[0]))
        return total
