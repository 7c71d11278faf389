"""The joystick command, and teleoperation without an SCT (docs/design.md §4.2, §6.1).

:func:`check_command` is the one check of a command every tick takes, in the SCT runtime
(:class:`~sct_sim.sct.runtime.Runtime`) and here; :class:`DirectTeleop` is the baseline the
SCT is compared with: the stick drives the gripper directly, as on today's assistive arms.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sct_sim.errors import InvalidInputError
from sct_sim.sct.interfaces import SimulationView
from sct_sim.sct.quaternions import wxyz_to_xyzw, xyzw_to_wxyz


def check_command(u: Any) -> np.ndarray:
    """A joystick command as a (3,) array clipped to [−1, 1].

    Raises:
        InvalidInputError: wrong shape, or a NaN / inf component (nothing is moved).
    """
    try:
        arr = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"joystick command must be 3 numbers, got {u!r}") from None
    if arr.shape != (3,):
        raise InvalidInputError(f"joystick command must have 3 components, got shape {arr.shape}")
    if not all(map(math.isfinite, arr.tolist())):
        raise InvalidInputError(f"joystick command has a NaN or inf component: {arr.tolist()}")
    return np.minimum(np.maximum(arr, -1.0), 1.0)  # np.clip, at a third of its call cost


class DirectTeleop:
    """Teleoperation without an SCT: the joystick drives the TCP directly (the baseline).

    Same tick interface as :class:`Runtime`: ``v = v_max · u`` moves the target, the trigger
    toggles the gripper, and nothing constrains the target. The orientation stays fixed (the
    demonstrations' grasp orientation) unless the user presses the *mode* button (``switch``):
    the usual assistive-arm interface (e.g. Kinova's) then maps the stick to a rotation about
    the TCP, ``ω = angular_speed · u`` about the world axes, until the next press. Used for
    the no-SCT baselines of the trials and for recording demonstrations from the browser.

    Args:
        sim: A reset simulation.
        orientation: Initial TCP orientation (w, x, y, z).
        v_max: m/s at full deflection.
        angular_speed: rad/s at full deflection in rotation mode.
        leash_m: If given, the target stays within this distance of the measured TCP, as on
            an arm driven by velocity commands: where the arm cannot follow (a joint limit,
            the person's body) the target waits instead of running away.

    Attributes:
        mode: ``"translation"`` or ``"rotation"``.
        switches: Mode switches so far.
    """

    def __init__(
        self, sim: SimulationView, orientation: np.ndarray, v_max: float = 0.10,
        angular_speed: float = np.radians(30.0),
        leash_m: float | None = None,
    ) -> None:
        q = np.asarray(orientation, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            raise InvalidInputError(f"orientation must be a (w, x, y, z) quaternion, got {q}")
        for name, value in (("v_max", v_max), ("angular_speed", angular_speed),
                            ("leash_m", 1.0 if leash_m is None else leash_m)):
            if not (np.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be a finite number > 0, got {value!r}")
        self.sim = sim
        self.orientation = q / np.linalg.norm(q)
        self.v_max = float(v_max)
        self.angular_speed = float(angular_speed)
        self.leash_m = None if leash_m is None else float(leash_m)
        self.reset()

    def reset(self) -> None:
        """Start at the measured TCP position, gripper open, translation mode."""
        self.target = self.sim.tcp_pose()[0]
        self.target_quat = self.orientation.copy()
        self.closed = False
        self.done = False
        self.mode = "translation"
        self.switches = 0
        self.events: list[tuple[float, str, str]] = []

    @property
    def state_name(self) -> str:
        return "closed" if self.closed else "open"

    def tick(self, u: Any, trigger: bool = False, switch: bool = False) -> None:
        """One control period; ``trigger`` toggles the gripper, ``switch`` the stick's mode."""
        u = check_command(u)
        if trigger:
            self.closed = not self.closed
            self.events.append((self.sim.time, "open" if self.closed else "closed",
                                self.state_name))
        if switch:
            self.mode = "rotation" if self.mode == "translation" else "translation"
            self.switches += 1
        dt = self.sim.control_dt
        if self.mode == "translation":
            self.target = self.target + self.v_max * dt * u
            if self.leash_m is not None:
                tcp = self.sim.tcp_pose()[0]
                away = self.target - tcp
                dist = float(np.linalg.norm(away))
                if dist > self.leash_m:
                    self.target = tcp + away * (self.leash_m / dist)
        else:
            turn = Rotation.from_rotvec(self.angular_speed * dt * u)
            q = turn * Rotation.from_quat(wxyz_to_xyzw(self.target_quat))
            self.target_quat = xyzw_to_wxyz(q.as_quat())
        self.sim.step(self.target, self.target_quat, self.closed)
