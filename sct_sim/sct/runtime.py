"""The SCT runtime: one control tick from a joystick command to the simulated arm
(docs/design.md §4.2).

Tick order: validate u (reject NaN/inf, clip to [−1, 1]) → target += v_max·u·dt → project the
target into the active state's cylinder → orientation from the closest directrix point → the
controller (mink IK → joint position targets → physics) → transitions. The target integrates
from the previous *projected* target, not from the measured TCP, so it never leaves the
constraint, and u = 0 holds it exactly still.

No motion without a command. A state is entered where the arm is: the target starts at the
measured TCP (or where the previous state ended), never at the TCP projected into the tube.
If the tube does not contain it (an SCT used away from where it was learned, a correction that
bent the path away from the arm), the runtime is in its *entry stage* (the paper's §VI hybrid
states: a hand-coded stage before the learned constraint): the target moves only as the user
pushes, and each push also draws it toward the directrix, at no more than the commanded speed,
until the tube contains it. It is drawn to where the user is along the state: the directrix's
start at a state's entry (so the paper's object-only SCT, moved with the cup, still leads into
the table top at ``cup-center``, §V-B), the progress the target had before a bend after one.
The orientation eases likewise from the arm's to the constraint's over the first
:data:`ORIENTATION_BLEND_M` the target travels.

The runtime drives anything with the :class:`sct_sim.sim.Simulation` interface it needs
(:class:`~sct_sim.sct.interfaces.SimulationView`); it does not import the simulator, so it
can be tested and reused on its own. The baseline without an SCT, and the check of a command
both take, are :mod:`sct_sim.sct.teleop`.

Hand-coded states (:class:`~sct_sim.sct.tilt.TiltState`) have no learned constraint: there
:attr:`Runtime.constraint` is None and the state's own motion
(:class:`~sct_sim.sct.tilt.TiltMotion`) turns the command into the target.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sct_sim.constraints import Constraint
from sct_sim.errors import InvalidInputError
from sct_sim.sct.anchors import parse_anchor
from sct_sim.sct.correction import CorrectionSession, CorrectionSettings, deformation_pct
from sct_sim.sct.interfaces import SimulationView
from sct_sim.sct.quaternions import xyzw_to_wxyz
from sct_sim.sct.teleop import check_command
from sct_sim.sct.template import SctState, SharedControlTemplate
from sct_sim.sct.tilt import TiltMotion, TiltState


def _norm(v: np.ndarray) -> float:
    """Euclidean length of a vector: ``np.linalg.norm``'s value (the same dot product and
    square root), without its per-call dispatch."""
    return math.sqrt(v.dot(v))


#: The target has reached the end of its constraint within this arc length of the last
#: section, m: three control ticks at the default 0.1 m/s, less than a person can see.
END_REACHED_M = 0.003
#: Travel of the target over which its orientation eases from the arm's at a state's entry to
#: the constraint's, m: the jittered rest pose and the demonstrations' start differ by a few
#: degrees, which must not turn the gripper before the user moves.
ORIENTATION_BLEND_M = 0.05


def _slerp(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions (any order, same for both)."""
    dot = float(a @ b)
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 0.9995:
        q = a + w * (b - a)
        return q / _norm(q)
    theta = np.arccos(dot)
    return (np.sin((1.0 - w) * theta) * a + np.sin(w * theta) * b) / np.sin(theta)


