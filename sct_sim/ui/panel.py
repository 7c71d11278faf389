"""One browser's panel on the teleop page: its role line, status and controls
(docs/design.md §8).

Every browser gets its own panel, built with viser's per-client GUI: its status, its buttons
and its own text fields, so what a watcher types never changes what the pilot's buttons do, and
a watcher's buttons are disabled. The status sits above the tabs, so it stays in view whichever
tab is open. viser calls ``on_update`` callbacks also when the page itself sets a value (with
``client_id=None``); the panel drops those, so only a browser's input reaches the app.
"""

from __future__ import annotations

import html
import json
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import viser

from sct_sim.sim import SCENARIOS
from sct_sim.ui.calibration import PROFILE_SAVE_PATH
from sct_sim.ui.files import DEMO_PATH, LEARNED_SCT_PATH, SCT_SAVE_PATH
from sct_sim.ui.snapshot import Snapshot
from sct_sim.ui.status import role_markdown, status_markdown

if TYPE_CHECKING:
    from sct_sim.ui.page import TeleopPage

#: How to get from browser demonstrations to an SCT of one's own (README, *Record in the
#: browser*).
RECIPE = (
    "**Teach an SCT**: record at least 2 demos (Drive: *Record demo*, drive, *Grasp / next*, "
    f"lift, *Stop & save demo*), then in a shell `sct-sim learn {DEMO_PATH} --out "
    f"{LEARNED_SCT_PATH}` and `sct-sim teleop --sct {LEARNED_SCT_PATH}`."
)
#: The calibration button's two labels (sct_sim/ui/calibration.py).
CALIBRATE_LABEL = "Calibrate stick"
FINISH_CALIBRATION_LABEL = "Finish calibration"
#: The button (and hotkey command) that grasps or goes on to the next state.
GRASP_LABEL = "Grasp / next"
#: (label, axis, sign, hotkey) of the hold buttons and hotkeys; +x is forward, +y left.
AXES = (
    ("+x forward", 0, +1.0, "I"),
    ("-x back", 0, -1.0, "K"),
    ("+y left", 1, +1.0, "J"),
    ("-y right", 1, -1.0, "L"),
    ("+z up", 2, +1.0, "U"),
    ("-z down", 2, -1.0, "O"),
)


def hold_buttons_json() -> str:
    """The hold buttons for the page script: ``{label: [axis, sign]}`` (it finds them in the
    panel by their label and sends their real press and release)."""
    return json.dumps({label: [axis, sign] for label, axis, sign, _key in AXES})


