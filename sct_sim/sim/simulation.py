"""The simulated world: load a scenario, reset, step with a TCP target, observe.

Conventions: world frame as in docs/design.md §5.1 (origin on the floor under the seat centre, x
forward, y left, z up), metres, seconds. Quaternions are MuJoCo's ``(w, x, y, z)``, unit norm.

Only :meth:`Simulation.reset` (and :meth:`Simulation.set_state`, which restores a saved state)
write the physics configuration; :meth:`Simulation.step` moves the arm only through its
position actuators. The substeps of a control period are :mod:`sct_sim.sim.physics`, which
geom groups touch :mod:`sct_sim.sim.contacts`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sct_sim.errors import InvalidInputError, SctSimError
from sct_sim.sim.contacts import ContactGroups, Contacts
from sct_sim.sim.controller import ARM_JOINTS, CONTROL_DT, DiffIKController, arm_model
from sct_sim.sim.physics import ControlPeriod
from sct_sim.sim.scenarios import Scenario, get_scenario

#: MuJoCo state components saved by :meth:`Simulation.state`: everything mj_step depends on
#: (time, qpos, qvel, act, warm start, ctrl, applied forces, mocap, equality activation).
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION

#: A jittered start pose keeps this far inside every joint's range, rad (about 3°): a joint
#: started on its limit would have the IK's limit constraint active from the first tick.
JOINT_MARGIN_RAD = 0.05

#: Gap between the finger pads with the fingers fully closed and fully open, metres.
PAD_GAP_CLOSED = 0.012
FINGER_TRAVEL = 0.045
#: Speed of each finger's position target, m/s (a full close takes 0.3 s, like an electric
#: parallel gripper); it keeps the jaws from slamming into the object.
FINGER_SPEED = 0.15


class SimUnstable(SctSimError, RuntimeError):
    """The physics diverged (MuJoCo flagged a bad acceleration / position / velocity, or a NaN).

    Trials report it as the failure reason ``sim_unstable``.
    """


def _index(ids: list[int]) -> slice | np.ndarray:
    """A slice for consecutive ids (a view, cheaper to index with every tick), else the ids."""
    if ids == list(range(ids[0], ids[0] + len(ids))):
        return slice(ids[0], ids[0] + len(ids))
    return np.array(ids)


_BOOLS = (bool, np.bool_)  # a gripper command that opens or closes


def _quat_tilt_deg(quat: np.ndarray) -> float:
    """Angle between the body's z axis and the world's z axis, degrees."""
    _w, x, y, _z = quat.tolist()
    # Third column of the rotation matrix, z component: 1 - 2(x² + y²).
    cz = 1.0 - 2.0 * (x * x + y * y)
    return math.degrees(math.acos(min(max(cz, -1.0), 1.0)))


class Simulation:
    """One scenario's physics, controller and observations.

    Args:
        scenario: The scenario to load.
        control_dt: Control period, seconds (the IK runs once per period).
        object_jitter: Half-width of the uniform jitter of the object's (x, y) at reset, m.
        start_jitter_rad: Half-width of the uniform jitter of the arm joints at reset, rad.
        timestep: Physics timestep, seconds, instead of the scene's (2 ms); ``control_dt`` must
            be a multiple of it. Playback uses it to see how a recording depends on it.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        control_dt: float = CONTROL_DT,
        object_jitter: float = 0.01,
        start_jitter_rad: float = 0.03,
        timestep: float | None = None,
    ) -> None:
        self.scenario = scenario
        spec = mujoco.MjSpec.from_file(str(scenario.path))
        self.model: mujoco.MjModel = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        if timestep is not None:
            if not (np.isfinite(timestep) and 0.0 < timestep <= control_dt):
                raise InvalidInputError(
                    f"timestep must be a finite number in (0, control_dt = {control_dt}], "
                    f"got {timestep!r}"
                )
            m.opt.timestep = float(timestep)
        n_sub = round(control_dt / m.opt.timestep)
        if n_sub < 1 or abs(n_sub * m.opt.timestep - control_dt) > 1e-9:
            raise InvalidInputError(
                f"control_dt must be a multiple of the physics timestep {m.opt.timestep}, "
                f"got {control_dt}"
            )
        self.n_substeps = n_sub
        self.control_dt = n_sub * m.opt.timestep
        self.object_jitter = float(object_jitter)
        self.start_jitter_rad = float(start_jitter_rad)

        self._arm_qadr = _index([m.joint(j).qposadr[0] for j in ARM_JOINTS])
        self._arm_vadr = _index([m.joint(j).dofadr[0] for j in ARM_JOINTS])
        self._arm_act = _index([m.actuator(j).id for j in ARM_JOINTS])
        self._grip_act = m.actuator("gripper").id
        self._finger_qadr = [m.joint(n).qposadr[0] for n in ("finger_left", "finger_right")]
        self._tcp = m.site("tcp").id
        self._tcp_xpos = self.data.site_xpos[self._tcp]  # views: live
        self._tcp_xmat = self.data.site_xmat[self._tcp]
        # The seated person: a mocap body `head`, in the drinking scenes only; everything
        # below works without it.
        names = {m.body(b).name for b in range(m.nbody)}
        self._head_mocap = int(m.body_mocapid[m.body("head").id]) if "head" in names else -1
        obj_joint = m.joint("object")
        self._obj_qadr = a = int(obj_joint.qposadr[0])
        self._obj_pos = self.data.qpos[a : a + 3]  # views: live
        self._obj_quat = self.data.qpos[a + 3 : a + 7]
        self._obj_body = m.body("object").id
        self.rest_key = m.key("rest").id
        self.home_key = m.key("home").id
        self._contact_groups = ContactGroups(m)

        home = m.key_qpos[self.home_key][self._arm_qadr]
        self.controller = DiffIKController(arm_model(spec), self.control_dt, posture=home)
        self.object_rest_z = 0.0
        self.unstable = False
        self._period = ControlPeriod(m, self.data, n_sub)
        self._forces_stale = False  # the acceleration stage waits for compute_forces()
        self.reset()

    # ----------------------------------------------------------------------------- reset
    def reset(
        self,
        seed: int = 0,
        object_xy: tuple[float, float] | np.ndarray | None = None,
        start_jitter: bool = True,
        keyframe: str = "rest",
    ) -> None:
        """Put the arm at a keyframe and the object on the table.

        Deterministic for a given argument set: the same seed gives the same state. In a scene
        with a mocap ``head`` the head is put at its keyframe position plus the scenario's
        ``head_offset`` and a uniform jitter of ``head_jitter`` per axis, drawn after the other
        draws so that scenes without a head draw what they always did.

        Args:
            seed: Seed of the jitter (object (x, y) and yaw; arm joints; head).
            object_xy: Explicit object (x, y) on the table, world frame; jitter is not added.
                ``None`` uses the scene's placement plus a uniform jitter of
                ``object_jitter``.
            start_jitter: Jitter the arm's joints by up to ``start_jitter_rad`` around the key.
            keyframe: ``"rest"`` (raised in front of the user) or ``"home"``.
        """
        m, d = self.model, self.data
        try:
            key = m.key(keyframe).id
        except KeyError:
            raise InvalidInputError(
                f"unknown keyframe {keyframe!r}; valid keyframes: rest, home"
            ) from None
        rng = np.random.default_rng(seed)
        mujoco.mj_resetDataKeyframe(m, d, key)
        arm_q = d.qpos[self._arm_qadr].copy()
        if start_jitter:
            arm_q += rng.uniform(-self.start_jitter_rad, self.start_jitter_rad, size=arm_q.shape)
            lo, hi = m.jnt_range[[m.joint(j).id for j in ARM_JOINTS]].T
            arm_q = np.clip(arm_q, lo + JOINT_MARGIN_RAD, hi - JOINT_MARGIN_RAD)
        d.qpos[self._arm_qadr] = arm_q
        d.ctrl[self._arm_act] = arm_q
        a = self._obj_qadr
        if object_xy is None:
            d.qpos[a : a + 2] += rng.uniform(-self.object_jitter, self.object_jitter, size=2)
        else:
            xy = np.asarray(object_xy, dtype=float)
            if xy.shape != (2,) or not np.all(np.isfinite(xy)):
                raise InvalidInputError(f"object_xy must be 2 finite numbers, got {object_xy!r}")
            d.qpos[a : a + 2] = xy
        yaw = rng.uniform(-np.pi, np.pi)
        d.qpos[a + 3 : a + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        if self._head_mocap >= 0:
            jitter = self.scenario.head_jitter
            # mj_resetDataKeyframe has put the head at the keyframe's mpos.
            d.mocap_pos[self._head_mocap] += np.asarray(self.scenario.head_offset, dtype=float)
            d.mocap_pos[self._head_mocap] += rng.uniform(-jitter, jitter, size=3)
        mujoco.mj_forward(m, d)
        self._forces_stale = False
        self.object_rest_z = float(d.qpos[a + 2])
        self.controller.reset(arm_q)
        self.unstable = False
        self.last_command: tuple[np.ndarray, np.ndarray, float] | None = None

    # ------------------------------------------------------------------------------ step
    def step(
        self,
        target_pos: np.ndarray,
        target_quat: np.ndarray,
        gripper: bool | float = False,
    ) -> None:
        """Advance one control period: IK tick, then ``n_substeps`` physics steps.

        Args:
            target_pos: TCP target position (3,), world frame, metres.
            target_quat: TCP target orientation (4,), unit quaternion (w, x, y, z).
            gripper: ``True`` closes, ``False`` opens; a float in [0, 1] is the commanded
                opening as a fraction of the full opening (1 = open).

        Raises:
            InvalidInputError: On a wrongly shaped or non-finite target.
            SimUnstable: If the physics diverges; :attr:`unstable` stays True until reset.
        """
        if self.unstable:
            raise SimUnstable("the simulation is unstable; call reset() first")
        pos = np.asarray(target_pos, dtype=float)
        quat = np.asarray(target_quat, dtype=float)
        if pos.shape != (3,) or not all(map(math.isfinite, pos.tolist())):
            raise InvalidInputError(f"target_pos must be 3 finite numbers, got {target_pos!r}")
        norm = math.sqrt(quat.dot(quat)) if quat.shape == (4,) else 0.0
        if not (math.isfinite(norm) and norm > 1e-9):
            raise InvalidInputError(
                f"target_quat must be 4 finite numbers (w, x, y, z), not zero, got {target_quat!r}"
            )
        if isinstance(gripper, _BOOLS):
            opening = 0.0 if gripper else 1.0
        else:
            opening = float(gripper)
            if not 0.0 <= opening <= 1.0:
                raise InvalidInputError(f"gripper opening must be in [0, 1], got {gripper!r}")
        # What this step was asked (an episode recorder keeps it: a replay of these is exact).
        self.last_command = (pos.copy(), quat.copy(), opening)
        d = self.data
        d.ctrl[self._arm_act] = self.controller.command(
            d.qpos[self._arm_qadr], pos, quat / norm
        )
        step = FINGER_SPEED * self.control_dt
        current = float(d.ctrl[self._grip_act])
        d.ctrl[self._grip_act] = current + min(max(opening * FINGER_TRAVEL - current, -step), step)
        diverged = self._period.advance()  # physics, see sct_sim.sim.physics
        self._forces_stale = True
        if diverged:
            self.unstable = True
            raise SimUnstable(f"physics diverged at t={d.time:.3f} s in {self.scenario.name}")

    # ------------------------------------------------------------------------ observing
    @property
    def time(self) -> float:
        """Simulation time, seconds since reset."""
        return float(self.data.time)

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured TCP position (3,) and orientation (w, x, y, z) in the world frame."""
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self._tcp_xmat)
        return self._tcp_xpos.copy(), quat

    def tcp_position(self) -> np.ndarray:
        """Measured TCP position (3,), world frame: :meth:`tcp_pose`'s first half."""
        return self._tcp_xpos.copy()

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Object position (3,) (centre of its base) and orientation (w, x, y, z)."""
        return self._obj_pos.copy(), self._obj_quat.copy()

    def joint_positions(self) -> np.ndarray:
        """Measured arm joint positions (7,), rad."""
        return self.data.qpos[self._arm_qadr].copy()

    def joint_velocities(self) -> np.ndarray:
        """Measured arm joint velocities (7,), rad/s."""
        return self.data.qvel[self._arm_vadr].copy()

    def gripper_opening(self) -> float:
        """Measured gap between the finger pads, metres."""
        return float(PAD_GAP_CLOSED + self.data.qpos[self._finger_qadr].sum())

    def lift_height(self) -> float:
        """Object height above its rest height at reset, metres."""
        return float(self._obj_pos[2]) - self.object_rest_z

    def tilt_deg(self) -> float:
        """Tilt of the object's axis from vertical, degrees."""
        return _quat_tilt_deg(self._obj_quat)

    def site_pos(self, name: str) -> np.ndarray:
        """World position (3,) of the named site (``tcp``, ``object``, ``mouth``, ...)."""
        m = self.model
        try:
            site = m.site(name).id
        except KeyError:
            valid = ", ".join(m.site(i).name for i in range(m.nsite))
            raise InvalidInputError(f"unknown site {name!r}; valid sites: {valid}") from None
        return self.data.site_xpos[site].copy()

    def rim_point(self, toward: np.ndarray) -> np.ndarray:
        """The point of the object's top rim nearest to the world point ``toward``, (3,).

        The rim is the circle of radius ``scenario.rim_radius`` about the object's z axis at
        ``scenario.object_height`` above its base (the object frame's origin). A point on the
        axis itself is equally near every rim point; the one along the object's x axis is
        returned then.
        """
        p = np.asarray(toward, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidInputError(f"toward must be 3 finite numbers, got {toward!r}")
        rot = self.data.xmat[self._obj_body].reshape(3, 3)
        axis = rot[:, 2]
        centre = self.object_pose()[0] + self.scenario.object_height * axis
        radial = (p - centre) - ((p - centre) @ axis) * axis
        norm = float(np.linalg.norm(radial))
        direction = radial / norm if norm > 1e-9 else rot[:, 0]
        return centre + self.scenario.rim_radius * direction

    def rim_distance(self, site: str = "mouth") -> float:
        """Distance from a site (the mouth by default) to the nearest point of the rim, m."""
        p = self.site_pos(site)
        return float(np.linalg.norm(p - self.rim_point(p)))

    def person_force(self) -> float:
        """Total normal contact force on the person's geoms from everything else, N.

        Sums ``mj_contactForce``'s normal component over the current contacts between a person
        geom and any other geom (the arm, the gripper, the object): what the person feels; a
        drink must keep it low (docs/design.md §5.1). Zero in scenes without a person.
        """
        groups = self._contact_groups
        if not groups.in_contact("person", self.data):
            return 0.0  # and the forces need not be computed (a drink asks every tick)
        self.compute_forces()
        return groups.force_on("person", self.model, self.data)

    def compute_forces(self) -> None:
        """Bring the acceleration stage of ``data`` (actuator and contact forces, ``qacc``,
        acceleration sensors) to the current state, as ``mj_forward`` would: a step leaves it
        for the first reader (:meth:`person_force` calls this itself)."""
        if self._forces_stale:
            mujoco.mj_forwardSkip(self.model, self.data, mujoco.mjtStage.mjSTAGE_VEL, 0)
            self._forces_stale = False

    def contacts(self) -> Contacts:
        """Which geom groups are in contact now (from the last physics step)."""
        return self._contact_groups.touching(self.data)

    def geom_ids(self, group: str) -> np.ndarray:
        """Geom ids of a group: ``finger`` (palm, fingers, pads), ``arm``, ``table``,
        ``wheelchair``, ``object``, ``left`` / ``right`` (one finger each), ``person`` (body
        and head; empty in scenes without a person)."""
        return self._contact_groups.geom_ids(group)

    def grasped(self) -> bool:
        """True when both fingers touch the object (:attr:`Contacts.grasped`)."""
        return self.contacts().grasped

    # --------------------------------------------------------------------------- state
    @property
    def state_size(self) -> int:
        """Length of the vector returned by :meth:`state`."""
        return mujoco.mj_stateSize(self.model, STATE_SPEC) + len(ARM_JOINTS) + 1

    def state(self) -> np.ndarray:
        """Everything needed to continue exactly from here.

        Layout: ``mj_getState(..., mjSTATE_INTEGRATION)``, then the IK configuration (7), then
        the object's rest height.
        """
        mj = np.empty(mujoco.mj_stateSize(self.model, STATE_SPEC))
        mujoco.mj_getState(self.model, self.data, mj, STATE_SPEC)
        return np.concatenate([mj, self.controller.configuration.q, [self.object_rest_z]])

    def set_state(self, state: np.ndarray) -> None:
        """Restore a vector from :meth:`state` (same scenario)."""
        state = np.asarray(state, dtype=float)
        if state.shape != (self.state_size,):
            raise InvalidInputError(
                f"state must have shape ({self.state_size},) for {self.scenario.name}, "
                f"got {state.shape}"
            )
        n = mujoco.mj_stateSize(self.model, STATE_SPEC)
        mujoco.mj_setState(self.model, self.data, state[:n], STATE_SPEC)
        mujoco.mj_forward(self.model, self.data)
        self._forces_stale = False
        self.controller.reset(state[n : n + len(ARM_JOINTS)])
        self.object_rest_z = float(state[-1])
        self.unstable = False


def load_scenario(name: str, **kwargs) -> Simulation:
    """Load a scenario by name (see :data:`sct_sim.sim.SCENARIOS`) and reset it with seed 0.

    Raises:
        InvalidInputError: On an unknown name; the message lists the valid ones.
    """
    return Simulation(get_scenario(name), **kwargs)
