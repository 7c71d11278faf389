"""What the page shows of the session (docs/design.md §8): a consistent :class:`Snapshot`, the
hint of what to do next, the way along the constraint (the page's arrow) and the constraint to
draw."""

from __future__ import annotations

import numpy as np

from sct_sim.constraints import Constraint
from sct_sim.devices import STALE_AFTER_S
from sct_sim.sct.tilt import TiltState
from sct_sim.sct.transitions import UserTrigger
from sct_sim.ui.session import Session
from sct_sim.ui.snapshot import Snapshot
from sct_sim.ui.status import (
    MODE_HINTS,
    STATE_HINTS,
    arrow_hint,
    input_words,
    recording_hint,
    tilt_hint,
)


class SessionView(Session):
    """The session as the page draws it (caller-facing methods take the lock)."""

    def snapshot(self) -> Snapshot:
        """A consistent copy of everything the page shows."""
        with self.lock:
            rt, d = self.runtime, self.sim.data
            corr = rt.correction
            if corr is not None:
                modulation: float | None = corr.modulation_time
            else:
                last = rt.last_correction
                modulation = last.get("modulation_time_s") if last else None
            driver = self._direct or rt
            notice, notice_at = self._shown_notice()
            return Snapshot(
                mode=self.mode,
                scenario=self.scenario,
                state=self._state_name(),
                s_hat=None if corr is None else corr.s_hat,
                deformation_pct=float(rt.deformation_pct),
                modulation_time_s=modulation,
                sim_time=self.sim.time,
                tcp_pos=self.sim.tcp_pose()[0],
                target=np.array(driver.target, dtype=float),
                target_quat=np.array(driver.target_quat, dtype=float),
                correction_point=rt.correction_point,
                body_xpos=d.xpos.copy(),
                body_xmat=d.xmat.copy(),
                notice=notice,
                notice_at=notice_at,
                pilot=self.pilot,
                geometry_version=self.geometry_version,
                scene_version=self.scene_version,
                playback_index=self._playback_index,
                playback_length=0 if self._playback is None else len(self._playback),
                playing=self._playing,
                recorded_samples=0 if self._recorder is None else len(self._recorder),
                outcome=self.result(),
                hint=self._hint(),
                travel_direction=self._travel_direction(),
                names=dict(self.names),
                tilt_deg=None if self._direct else rt.tilt_deg,
                has_constraint=rt.has_constraint,
                stick_mode=self._direct.mode if self._direct else None,
                recording_phase=None if self._recorder is None else
                self._skill.state_names[self._phase],
                input_line=self._input_line(),
                calibrating=self._calibration is not None,
            )

    def _input_line(self) -> str:
        """Which input steers, for the status (caller holds the lock)."""
        device = self.device
        if device is None:
            return input_words(None, "live", None if self.profile is None else
                               self.profile.name, True, STALE_AFTER_S)
        return input_words(device.device.name, device.status, device.profile.name,
                           self.pilot is not None, STALE_AFTER_S)

    def _state_name(self) -> str:
        """The state (or phase) the status names: the demonstration's own phase while one is
        played back, the phase being recorded, else the SCT's state."""
        if self._playback is not None:
            return self._playback_names[int(self._playback.phase[self._playback_index])]
        if self._direct is not None:
            return self._direct.state_name
        return self.runtime.state.name

    def _shared_control(self) -> bool:
        """True while the SCT drives the arm (not correcting, recording, playing or done)."""
        # A target that is not finite (never made by a tick, but a snapshot must not raise
        # on one) has no place along the constraint.
        finite = bool(np.all(np.isfinite(self.runtime.target)))
        return self.mode == "teleop" and self._direct is None and finite

    def _hint(self) -> str | None:
        """What to do next, in every mode and state (caller holds the lock)."""
        rt = self.runtime
        if self._recorder is not None:
            return recording_hint(self._skill.state_names, self._phase)
        if self.mode in MODE_HINTS:
            return MODE_HINTS[self.mode]
        if not self._shared_control():
            return None
        state = rt.state
        if isinstance(state, TiltState):  # hand-coded: no constraint, no arrow
            return tilt_hint(state) if rt.holding else "nothing held to tilt"
        if rt.entering:
            return "the arm is outside the constraint: push along the arrow to join it"
        following = rt.sct.states[rt.state_index + 1 :]
        grasps = bool(following) and state.gripper == "open" and following[0].gripper == "closed"
        if rt.at_end:
            if not isinstance(state.transition, UserTrigger):
                return f"at the end of the {state.name}: hold still, it goes on by itself"
            if grasps:
                return "at the grasp pose: press Grasp"
            return f"at the end of the {state.name} constraint: press Grasp / next"
        return STATE_HINTS.get((rt.sct.name, state.name)) or arrow_hint(state.name, grasps)

    def _travel_direction(self) -> np.ndarray | None:
        """The way along the constraint from the target (the page's arrow), if it goes on."""
        if not self._shared_control() or self.runtime.at_end:
            return None
        return self.runtime.travel_direction

    def display_constraint(self) -> tuple[int, Constraint | None]:
        """The constraint to draw (the live bent one while correcting; None in a hand-coded
        state) and its version."""
        with self.lock:
            return self.geometry_version, self.runtime.preview_constraint