class BrowserPanel:
    """One browser's panel: role line, status, and the controls in two tabs.

    The text fields, the demo index and the dropdown belong to this browser, and only its own
    events act; watchers' controls are disabled (:meth:`show`).

    Attributes:
        client: The browser's client id.
        sct_path, demo_path, demo_number, scenario, timeline, playing: This browser's fields
            (demos are numbered from 1, as the saves number them).
        connected_at: When it connected (the session's clock).
        status, role, grasp, correct: Handles the redraw thread updates.
        pairing: The hidden element with this browser's input pairing code and the hold
            buttons' labels (the page script reads them, :mod:`sct_sim.ui.input_channel`).
    """

    demo_path: Any  # (made on the Files tab, read by the Drive tab's Stop & save demo)

    def __init__(self, client: viser.ClientHandle, page: TeleopPage) -> None:
        self.client = client.client_id
        self._page = page
        app, gui = page.app, client.gui
        # A notice said before this browser came is not news to it (show).
        self.connected_at = app.clock()
        self._shown: dict[str, Any] = {}
        # Built with their text, so the panel does not reflow when the first redraw fills it.
        first = app.snapshot()
        self.role = gui.add_markdown(role_markdown(self.client, first))
        self.status = gui.add_markdown(status_markdown(self._news(first)))
        # The page script's pairing code for this browser and the hold buttons it watches
        # (by label: sct_sim/ui/input_channel.py).
        self.pairing = gui.add_html(
            f'<span data-sct-pair="{app.inputs.code_for(self.client)}" '
            f'data-sct-holds="{html.escape(hold_buttons_json(), quote=True)}" hidden></span>')
        self.controls: list[Any] = []  # enabled only for the pilot
        tabs = gui.add_tab_group()
        with tabs.add_tab("Drive"):
            for label, axis, sign, _key in AXES:
                self._control(page.bind_axis(gui.add_button(label), axis, sign))
            # Not in `controls`: enabled for the pilot only where grasping is possible (show).
            self.grasp = self._button(
                gui, GRASP_LABEL, app.trigger, control=False, color="green"
            )
            # Recording is driven with the buttons above: its controls are on this tab too.
            self._button(gui, "Record demo", app.start_recording)
            # Free teleoperation's (recording's) own buttons, enabled only then (show).
            self.stick_mode = self._button(
                gui, "Mode: translation", app.switch_mode, control=False, disabled=True
            )
            self.next_phase = self._button(
                gui, "Next phase", app.next_phase, control=False, disabled=True
            )
            self._button(
                gui, "Stop & save demo", lambda c: app.stop_recording(c, self.demo_path.value)
            )
            gui.add_divider()
            self.correct = self._button(
                gui, "Enter correction mode", app.toggle_correction, color="red"
            )
            self._button(gui, "Undo correction", app.undo)
            self._button(gui, "Reset", app.reset)
            self.scenario = self._control(
                gui.add_dropdown("Scenario", tuple(SCENARIOS), initial_value=app.scenario)
            )
            self._from_browser(self.scenario, lambda v: app.set_scenario(self.client, v))
            self._button(gui, "Hand over control", app.hand_over)
        with tabs.add_tab("Files"):
            self.sct_path = gui.add_text("SCT path", SCT_SAVE_PATH)
            self._button(gui, "Save SCT", lambda c: app.save(c, self.sct_path.value))
            gui.add_divider()
            self.demo_path = gui.add_text("Demo file", DEMO_PATH)
            gui.add_markdown(RECIPE)
            self.demo_number = gui.add_number("Demo", 1, min=1, step=1)
            self._button(
                gui, "Play back file",
                lambda c: app.load_playback(c, self.demo_path.value,
                                            int(self.demo_number.value) - 1),
            )
            self.timeline: Any = gui.add_slider("Timeline", 0, 1, 1, 0, disabled=True)
            self._from_browser(self.timeline, lambda v: app.seek(self.client, int(v)))
            self.playing = self._control(gui.add_checkbox("Play", False))
            self._from_browser(self.playing, lambda v: app.play(self.client, bool(v)))
            self._button(gui, "Stop playback", app.stop_playback)
            gui.add_divider()
            # The gamepad's (or --device's) calibration: one button starts and finishes it.
            self.profile_path = gui.add_text("Profile file", PROFILE_SAVE_PATH)
            self.calibrate = self._button(gui, CALIBRATE_LABEL, lambda c: (
                app.finish_calibration(c, self.profile_path.value) if app.calibrating
                else app.start_calibration(c)))

    def _news(self, s: Snapshot) -> Snapshot:
        """The snapshot as this browser shows it: without a notice said before it came."""
        return replace(s, notice="") if s.notice and s.notice_at < self.connected_at else s

    def _control(self, handle: Any) -> Any:
        self.controls.append(handle)
        return handle

    def _button(
        self, gui: Any, label: str, action: Any, control: bool = True, **kwargs: Any
    ) -> Any:
        button = gui.add_button(label, **kwargs)
        if control:
            self._control(button)
        button.on_click(lambda event: action(event.client_id))
        return button

    def _from_browser(self, handle: Any, act: Any) -> None:
        """Act on the value only when this browser changed it, not when the page set it."""

        def on_update(event: Any) -> None:
            if event.client_id is None:  # the page set it (following the app): not an input
                self._page.programmatic_updates += 1
                return
            act(event.target.value)

        handle.on_update(on_update)

    def _set(self, key: str, value: Any, apply: Any) -> None:
        if self._shown.get(key, object()) != value:
            apply(value)
            self._shown[key] = value

    def show(self, s: Snapshot) -> None:
        """Bring the panel up to date with a snapshot (sends only what changed)."""
        steering = s.pilot == self.client
        self._set("role", role_markdown(self.client, s), lambda v: setattr(self.role, "content", v))
        self._set("status", status_markdown(self._news(s)),
                  lambda v: setattr(self.status, "content", v))
        self._set("steering", steering, self._enable)
        label = FINISH_CALIBRATION_LABEL if s.calibrating else CALIBRATE_LABEL
        self._set("calibrate", label, lambda v: setattr(self.calibrate, "label", v))
        correcting = s.mode == "correction"
        label = "Leave correction mode" if correcting else "Enter correction mode"
        self._set("correct", label, lambda v: setattr(self.correct, "label", v))
        no_grasp = not steering or s.mode in ("correction", "playback", "done")
        self._set("grasp", no_grasp, lambda v: setattr(self.grasp, "disabled", v))
        recording = steering and s.mode == "recording"
        self._set("free", recording, self._enable_free_teleop)
        label = f"Mode: {s.stick_mode or 'translation'}"
        self._set("stick_mode", label, lambda v: setattr(self.stick_mode, "label", v))
        if self.scenario.value != s.scenario:
            self.scenario.value = s.scenario  # follow a reload; undo a pick that was refused
        playback = s.mode == "playback"
        self._set("timeline", steering and playback,
                  lambda v: setattr(self.timeline, "disabled", not v))
        if playback:
            if self.timeline.max != max(1, s.playback_length - 1):
                self.timeline.max = max(1, s.playback_length - 1)
            if self.timeline.value != s.playback_index:
                self.timeline.value = s.playback_index
        if self.playing.value != s.playing:
            self.playing.value = s.playing

    def _enable_free_teleop(self, on: bool) -> None:
        """The recording's own buttons: the stick's mode and the next phase."""
        self.stick_mode.disabled = not on
        self.next_phase.disabled = not on

    def _enable(self, steering: bool) -> None:
        for handle in self.controls:
            handle.disabled = not steering
