"""Recording a demonstration on the page: free teleoperation (no constraint), its stick mode and
phases, its length limit, and saving it to a browser demonstration file (docs/design.md §8)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sct_sim.demos import DemoSet
from sct_sim.errors import InvalidInputError
from sct_sim.sct import DirectTeleop, xyzw_to_wxyz
from sct_sim.sct.anchors import anchor_site
from sct_sim.sct.skills import Skill
from sct_sim.sct.tilt import TiltState
from sct_sim.sim.recording import APPROACH, LIFT, DemoRecorder
from sct_sim.trials.runner import DRINK_LEASH_M
from sct_sim.ui.files import write_demo
from sct_sim.ui.roles import pilot_only
from sct_sim.ui.session import Session


def skill_sites(skill: Skill) -> tuple[str, ...]:
    """The scene sites a skill's states are placed at (recorded with every sample)."""
    sites: list[str] = []
    for spec in skill.states:
        site = spec.site if isinstance(spec, TiltState) else anchor_site(spec.anchor)
        if site is not None and site not in sites:
            sites.append(site)
    return tuple(sites)


class RecordingControls(Session):
    """The session's recording controls (the Record, Mode, Next phase and Stop & save
    buttons) and the recording's part of a tick."""

    @pilot_only
    def switch_mode(self, client: int) -> bool:
        """The mode button of free teleoperation (recording): the next tick switches the stick
        between translating and rotating the gripper (:class:`~sct_sim.sct.DirectTeleop`)."""
        return self._switch_mode_locked()

    def _switch_mode_locked(self) -> bool:
        """:meth:`switch_mode` without the pilot check (caller holds the lock)."""
        if self._direct is None:
            self.notice = "the mode button works while recording (free teleoperation)"
            return False
        self._switch = True
        return True

    @pilot_only
    def next_phase(self, client: int) -> bool:
        """While recording: label the samples from now on with the skill's next phase (the
        gripper's first close ends the approach; this advances the phases after it)."""
        return self._next_phase_locked()

    def _next_phase_locked(self) -> bool:
        """:meth:`next_phase` without the pilot check (caller holds the lock)."""
        names = self._skill.state_names
        if self._recorder is None:
            self.notice = "Next phase works while recording a demonstration"
            return False
        if self._phase == APPROACH:
            self.notice = (f"the {names[0]} ends with the grasp: close the gripper "
                           "(Grasp / next) first")
            return False
        if self._phase >= len(names) - 1:
            self.notice = f"{names[-1]} is the last phase: Stop & save demo ends it"
            return False
        self._phase += 1
        self.notice = f"recording the {names[self._phase]} phase"
        return True

    @pilot_only
    def start_recording(self, client: int) -> bool:
        """Reset the arm and record free teleoperation (no constraint) as a demonstration.

        The TCP starts with the orientation the SCT's approach ends with; the mode button
        (:meth:`switch_mode`) turns the stick to rotating it and back; the trigger toggles
        the gripper. The phase label follows the scenario's skill: its first state until the
        first close, its second after, and :meth:`next_phase` moves on through the rest. A
        drink's target is leashed to the TCP, as in the drink trials' baseline, and the
        samples record where the skill's sites (the mouth) are.
        """
        if self._busy("recording", "playback", "correction"):
            return False
        self.sim.reset(seed=self.seed)
        learned = self.sct.learned_states
        if not learned:
            self.notice = "this SCT has no learned state to take the grasp orientation from"
            return False
        grasp = xyzw_to_wxyz(learned[0].orientations[-1])  # where the approach ends
        leash = DRINK_LEASH_M if self.task == "drink" else None
        self._direct = DirectTeleop(self.sim, grasp, v_max=self.sct.v_max, leash_m=leash)
        self._recorder = DemoRecorder(self.sim, site_names=skill_sites(self._skill))
        self._new_attempt()  # judged as the SCT's attempts are: the status says if it worked
        self._phase = APPROACH
        self._release_stick()
        self._trigger = self._switch = False
        more = ", Next phase moves on" if len(self._skill.states) > 2 else ""
        self.notice = f"recording: drive freely, grasp toggles the gripper{more}"
        return True

    def _record_tick(self, u: Any) -> None:
        """Record the sample of the tick just run (caller holds the lock, recording)."""
        d, recorder = self._direct, self._recorder
        assert d is not None and recorder is not None
        if d.closed and self._phase == APPROACH:
            self._phase = LIFT  # the first gripper close ends the approach
        limit = self.max_record_s - 1e-9  # (a float multiple of control_dt)
        if len(recorder) * self.sim.control_dt >= limit:
            return  # at the limit: what was taken is kept for Stop & save demo
        recorder.record(d.target, d.target_quat, float(d.closed), u, self._phase)
        if len(recorder) * self.sim.control_dt >= limit:  # said once, on reaching it
            self.notice = (f"recording stopped at its {self.max_record_s:g} s limit: "
                           "Stop & save demo keeps it")

    def _drop_recording(self) -> str:
        """Drop a recording in progress (caller holds the lock); the notice's tail saying so."""
        if self._recorder is None:
            return ""
        self._recorder, self._direct = None, None
        return "; the recording was dropped"

    def stop_recording(self, client: int, path: str | Path) -> bool:
        """Stop recording (if recording) and save the demonstration to a ``.npz`` file.

        An existing browser demonstration file of the same scene gets the demo appended; any
        other existing file is left untouched and reported. A demo that could not be saved is
        kept, so calling this again with another path retries.
        """
        unsaved = self._take_demo(client)
        if not isinstance(unsaved, DemoSet):  # not the pilot, or nothing to save
            return False
        ok, notice = write_demo(unsaved, path)  # outside the lock: a slow disk
        with self.lock:
            if not ok and self._unsaved is None:
                self._unsaved = unsaved
                notice += "; the demonstration is kept: give another path and save again"
            self.notice = notice
        return ok

    @pilot_only
    def _take_demo(self, client: int) -> DemoSet | None:
        """End a recording and take out the demonstration to save (None: nothing to save)."""
        if self._recorder is not None:
            recorder, self._recorder, self._direct = self._recorder, None, None
            try:
                self._unsaved = DemoSet(
                    demos=[recorder.finish()], scene=self.scenario, source="browser",
                    state_names=self._skill.state_names, site_names=recorder.site_names)
            except InvalidInputError as exc:
                self.notice = f"nothing recorded: {exc}"
                self._reset_locked()
                return None
            self._reset_locked()
        if self._unsaved is None:
            self.notice = "no recorded demonstration to save"
            return None
        # Taken out while the file is written (outside the lock), so a second click cannot
        # append it twice; put back for a retry if the write fails.
        unsaved, self._unsaved = self._unsaved, None
        return unsaved
