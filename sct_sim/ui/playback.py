"""Playing a demonstration file back on the page: the sim paused, the recorded states shown one
by one, then the sim resumed where it was (docs/design.md §8)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sct_sim.demos import DemoSet
from sct_sim.sim import SCENARIOS
from sct_sim.ui.files import PATH_ERRORS, reason, user_path
from sct_sim.ui.roles import pilot_only
from sct_sim.ui.session import Session


class PlaybackControls(Session):
    """The session's playback controls (Play back file, the timeline, Play, Stop playback)
    and the playback's part of a tick."""

    def load_playback(self, client: int, path: str | Path, index: int = 0) -> bool:
        """Pause the sim and show demonstration ``index`` (from 0; the page says demo
        ``index + 1``, as the saves number them) of a file at its first sample.

        A file recorded on another known scenario loads that scenario first.
        """
        if not self._may_play_back(client):
            return False
        why = ""
        try:  # read outside the lock: a slow disk must not stall the sim thread
            path = user_path(path)
            demos: DemoSet | None = DemoSet.load(path)
        except PATH_ERRORS as exc:
            demos, why = None, reason(exc)
        # The session may have changed meanwhile: _show_demo checks again.
        return bool(self._show_demo(client, path, demos, why, index))

    @pilot_only
    def _may_play_back(self, client: int) -> bool:
        return not self._busy("recording", "correction")

    @pilot_only
    def _show_demo(self, client: int, path: str | Path, demos: DemoSet | None, why: str,
                   index: int) -> bool:
        if self._busy("recording", "correction"):
            return False
        if demos is None:
            self.notice = f"could not load the demonstrations: {why}"
            return False
        count = len(demos.demos)
        if not 0 <= index < count:  # the page numbers demos from 1, as the saves do
            self.notice = (f"{path} has {count} demo{'s' if count != 1 else ''}; there is no "
                           f"demo {index + 1}")
            return False
        if demos.scene not in SCENARIOS:
            self.notice = f"{path} was recorded on an unknown scene {demos.scene!r}"
            return False
        if self._playback is not None:
            self.stop_playback(client)
        with_sct: str | None = ""
        if demos.scene != self.scenario:
            with_sct = self._sct_for(demos.scene)
            if with_sct is None:
                return False
            self._load(demos.scene)
        demo = demos.demos[index]
        if demo.mj_state.shape[1] != self.sim.state_size:
            self.notice = f"{path}: states do not fit the scenario {self.scenario}"
            return False
        self._resume_state = self.sim.state()
        self._playback, self._playback_names = demo, demos.state_names
        self._trigger = False
        self.seek(client, 0)
        self._bump_geometry()  # the page draws the demo's path instead of the constraint
        self.notice = (f"playback of demo {index + 1} of {count} from {path}: {len(demo)} "
                       "samples" + (f"; {demos.scene} runs{with_sct}" if with_sct else ""))
        return True

    @pilot_only
    def seek(self, client: int, index: int) -> bool:
        """Show sample ``index`` (clipped) of the demonstration being played back."""
        if self._playback is None:
            return False
        k = int(np.clip(int(index), 0, len(self._playback) - 1))
        self.sim.set_state(self._playback.mj_state[k])
        self._playback_index = k
        self._playing = False
        return True

    @pilot_only
    def play(self, client: int, on: bool = True) -> bool:
        """Run the playback forward in real time from the current sample (or pause it)."""
        if self._playback is None:
            return False
        self._playing = bool(on) and self._playback_index < len(self._playback) - 1
        return True

    @pilot_only
    def stop_playback(self, client: int) -> bool:
        """Leave playback: the sim resumes exactly where it was paused."""
        if self._playback is None:
            return False
        assert self._resume_state is not None
        self.sim.set_state(self._resume_state)
        self._playback, self._resume_state, self._playing = None, None, False
        self._trigger = False
        self._bump_geometry()
        self.notice = "playback stopped"
        return True

    def display_demo_path(self) -> np.ndarray | None:
        """The TCP path (world frame, (T, 3)) of the demonstration being played back, which
        the page draws instead of the SCT's constraint; None when none is."""
        with self.lock:
            return None if self._playback is None else self._playback.tcp_pos.copy()

    def _playback_tick(self) -> None:
        """One control period of playback (caller holds the lock): while playing, the next
        recorded sample, so playback runs in real time."""
        assert self._playback is not None
        if self._playing:
            k = min(self._playback_index + 1, len(self._playback) - 1)
            self.sim.set_state(self._playback.mj_state[k])
            self._playback_index = k
            self._playing = k < len(self._playback) - 1
