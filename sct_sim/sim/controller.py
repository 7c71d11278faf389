"""Differential-IK controller of the arm (mink), docs/design.md §5.2.

One tick turns a TCP target pose into joint position targets for the arm's position actuators:

1. The IK configuration ``q_ik`` (its own ``MjData`` on an arm-only model) is kept within
   ``sync_tolerance`` of the measured joint positions. The IK integrates on its own, which is
   smooth and does not feed the actuators' tracking lag back into the IK; the bound stops it from
   winding up when contact blocks the arm, so that nothing jumps when the arm is released.
2. The target is clamped to at most ``max_linear_speed * dt`` and ``max_angular_speed * dt`` away
   from the IK's current TCP pose, so a far or unreachable target is approached at bounded speed
   and saturates smoothly.
3. One QP (daqp) gives the joint step ``dq = v dt``: a mink FrameTask on the ``tcp`` site and a
   small cost toward the ``home`` posture for the redundancy, under the joint position and
   velocity limits (simple bounds on ``dq``) and the collision-avoidance rows between the arm
   links and the table / wheelchair (:mod:`sct_sim.sim.collision_limit`, rows only for the
   pairs that are near). It is the QP mink's ``build_ik`` makes from a PostureTask,
   ConfigurationLimit, VelocityLimit and CollisionAvoidanceLimit, built without the rows that
   cannot bind.
4. ``q_ik += v dt`` becomes the actuators' position targets. Nothing here writes the physics
   ``qpos``.

Quaternions are MuJoCo's ``(w, x, y, z)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import daqp
import mink
import mink.tasks.frame_task
import mujoco
import numpy as np

from sct_sim.compiled import compiled
from sct_sim.errors import InvalidInputError
from sct_sim.sim.collision_limit import CollisionRows
from sct_sim.sim.collision_limit import collision_pairs as _collision_pairs

#: The control period, s: the IK runs (and the SCT ticks) at 100 Hz.
CONTROL_DT = 0.01
#: Arm joints, base to flange.
ARM_JOINTS: tuple[str, ...] = ("a1", "a2", "a3", "a4", "a5", "a6", "a7")

#: Arm collision geoms kept away from the table top. The gripper is left out on purpose: it has
#: to work a few centimetres above the table, and a finger–table contact is a failure that the
#: Shared Control Template (not the IK) must prevent, so it has to stay observable.
ARM_TABLE_GEOMS: tuple[str, ...] = ("link3_col", "link4_col", "link5_col", "link6_col")
#: Arm and gripper collision geoms kept away from the wheelchair (and thus from its user).
ARM_CHAIR_GEOMS: tuple[str, ...] = ("link4_col", "link5_col", "link6_col", "palm_col")
TABLE_GEOMS: tuple[str, ...] = ("table_top",)
CHAIR_GEOMS: tuple[str, ...] = ("seat", "armrest_right", "wheel_right", "back")

#: Levenberg-Marquardt damping of the QP's Hessian (on every joint).
DAMPING = 1e-4
#: Share of the distance to a joint limit, or of a pair's clearance, the IK may close per tick.
LIMIT_GAIN = 0.5
#: The IK keeps this far from each joint's range, rad.
JOINT_LIMIT_MARGIN = 0.03
#: Clearance the collision rows keep between a pair, and the distance they start at, m.
COLLISION_MIN_DISTANCE = 0.005
COLLISION_DETECTION = 0.05

#: mink's compiled SE(3) operations, exactly those its FrameTask computes with (None when mink
#: runs without them: then the FrameTask itself computes the residual, a little slower).
_SE3_OPS = getattr(mink.tasks.frame_task, "_native", None)


def arm_model(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile the IK's model from a scenario spec: the arm and the static world only.

    The object, the finger joints (the fingers become rigid, closed; no IK pair uses them), their
    coupling, tendon and actuator and the keyframes are removed, so the IK's configuration is
    exactly the seven arm joints. ``spec`` is modified; pass a copy.
    """
    for key in list(spec.keys):
        spec.delete(key)
    for eq in list(spec.equalities):
        spec.delete(eq)
    spec.delete(spec.actuator("gripper"))
    spec.delete(spec.tendon("grip"))
    for name in ("finger_left", "finger_right"):
        spec.delete(spec.joint(name))
    if spec.body("object") is not None:
        spec.delete(spec.body("object"))
    return spec.compile()


