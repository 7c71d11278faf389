"""The IK's collision-avoidance rows, for the geom pairs that are near right now.

For a pair of geoms at distance ``d < detection`` with closest points ``p1`` (on geom 1) and
``p2`` (on geom 2), the velocity-damper inequality of mink's ``CollisionAvoidanceLimit`` is

    n^T (J2(p2) - J1(p1)) dq >= -gain (d - d_min) / dt      (0 when d <= d_min),

``n`` the unit vector from ``p1`` to ``p2`` (flipped when the geoms overlap, ``d < 0``) and
``J1``, ``J2`` the points' translational Jacobians: the pair may close at most a ``gain``
share of its remaining clearance per tick. This class builds the same rows (``G dq <= h``) for
the same pairs (mink's filtering: not welded together, not parent and child, passing the
contype / conaffinity check), but only for the pairs that are within ``detection`` now: a
pair farther away gives no row at all, where mink gives an all-zero row bounded by +inf.

Which pairs are near is settled first by a cheap, conservative test: the moving geom's
bounding sphere against the oriented bounding box of a static geom (box, cylinder, capsule,
sphere, ellipsoid; the table top and the wheelchair are boxes and a cylinder), or against the
other geom's bounding sphere when both move. A pair this test cannot bound (a plane, a mesh
held still) always goes to MuJoCo's exact ``mj_geomDistance``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import mujoco
import numpy as np

from sct_sim.compiled import compiled

_BOX_LIKE = {
    int(mujoco.mjtGeom.mjGEOM_BOX): lambda s: s,
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): lambda s: s,
    int(mujoco.mjtGeom.mjGEOM_SPHERE): lambda s: np.full(3, s[0]),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): lambda s: np.array([s[0], s[0], s[1]]),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): lambda s: np.array([s[0], s[0], s[0] + s[1]]),
}


def collision_pairs(
    model: mujoco.MjModel, groups: Sequence[tuple[Sequence[str], Sequence[str]]]
) -> list[tuple[int, int]]:
    """Geom id pairs ``(low, high)`` from groups of geom names, sorted, without the pairs that
    cannot or need not collide: geoms on one rigid body (or bodies welded together), a body
    and its parent, geoms whose contype / conaffinity exclude each other."""
    weld, parent, body = model.body_weldid, model.body_parentid, model.geom_bodyid
    pairs: set[tuple[int, int]] = set()
    for names_a, names_b in groups:
        for a, b in itertools.product(
            [model.geom(n).id for n in names_a], [model.geom(n).id for n in names_b]
        ):
            wa, wb = weld[body[a]], weld[body[b]]
            if wa == wb or wa == weld[parent[wb]] or wb == weld[parent[wa]]:
                continue
            if not (
                model.geom_contype[a] & model.geom_conaffinity[b]
                or model.geom_contype[b] & model.geom_conaffinity[a]
            ):
                continue
            pairs.add((min(a, b), max(a, b)))
    return sorted(pairs)


@compiled
def _near_pairs(
    xpos: np.ndarray, box_pairs: np.ndarray, box_geom: np.ndarray, box_rot_t: np.ndarray,
    box_offset: np.ndarray, box_half: np.ndarray, box_reach2: np.ndarray,
    ss_pairs: np.ndarray, ss_a: np.ndarray, ss_b: np.ndarray, ss_reach2: np.ndarray,
    out: np.ndarray,
) -> int:  # fmt: skip
    """Writes into ``out`` the pairs (box pairs in order, then sphere pairs) whose bounding
    test cannot rule out ``detection``; returns how many."""
    n = 0
    for r in range(box_geom.shape[0]):
        g = box_geom[r]
        gap2 = 0.0
        for a in range(3):
            local = (box_rot_t[r, a, 0] * xpos[g, 0] + box_rot_t[r, a, 1] * xpos[g, 1]
                     + box_rot_t[r, a, 2] * xpos[g, 2] - box_offset[r, a])  # fmt: skip
            outside = abs(local) - box_half[r, a]
            if outside > 0.0:
                gap2 += outside * outside
        if gap2 < box_reach2[r]:
            out[n] = box_pairs[r]
            n += 1
    for r in range(ss_a.shape[0]):
        a, b = ss_a[r], ss_b[r]
        dx, dy, dz = xpos[a, 0] - xpos[b, 0], xpos[a, 1] - xpos[b, 1], xpos[a, 2] - xpos[b, 2]
        if dx * dx + dy * dy + dz * dz < ss_reach2[r]:
            out[n] = ss_pairs[r]
            n += 1
    return n


class CollisionRows:
    """Collision-avoidance inequality rows for the pairs within ``detection`` of each other.

    Args:
        model: The IK's model; bodies welded to the world are the static ones.
        pairs: Geom id pairs (:func:`collision_pairs`).
        gain: Share of the remaining clearance a pair may close per tick, in (0, 1].
        min_distance: Clearance the rows keep, metres.
        detection: Pairs farther apart than this give no row, metres.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        pairs: Sequence[tuple[int, int]],
        *,
        gain: float,
        min_distance: float,
        detection: float,
    ) -> None:
        self.model = model
        self.pairs = list(pairs)
        self.gain = float(gain)
        self.min_distance = float(min_distance)
        self.detection = float(detection)
        static = model.body_weldid[model.geom_bodyid] == 0
        probe = mujoco.MjData(model)
        mujoco.mj_kinematics(model, probe)  # where the static geoms are, for good
        box: list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]] = []
        spheres: list[tuple[int, int, int]] = []
        self._always: list[int] = []
        for k, (a, b) in enumerate(self.pairs):
            if static[a] and static[b]:
                continue  # nothing the IK does moves them
            if static[a] or static[b]:
                moving, still = (b, a) if static[a] else (a, b)
                half = _BOX_LIKE.get(int(model.geom_type[still]))
                if half is None or model.geom_rbound[moving] <= 0:
                    self._always.append(k)
                    continue
                rot = probe.geom_xmat[still].reshape(3, 3)
                size = np.asarray(half(model.geom_size[still]), dtype=float)
                box.append((k, moving, rot.T, rot.T @ probe.geom_xpos[still], size))
            elif model.geom_rbound[a] > 0 and model.geom_rbound[b] > 0:
                spheres.append((k, a, b))
            else:
                self._always.append(k)
        # Sphere against box: with a box's frame (R, o) and half sizes h, the centre c is
        # max(|R^T c - R^T o| - h, 0) away from the box per axis; sphere against sphere, both
        # moving: the centres' distance. One compiled pass over both lists (_near_pairs).
        self._box_pairs = np.array([k for k, *_ in box], dtype=np.int64)
        self._box_geom = np.array([g for _, g, *_ in box], dtype=np.int64)
        self._box_rot_t = np.array([r for *_, r, _, _ in box], dtype=float).reshape(-1, 3, 3)
        self._box_offset = np.array([o for *_, o, _ in box], dtype=float).reshape(-1, 3)
        self._box_half = np.array([h for *_, h in box], dtype=float).reshape(-1, 3)
        self._box_reach2 = (model.geom_rbound[self._box_geom] + self.detection) ** 2
        self._ss_pairs = np.array([k for k, _, _ in spheres], dtype=np.int64)
        self._ss_a = np.array([a for _, a, _ in spheres], dtype=np.int64)
        self._ss_b = np.array([b for _, _, b in spheres], dtype=np.int64)
        reach = model.geom_rbound[self._ss_a] + model.geom_rbound[self._ss_b] + self.detection
        self._ss_reach2 = reach**2
        self._near = np.empty(len(box) + len(spheres), dtype=np.int64)
        self._fromto = np.empty(6)
        self._jac1 = np.empty((3, model.nv))
        self._jac2 = np.empty((3, model.nv))
        self._g = np.empty((len(self.pairs), model.nv))
        self._h = np.empty(len(self.pairs))

    def candidates(self, data: mujoco.MjData) -> list[int]:
        """Indices of the pairs that may be within ``detection`` (a superset of those that
        are): the others are provably farther apart."""
        n = _near_pairs(
            data.geom_xpos, self._box_pairs, self._box_geom, self._box_rot_t, self._box_offset,
            self._box_half, self._box_reach2, self._ss_pairs, self._ss_a, self._ss_b,
            self._ss_reach2, self._near,
        )  # fmt: skip
        return self._always + self._near[:n].tolist()

    def rows(self, data: mujoco.MjData, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)`` with ``G dq <= h`` for every pair within ``detection``; (0, nv) and (0,)
        when none is. ``data`` needs its kinematics and ``mj_comPos`` (for ``mj_jac``). Both
        are views into buffers the next call overwrites."""
        m = self.model
        fromto, jac1, jac2 = self._fromto, self._jac1, self._jac2
        g_rows, h_rows = self._g, self._h
        n = 0
        for k in self.candidates(data):
            a, b = self.pairs[k]
            dist = mujoco.mj_geomDistance(m, data, a, b, self.detection, fromto)
            if dist >= self.detection:
                continue
            normal = fromto[3:] - fromto[:3]
            mujoco.mju_normalize3(normal)
            mujoco.mj_jac(m, data, jac1, None, fromto[:3], m.geom_bodyid[a])
            mujoco.mj_jac(m, data, jac2, None, fromto[3:], m.geom_bodyid[b])
            closing = normal.dot(jac2 - jac1)  # d(distance)/d(dq) for separated geoms
            g_rows[n] = -closing if dist >= 0 else closing
            clearance = dist - self.min_distance
            h_rows[n] = self.gain * clearance / dt if clearance > 0 else 0.0
            n += 1
        return g_rows[:n], h_rows[:n]