class Runtime:
    """Runs an SCT on a simulation.

    Args:
        sim: A reset simulation (see module docstring for the interface used).
        sct: The template to execute.
        close_time: Seconds after the grasp trigger during which the arm holds still while the
            gripper closes (motion commands are ignored then).
        correction: Settings of correction mode.

    Attributes:
        sct: The template.
        state_index: Index of the active state in ``sct.states``.
        target: The current projected TCP target (3,), world frame.
        target_quat: The current TCP target orientation (w, x, y, z).
        constraint: The active state's cylinder in the world frame; None in a hand-coded state.
        frame_origin: Origin of the active state's frame in the world: the object's (or for a
            ``"site:<name>"`` anchor the site's) position when the state was entered, for an
            ``"entry"``-anchored state the point that puts the directrix start at the target
            the previous state ended with; in a hand-coded state the entry target.
        done: True once the last state's transition condition held.
        entering: True while the target is outside the active constraint (the entry stage,
            see the module docstring).
        events: Transitions so far as (sim time, from state, to state or "done").
        correction: The open correction session, or None outside correction mode.

    The record of every committed correction (state, modulation time, time in the mode,
    commands, strokes, actions, deformation % after it) is kept by the state beside the
    correction itself (:attr:`SctState.correction_records`), so undo drops both together.
    """

    def __init__(
        self,
        sim: SimulationView,
        sct: SharedControlTemplate,
        close_time: float = 0.4,
        correction: CorrectionSettings | None = None,
    ) -> None:
        self.sim = sim
        self.sct = sct
        self.close_time = float(close_time)
        self.correction_settings = correction or CorrectionSettings()
        self.correction: CorrectionSession | None = None
        self.reset()

    # ------------------------------------------------------------------ state machine
    @property
    def state(self) -> SctState | TiltState:
        """The active state."""
        return self.sct.states[self.state_index]

    @property
    def learned(self) -> SctState | None:
        """The active state if it has a learned constraint, else None."""
        state = self.state
        return state if isinstance(state, SctState) else None

    def reset(self) -> None:
        """Start from the first state at the simulation's current pose (call after sim.reset)."""
        self.state_index = 0
        self.done = False
        self.correction = None
        self.events: list[tuple[float, str, str]] = []
        self._held_since: float | None = None
        pos, quat = self.sim.tcp_pose()
        self._enter_state(0, pos, quat)

    def _enter_state(self, index: int, start: np.ndarray, start_quat: np.ndarray) -> None:
        previous = self.sct.states[self.state_index].gripper if index > 0 else "open"
        self.state_index = index
        self._entered_at = self.sim.time
        self._settle = self.state.gripper != previous  # hold still while the gripper moves
        self._held_since = None
        start = np.asarray(start, dtype=float)
        self.target = start
        self._start_quat = np.asarray(start_quat, dtype=float)
        self._travelled = 0.0
        state = self.state
        if isinstance(state, TiltState):
            self.constraint: Constraint | None = None
            self.frame_origin = start.copy()
            self.entering = False
            self._tilt: TiltMotion | None = TiltMotion(state, self.sim, start, self._start_quat)
            self.target_quat = self._start_quat.copy()
            return
        self._tilt = None
        self.frame_origin = parse_anchor(state.anchor).enter(self.sim, start, state)
        self.reload(progress=0.0)

    def reload(self, progress: float | None = None) -> None:
        """Re-place the active state's (possibly rebuilt) constraint at the object frame.

        The target stays where it is: if the new constraint does not contain it, the entry
        stage begins (nothing moves until the user pushes), leading to the directrix at
        ``progress`` (default: the target's progress along the constraint before the reload).
        Does nothing in a hand-coded state.
        """
        state = self.learned
        if state is None:
            return
        if progress is None:
            progress = self.progress
        constraint = state.constraint_in_world(self.frame_origin)
        self.constraint = constraint
        centers = constraint.centers
        # Between two sections, not on one: a section at the start lies on the end plane.
        i = min(int(round(progress * (len(centers) - 1))), len(centers) - 2)
        self._way_in = 0.5 * (centers[i] + centers[i + 1])
        self.entering = not bool(constraint.contains(self.target))
        self.target_quat = self._orientation(self.target)

    def _orientation(self, p: np.ndarray) -> np.ndarray:
        assert self.constraint is not None and isinstance(self.state, SctState)
        learned = xyzw_to_wxyz(self.constraint.orientation(p, self.state.orientations))
        w = min(1.0, self._travelled / ORIENTATION_BLEND_M)
        return learned if w >= 1.0 else _slerp(self._start_quat, learned, w)

    def _move(self, step: np.ndarray) -> None:
        """Move the target by the user's ``step``: inside the tube, project the moved target
        into it; in the entry stage, also draw it toward the tube (module docstring)."""
        assert self.constraint is not None
        before = self.target
        if not self.entering:
            self.target = self.constraint.project(before + step)
        else:
            moved = _norm(step)
            if moved == 0.0:
                return
            free = before + step
            way_in = self._way_in - free
            gap = _norm(way_in)
            delta = step if gap == 0.0 else step + way_in * (min(gap, moved) / gap)
            norm = _norm(delta)
            if norm > moved:  # never faster than the user commands
                delta *= moved / norm
            self.target = before + delta
            self.entering = not bool(self.constraint.contains(self.target))
        self._travelled += _norm(self.target - before)
        self.target_quat = self._orientation(self.target)

    def _gripper_closed(self) -> bool:
        return self.state.gripper == "closed"

    @property
    def progress(self) -> float:
        """Where the target is along the active directrix: s ∈ [0, 1] (1 at its end); in a
        tilt, the angle as a fraction of the largest."""
        if self._tilt is not None:
            return self._tilt.progress
        assert self.constraint is not None
        return float(self.constraint.closest(self.target)[0])

    @property
    def tilt_deg(self) -> float | None:
        """The commanded tilt in a tilt state, degrees; None in other states."""
        return None if self._tilt is None else self._tilt.angle_deg

    @property
    def holding(self) -> bool:
        """False in a tilt state whose last command was ignored because nothing is held."""
        return self._tilt is None or self._tilt.held

    @property
    def at_end(self) -> bool:
        """True once the target is at the end of the active constraint (within
        :data:`END_REACHED_M`): the end plane stops it, so pushing on along the path moves
        nothing. At the end of the approach this is the grasp pose. Never in a hand-coded
        state."""
        if self.constraint is None:
            return False
        remaining = (1.0 - self.progress) * self.constraint.length
        return remaining <= END_REACHED_M

    @property
    def travel_direction(self) -> np.ndarray | None:
        """Unit direction of the directrix at the target, toward its end: the way the
        constraint lets the user move on from where they are. In the entry stage, the way
        into the constraint. None in a hand-coded state."""
        if self.constraint is None:
            return None
        if self.entering:
            way_in = self._way_in - self.target
            norm = _norm(way_in)
            if norm > 0.0:
                return way_in / norm
        _, index, _ = self.constraint.closest(self.target)
        return self.constraint.tangents[index].copy()

    @property
    def mode(self) -> str:
        """``"correction"``, ``"done"`` or ``"teleop"``."""
        if self.correction is not None:
            return "correction"
        return "done" if self.done else "teleop"

    # ------------------------------------------------------------------ correction mode
    def enter_correction(self) -> None:
        """Pause shared control and start bending the active state's constraint.

        ŝ starts where the target is along the directrix. Does nothing if already correcting.

        Raises:
            InvalidInputError: The active state is hand-coded: it has no learned constraint
                to bend (nothing changes).
        """
        if self.correction is not None:
            return
        state = self.learned
        if state is None or self.constraint is None:
            raise InvalidInputError(
                f"state {self.state.name!r} is hand-coded: it has no learned constraint to "
                "correct"
            )
        s_hat = float(self.constraint.closest(self.target)[0])
        self.correction = CorrectionSession(state, s_hat, self.correction_settings)

    def leave_correction(self, commit: bool = True) -> dict[str, Any] | None:
        """End correction mode; with ``commit`` the actions become part of the state.

        The SCT state is rebuilt and the constraint reloaded, so the target is re-projected
        into the new cylinder. ``commit=False`` discards the session (e.g. the browser that
        was correcting disconnected): the SCT stays exactly as before it.

        Returns:
            The log record of a committed correction, None otherwise.
        """
        session, self.correction = self.correction, None
        if session is None or not commit or not session.actions:
            return None
        actions = session.actions
        state = session.state
        record = {
            "state": self.state.name,
            "modulation_time_s": session.modulation_time,
            "mode_time_s": session.duration,
            "n_commands": session.n_commands,
            "n_strokes": session.n_strokes,
            "n_refused": session.n_refused,
            "n_actions": len(actions),
        }
        state.commit(actions, record)
        record["deformation_pct"] = deformation_pct(state)
        self.reload()
        return record

    def undo_correction(self) -> bool:
        """Undo: in correction mode, discard the open session's bend (the mode stays on);
        otherwise remove the active state's last committed correction.

        Returns:
            False if there was nothing to undo.
        """
        if self.correction is not None:
            session = self.correction
            if not session.actions:
                return False
            self.correction = CorrectionSession(
                session.state, session.s_hat, self.correction_settings
            )
            return True
        state = self.learned
        if state is None or not state.undo():
            return False
        self.reload()
        return True

    @property
    def last_correction(self) -> dict[str, Any] | None:
        """The record of the active state's last committed correction, None if none."""
        state = self.learned
        records = state.correction_records if state is not None else []
        return records[-1] if records else None

    @property
    def preview_constraint(self) -> Constraint | None:
        """The live (possibly bent) constraint in the world frame (None in a hand-coded
        state)."""
        if self.correction is None:
            return self.constraint
        return self.correction.preview.transformed(np.eye(3), self.frame_origin)

    @property
    def has_constraint(self) -> bool:
        """:attr:`preview_constraint` is not None; said without building the bent tube in the
        world frame (the page asks at every status refresh)."""
        return self.correction is not None or self.constraint is not None

    @property
    def correction_point(self) -> np.ndarray | None:
        """World position of μ(ŝ) while correcting (the red sphere), else None."""
        if self.correction is None:
            return None
        return self.correction.point() + self.frame_origin

    @property
    def deformation_pct(self) -> float:
        """Deformation of the active state's (preview) constraint, percent (0 in a hand-coded
        state)."""
        if self.correction is None:
            state = self.learned
            return 0.0 if state is None else deformation_pct(state)
        return 100.0 * (self.correction.length / self.correction.state.original_length - 1.0)

    # ------------------------------------------------------------------ the tick
    def tick(self, u: Any, trigger: bool = False) -> None:
        """One control period.

        Args:
            u: Joystick command, three numbers in [−1, 1] (larger values are clipped).
            trigger: The user's grasp / next-state button (ignored in correction mode).

        Raises:
            InvalidInputError: A malformed or non-finite command; nothing moves then.
        """
        u = check_command(u)
        dt = self.sim.control_dt
        if self.correction is not None:  # the arm holds still while the user bends the model
            self.correction.tick(u, dt)
            self.sim.step(self.target, self.target_quat, self._gripper_closed())
            return
        settling = self._settle and self.sim.time - self._entered_at < self.close_time
        if self.done or settling:
            pass
        elif self._tilt is not None:
            self.target, self.target_quat = self._tilt.move(u, dt)
        else:
            state = self.learned
            assert state is not None  # not a hand-coded state: it has a learned constraint
            self._move(state.input_mapping.step(u, self.sct.v_max, dt))
        self.sim.step(self.target, self.target_quat, self._gripper_closed())
        self._check_transition(trigger)

    def _check_transition(self, trigger: bool) -> None:
        if self.done:
            return
        fired, self._held_since = self.state.transition.check(
            self.sim, trigger, self._held_since
        )
        if not fired:
            return
        last = self.state_index == len(self.sct.states) - 1
        self.events.append((self.sim.time, self.state.name, "done" if last else
                            self.sct.states[self.state_index + 1].name))
        if last:
            self.done = True
        else:
            self._enter_state(self.state_index + 1, self.target, self.target_quat)