def _clamp_quat_step(
    out: np.ndarray, q_from: np.ndarray, q_to: np.ndarray, max_angle: float, err: np.ndarray
) -> None:
    """``out`` = ``q_from`` rotated toward ``q_to`` by at most ``max_angle`` radians (shortest
    way); ``err`` (3,) is scratch space."""
    mujoco.mju_subQuat(err, q_to, q_from)  # q_from * exp(err) = q_to, err in the local frame
    angle = math.sqrt(err.dot(err))
    if angle <= max_angle:
        out[:] = q_to
        return
    out[:] = q_from
    mujoco.mju_quatIntegrate(out, err / angle, max_angle)


@compiled
def _qp_terms(
    w_jac: np.ndarray, w_err: np.ndarray, diagonal: float, q: np.ndarray, posture: np.ndarray,
    p2: float, q_limits: np.ndarray, gain: float, max_step: np.ndarray,
    hessian: np.ndarray, gradient: np.ndarray, upper: np.ndarray, lower: np.ndarray,
) -> None:  # fmt: skip
    """The QP's terms into the buffers (see :meth:`DiffIKController._solve`):
    ``H = W^T W + diagonal I``, ``c = p² (q - q_home) - W^T e`` and the simple bounds
    ``max(gain (q_min - q), -v_max dt) <= dq <= min(gain (q_max - q), v_max dt)``. Compiled
    code does not check bounds: the controller made every array with the model's nv."""
    nv, rows = q.shape[0], w_jac.shape[0]
    for i in range(nv):
        for j in range(i, nv):
            h = 0.0
            for r in range(rows):
                h += w_jac[r, i] * w_jac[r, j]
            hessian[i, j] = h
            hessian[j, i] = h
        hessian[i, i] += diagonal
        g = 0.0
        for r in range(rows):
            g += w_err[r] * w_jac[r, i]
        gradient[i] = (q[i] - posture[i]) * p2 - g
        upper[i] = min(gain * (q_limits[0, i] - q[i]), max_step[i])
        lower[i] = max(gain * (q_limits[1, i] - q[i]), -max_step[i])


