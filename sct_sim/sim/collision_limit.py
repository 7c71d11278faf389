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
        # Sphere against box, for all such pairs at once: with a box's frame (R, o) and half
        # sizes h, the centre c is  max(|R^T (c - o)| - h, 0)  away from the box per axis,
        # which is  max(A c - b, 0)  over the two signs: one matrix A for all pairs.
        # The centres are read as one block of geom_xpos (a view, no gather), from the first
        # moving geom to the last; the columns of the geoms between stay zero.
        movers = sorted({g for _, g, *_ in box})
        self._block = slice(movers[0], movers[-1] + 1) if movers else slice(0, 0)
        slot = {g: g - self._block.start for g in movers}
        n_box = len(box)
        self._to_box = np.zeros((6 * n_box, 3 * (self._block.stop - self._block.start)))
        self._box_bound = np.zeros(6 * n_box)
        self._box_sum = np.zeros((n_box, 6 * n_box))
        for row, (_, g, rot_t, offset, half_size) in enumerate(box):
            for sign, first in ((1.0, 6 * row), (-1.0, 6 * row + 3)):
                cols = slice(3 * slot[g], 3 * slot[g] + 3)
                self._to_box[first : first + 3, cols] = sign * rot_t
                self._box_bound[first : first + 3] = sign * offset + half_size
            self._box_sum[row, 6 * row : 6 * row + 6] = 1.0
        self._box_reach2 = (model.geom_rbound[[g for _, g, *_ in box]] + self.detection) ** 2
        self._box_pairs = np.array([k for k, *_ in box], dtype=int)
        self._outside = np.empty(6 * n_box)
        self._gap2 = np.empty(n_box)
        # Sphere against sphere, both moving.
        self._ss_pairs = np.array([k for k, _, _ in spheres], dtype=int)
        self._ss_a = np.array([a for _, a, _ in spheres], dtype=int)
        self._ss_b = np.array([b for _, _, b in spheres], dtype=int)
        reach = model.geom_rbound[self._ss_a] + model.geom_rbound[self._ss_b] + self.detection
        self._ss_reach2 = reach**2
        self._fromto = np.empty(6)
        self._jac1 = np.empty((3, model.nv))
        self._jac2 = np.empty((3, model.nv))
        self._g = np.empty((len(self.pairs), model.nv))
        self._h = np.empty(len(self.pairs))

    def candidates(self, data: mujoco.MjData) -> list[int]:
        """Indices of the pairs that may be within ``detection`` (a superset of those that
        are): the others are provably farther apart."""
        near = list(self._always)
        if len(self._box_pairs):
            outside, gap2 = self._outside, self._gap2
            np.dot(self._to_box, data.geom_xpos[self._block].reshape(-1), outside)
            np.subtract(outside, self._box_bound, outside)
            np.maximum(outside, 0.0, out=outside)
            np.multiply(outside, outside, outside)
            np.dot(self._box_sum, outside, gap2)
            hits = (gap2 < self._box_reach2).nonzero()[0]
            if len(hits):
                near.extend(self._box_pairs[hits].tolist())
        if len(self._ss_pairs):
            diff = data.geom_xpos[self._ss_a] - data.geom_xpos[self._ss_b]
            near.extend(self._ss_pairs[(diff * diff).sum(1) < self._ss_reach2].tolist())
        return near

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
