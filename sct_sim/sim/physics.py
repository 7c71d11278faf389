"""The physics of one control period: ``n`` MuJoCo substeps, and whether they diverged
(docs/design.md §5.1).

:class:`ControlPeriod` computes bit for bit what ``mj_step(m, d, nstep=n)`` then
``mj_forward`` compute, one position stage and one acceleration stage cheaper; the
:class:`~sct_sim.sim.Simulation` runs it once per control tick, after the controller has set
``ctrl``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

#: MuJoCo's warnings of a diverged state: bad position, velocity, acceleration (consecutive).
_BAD_WARNINGS = slice(
    int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQACC) + 1
)

#: One integration step of the MuJoCo integrators, as mj_step dispatches it after its forward
#: pass (another integrator takes plain mj_step).
_INTEGRATORS = {
    int(mujoco.mjtIntegrator.mjINT_EULER): mujoco.mj_Euler,
    int(mujoco.mjtIntegrator.mjINT_RK4): lambda m, d: mujoco.mj_RungeKutta(m, d, 4),
    int(mujoco.mjtIntegrator.mjINT_IMPLICIT): mujoco.mj_implicit,
    int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST): mujoco.mj_implicit,
}


def _all_finite(x: np.ndarray) -> bool:
    """No NaN or inf in ``x``: either makes the dot product non-finite (so does an entry beyond
    1e154, far past what MuJoCo itself calls a diverged state, ``mjMAXVAL`` = 1e10)."""
    return math.isfinite(x.dot(x))


class ControlPeriod:
    """``n_substeps`` physics steps of ``model`` on ``data`` per :meth:`advance`.

    Every way into a period (the previous one, a reset, a restored state followed by
    ``mj_forward``) ends with the position and velocity stages at the current state, and only
    ``ctrl`` has changed since: so the first substep reuses them (kinematics, contacts,
    constraint Jacobians, passive forces, which ``ctrl`` does not enter) and recomputes from
    actuation on, as ``mj_forwardSkip`` allows, before the scene's integrator. The closing
    pass makes the positions, velocities and contacts observed match the state reached; the
    acceleration stage (actuator and contact forces, ``qacc``), which the next substep
    recomputes and nothing in a period reads, is left for the first reader
    (``mj_forwardSkip`` from the velocity stage). A caller that writes the state otherwise must
    run ``mj_forward`` before the next period.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, n_substeps: int) -> None:
        self.model, self.data, self.n_substeps = model, data, int(n_substeps)
        self._integrate = _INTEGRATORS.get(int(model.opt.integrator))
        self._bad_warnings = data.warning.number[_BAD_WARNINGS]  # a view: live counts

    def advance(self) -> bool:
        """Run the substeps; True if the physics diverged (MuJoCo warned of a bad position,
        velocity or acceleration, or ``qpos`` / ``qvel`` is no longer finite)."""
        m, d = self.model, self.data
        counts = self._bad_warnings.tolist()
        if self._integrate is None:
            mujoco.mj_step(m, d, nstep=self.n_substeps)
        else:
            mujoco.mj_checkPos(m, d)
            mujoco.mj_checkVel(m, d)
            mujoco.mj_forwardSkip(m, d, mujoco.mjtStage.mjSTAGE_VEL, 0)
            mujoco.mj_checkAcc(m, d)
            self._integrate(m, d)
            if self.n_substeps > 1:
                mujoco.mj_step(m, d, nstep=self.n_substeps - 1)
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_sensorPos(m, d)
        mujoco.mj_fwdVelocity(m, d)
        mujoco.mj_sensorVel(m, d)
        bad = self._bad_warnings.tolist() != counts
        return bad or not (_all_finite(d.qpos) and _all_finite(d.qvel))