class DiffIKController:
    """mink differential IK with joint position output.

    Args:
        model: The arm-only kinematic model (:func:`arm_model`): the seven arm joints and
            nothing else, with the static world for collision avoidance.
        dt: Control period in seconds.
        posture: Arm configuration (7,) the redundancy is pulled toward.
        max_linear_speed: Bound on the TCP target's speed, m/s.
        max_angular_speed: Bound on the TCP target's angular speed, rad/s.
        velocity_scale: Fraction of the data-sheet joint speeds (joint ``user`` field) the IK
            may use; below 1 so that the physical joints, which lag the command slightly, stay
            under the real limits.
        posture_cost: Cost of the PostureTask (the FrameTask costs 1 per metre / radian).
        sync_tolerance: Largest allowed gap, in rad, between the IK configuration and the
            measured joint positions.
        collision_pairs: mink collision pairs (arm geoms, obstacle geoms); ``None`` uses the
            arm–table and arm–wheelchair pairs above.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        dt: float,
        posture: np.ndarray,
        *,
        max_linear_speed: float = 0.3,
        max_angular_speed: float = 1.2,
        velocity_scale: float = 0.9,
        posture_cost: float = 1e-2,
        sync_tolerance: float = 0.1,
        collision_pairs: Sequence[tuple[Sequence[str], Sequence[str]]] | None = None,
    ) -> None:
        if not dt > 0:
            raise InvalidInputError(f"control period must be positive, got {dt}")
        self.model = model
        self.dt = float(dt)
        self.max_linear_speed = float(max_linear_speed)
        self.max_angular_speed = float(max_angular_speed)
        self.sync_tolerance = float(sync_tolerance)
        if model.nq != len(ARM_JOINTS):
            raise InvalidInputError(
                f"the IK model must have the {len(ARM_JOINTS)} arm joints only, got nq={model.nq}"
            )

        self.configuration = mink.Configuration(model, np.asarray(posture, dtype=float))
        self.frame_task = mink.FrameTask(
            "tcp", "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3
        )
        self.posture = posture
        self.posture_cost = float(posture_cost)
        # The data-sheet joint speeds are in each joint's `user` field (rad/s).
        self.max_joint_speed = velocity_scale * np.array(
            [float(model.joint(j).user[0]) for j in ARM_JOINTS]
        )
        joints = [model.joint(j).id for j in ARM_JOINTS]
        if [model.jnt_dofadr[j] for j in joints] != list(range(model.nv)) or any(
            model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE for j in joints
        ):
            raise InvalidInputError("the IK model's joints must be the arm's hinges, in order")
        limited = model.jnt_limited[joints].astype(bool)
        lo, hi = model.jnt_range[joints].T
        self.q_min = np.where(limited, lo + JOINT_LIMIT_MARGIN, -np.inf)
        self.q_max = np.where(limited, hi - JOINT_LIMIT_MARGIN, np.inf)
        if collision_pairs is None:
            collision_pairs = [(ARM_TABLE_GEOMS, TABLE_GEOMS), (ARM_CHAIR_GEOMS, CHAIR_GEOMS)]
        self.collisions = CollisionRows(
            model,
            _collision_pairs(model, collision_pairs),
            gain=LIMIT_GAIN,  # the joint limits' gain too (_solve): one home per controller
            min_distance=COLLISION_MIN_DISTANCE,
            detection=COLLISION_DETECTION,
        )
        self._tcp_id = model.site("tcp").id
        self._stale = False  # the IK data's kinematics lag its qpos (after command)
        self._max_step = self.max_joint_speed * self.dt
        self._q_limits = np.stack([self.q_max, self.q_min])
        # Views into the IK data and buffers reused every tick: a tick runs a few dozen small
        # array operations, and their per-call cost is most of the IK's time.
        d = self.configuration.data
        self._qpos = d.qpos
        self._tcp_xpos = d.site_xpos[self._tcp_id]
        self._tcp_xmat = d.site_xmat[self._tcp_id]
        self._goal = np.empty(7)  # this tick's clamped target, mink's (w, x, y, z, x, y, z)
        self._quat = np.empty(4)
        self._quat_err = np.empty(3)
        self._gap = np.empty(model.nv)
        self._jac = np.empty((6, model.nv))
        self._hessian = np.empty((model.nv, model.nv))
        self._gradient = np.empty(model.nv)
        self._cost_column = self.frame_task.cost[:, None]
        n_bounds = model.nv + len(self.collisions.pairs)
        self._upper = np.empty(n_bounds)  # simple bounds, then the collision rows' h
        self._lower = np.full(n_bounds, -1e30)  # the rows have no lower bound
        self._sense = np.zeros(n_bounds, dtype=np.int32)

    @property
    def posture(self) -> np.ndarray:
        """Arm configuration (7,) the redundancy is pulled toward."""
        return self._posture

    @posture.setter
    def posture(self, value: np.ndarray) -> None:
        posture = np.array(value, dtype=float)
        if posture.shape != (self.model.nv,) or not np.isfinite(posture).all():
            raise InvalidInputError(
                f"posture: expected {self.model.nv} finite joint angles, got shape {posture.shape}"
            )
        self._posture = posture

    @property
    def q(self) -> np.ndarray:
        """IK configuration (copy), (7,)."""
        return self.configuration.q.copy()

    def reset(self, q: np.ndarray) -> None:
        """Start the IK at arm configuration ``q`` (7,)."""
        self.configuration.update(np.asarray(q, dtype=float).copy())
        self._stale = False

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """TCP position and quaternion (w, x, y, z) of the IK configuration."""
        self._fresh()
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self._tcp_xmat)
        return self._tcp_xpos.copy(), quat

    def _fresh(self) -> None:
        if self._stale:
            self.configuration.update()
            self._stale = False

    def clamp_target(
        self, target_pos: np.ndarray, target_quat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Limit the target to one tick's worth of motion from the IK's TCP pose."""
        self._fresh()
        self._clamp(np.asarray(target_pos, dtype=float), np.asarray(target_quat, dtype=float))
        return self._goal[4:].copy(), self._goal[:4].copy()

    def _clamp(self, target_pos: np.ndarray, target_quat: np.ndarray) -> None:
        """:meth:`clamp_target` into ``_goal``, from the IK data's current kinematics."""
        pos, quat = self._tcp_xpos, self._quat
        mujoco.mju_mat2Quat(quat, self._tcp_xmat)
        step = target_pos - pos
        dist = math.sqrt(step.dot(step))
        max_step = self.max_linear_speed * self.dt
        if dist > max_step:
            step *= max_step / dist
        np.add(pos, step, out=self._goal[4:])
        _clamp_quat_step(
            self._goal[:4], quat, target_quat, self.max_angular_speed * self.dt, self._quat_err
        )

    def command(
        self, q_measured: np.ndarray, target_pos: np.ndarray, target_quat: np.ndarray
    ) -> np.ndarray:
        """One control tick: returns the arm's joint position targets (7,).

        Args:
            q_measured: Measured arm joint positions (7,).
            target_pos: TCP target position, world frame, metres.
            target_quat: TCP target orientation, unit quaternion (w, x, y, z).
        """
        q_measured = np.asarray(q_measured, dtype=float)
        # Anti-windup: stay within sync_tolerance of the measured arm (see module docstring).
        tol, gap, q = self.sync_tolerance, self._gap, self._qpos
        np.subtract(q, q_measured, out=gap)
        np.maximum(gap, -tol, out=gap)
        np.minimum(gap, tol, out=gap)
        np.add(q_measured, gap, out=q)
        self.configuration.update()
        self._stale = False

        self._clamp(np.asarray(target_pos, dtype=float), np.asarray(target_quat, dtype=float))
        v = self._solve()
        # q_ik += v dt; the kinematics wait for the next tick's update (or tcp_pose).
        mujoco.mj_integratePos(self.model, q, v, self.dt)
        self._stale = True
        return q.copy()

    def _frame_residual(self) -> tuple[np.ndarray, np.ndarray, float]:
        """mink's ``FrameTask.compute_qp_residual`` toward ``_goal``: the cost-weighted Jacobian
        ``W`` (6, nv), weighted error ``e`` (6,) and Levenberg-Marquardt term ``mu``, computed
        with the FrameTask's own SE(3) operations and weights, so bit for bit its result."""
        task = self.frame_task
        if _SE3_OPS is None:
            task.set_target(mink.SE3(self._goal.copy()))
            return task.compute_qp_residual(self.configuration)
        ops, goal, xmat = _SE3_OPS, self._goal, self._tcp_xmat
        frame = ops.xmat_xpos_to_wxyz_xyz(xmat, self._tcp_xpos)
        jac = self._jac
        mujoco.mj_jacSite(self.model, self.configuration.data, jac[:3], jac[3:], self._tcp_id)
        body_jac = ops.se3_rotation_adjoint_from_xmat(xmat).dot(jac)  # in the TCP frame
        error = ops.se3_rminus(goal, frame)
        jacobian = (-ops.se3_jlog(ops.se3_inverse_multiply(goal, frame))).dot(body_jac)
        w_err = task.cost * (-task.gain * error)
        w_err_sq = w_err.dot(w_err)
        return self._cost_column * jacobian, w_err, task.lm_damping * float(w_err_sq)

    def _solve(self) -> np.ndarray:
        """This tick's QP toward ``_goal``, solved by daqp: the joint velocity ``v`` (nv,).

        ``min ½ dq^T H dq + c^T dq`` over the step ``dq = v dt``, with the FrameTask's weighted
        residual ``(W, e, mu)`` and the posture cost ``p``:
        ``H = W^T W + (damping + mu + p²) I``, ``c = -W^T e + p² (q - q_home)``; bounds
        ``max(gain (q_min - q), -v_max dt) <= dq <= min(gain (q_max - q), v_max dt)``; and the
        collision rows ``G dq <= h``. An infeasible QP (which the limits' gains make unlikely)
        holds the arm still instead of raising in the middle of a trial.
        """
        nv, q = self.model.nv, self._qpos
        w_jac, w_err, mu = self._frame_residual()
        p2 = self.posture_cost**2
        _qp_terms(
            w_jac, w_err, DAMPING + mu + p2, q, self.posture, p2, self._q_limits,
            self.collisions.gain, self._max_step, self._hessian, self._gradient, self._upper,
            self._lower,
        )  # fmt: skip
        hessian, gradient = self._hessian, self._gradient
        g_rows, h_rows = self.collisions.rows(self.configuration.data, self.dt)
        n = nv + len(h_rows)
        upper = self._upper
        upper[nv:n] = h_rows  # the rows' bounds follow the simple bounds
        dq, _, exitflag, _ = daqp.solve(
            hessian, gradient, g_rows, upper[:n], self._lower[:n], self._sense[:n]
        )
        if exitflag < 1:
            return np.zeros(nv)
        return dq / self.dt
