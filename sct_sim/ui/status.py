"""What the teleop page says: the outcome notices, the per-state hints and the status and role
lines of each browser's panel (docs/design.md §8)."""

from __future__ import annotations

from sct_sim.sct.tilt import TiltState
from sct_sim.trials.drink_judge import MAX_FACE_FORCE_N, MOUTH_REGION_M, SPILL_TILT_DEG
from sct_sim.ui.snapshot import Snapshot

#: What the page says when the trials' judge decides how the pick went ({t}: sim seconds since
#: the pilot's first command after the load or reset).
OUTCOME_NOTICES = {
    "success": "picked: the object is lifted and held, {t:.1f} s after the first move",
    "finger_table_contact": "a finger touched the table at {t:.1f} s; press Reset to try again",
    "knocked_over": "the object was knocked over at {t:.1f} s; press Reset to try again",
    "dropped": "the object was dropped at {t:.1f} s; press Reset to try again",
}
#: The same for a drink (the drink trials' judge, :mod:`sct_sim.trials.drink_judge`).
DRINK_NOTICES = {
    "success": "drunk and brought back in {t:.1f} s",
    "finger_table_contact": OUTCOME_NOTICES["finger_table_contact"],
    "face_contact": f"pressed on the face: more than {MAX_FACE_FORCE_N:g} N at {{t:.1f}} s; "
                    "press Reset to try again",
    "knocked_over": "the cup was knocked over at {t:.1f} s; press Reset to try again",
    "spilled": f"spilled: the cup tipped beyond {SPILL_TILT_DEG:g}° farther than "
               f"{100 * MOUTH_REGION_M:g} cm from the mouth at {{t:.1f}} s; "
               "press Reset to try again",
    "dropped": "the cup was dropped at {t:.1f} s; press Reset to try again",
}
#: Each task's outcome notices, by the judge's reason.
NOTICES = {"pick": OUTCOME_NOTICES, "drink": DRINK_NOTICES}
#: What to do in a state where following the arrow is not all there is to say, by (skill,
#: state); any other state with an arrow gets :func:`arrow_hint`.
STATE_HINTS = {
    ("pick", "lift"): "lift: push up",
    ("drink", "lift"): "lift: push up",
    ("drink", "carry"): "carry: push along the arrow toward your mouth",
    ("drink", "return"): "return: push along the arrow, press Next at its end",
}
#: What to do in a mode other than shared control, by mode (recording: :func:`recording_hint`).
MODE_HINTS = {
    "correction": "slide the red sphere along the path, push across it to bend; Leave "
                  "correction mode keeps the bend, Undo drops it",
    "playback": "drag the Timeline or tick Play; Stop playback returns to where you were",
    "done": "the SCT has run to its end: press Reset to go again",
}
#: How a joystick component and sign read to the user: (what to do, the axis's label).
STICK_WORDS = {
    (0, +1): ("push forward", "+x"), (0, -1): ("pull back", "−x"),
    (1, +1): ("push left", "+y"), (1, -1): ("push right", "−y"),
    (2, +1): ("push up", "+z"), (2, -1): ("push down", "−z"),
}


def tilt_hint(state: TiltState) -> str:
    """The tilt's hint, in the words of its joystick mapping (its axis and direction)."""
    tip, label = STICK_WORDS[(state.axis, int(state.direction))]
    back, _ = STICK_WORDS[(state.axis, -int(state.direction))]
    return f"{state.name}: {tip} ({label}) to tip the cup, {back} to bring it upright"


def arrow_hint(state: str, to_grasp: bool) -> str:
    """The hint of a state that the arrow leads through (``to_grasp``: its end is the grasp)."""
    return f"{state}: push along the green arrow" + (" to the grasp pose" if to_grasp else "")


def recording_hint(phases: tuple[str, ...], phase: int) -> str:
    """The hint while recording phase ``phase`` of a skill with these ``phases``."""
    if phase == 0:
        return (f"{phases[0]}: drive the open gripper around the object, then Grasp / next "
                "closes it")
    more = f", Next phase starts the {phases[phase + 1]}" if phase + 1 < len(phases) else ""
    return f"{phases[phase]}: drive on{more}; Stop & save demo ends the demonstration"


#: A space and a hyphen the panel may not break a line at: "4.2 s" and "cup-edge" wrapped
#: as "4.2 / s" and "cup- / edge" in a narrow panel.
NBSP, NB_HYPHEN = "\u00a0", "\u2011"


def nobreak(text: str) -> str:
    """``text`` with its spaces and hyphens made non-breaking."""
    return text.replace(" ", NBSP).replace("-", NB_HYPHEN)


def _fmt(x: float | None, unit: str = "", digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}{unit}".replace(" ", NBSP)


#: What the input line calls the page's own controls.
PAGE_INPUT = "the page's knob, buttons and keys"
#: What the input line adds for a device whose :class:`~sct_sim.devices.Tick` status is not
#: live.
INPUT_TROUBLE = {
    "stale": "no input for over {stale:g} s: zero command",
    "lost": "lost: zero command (restart the session to use it again)",
    "dead-man": "hold the dead-man button to steer",
}


def input_words(device: str | None, status: str, profile: str | None, piloted: bool,
                stale_s: float) -> str:
    """The status panel's input line: which input steers and through which profile, and for a
    local device whether it is stale or lost, or waits for a browser pilot (a local device
    steers only while one is connected, who sees the arm)."""
    if device is None:
        return PAGE_INPUT + ("" if profile is None else f", profile {profile}")
    if status in INPUT_TROUBLE:
        return f"{device} {INPUT_TROUBLE[status].format(stale=stale_s)}"
    if not piloted:
        return f"{device}, once a browser pilot is connected"
    return f"{device}, profile {profile}; the page's knob and move buttons do not steer"


def status_markdown(s: Snapshot) -> str:
    """The status panel's text."""
    tcp = ", ".join(f"{v:+.3f}" for v in s.tcp_pos)
    state = s.state if s.tilt_deg is None else f"{s.state} {s.tilt_deg:.0f}°"
    lines = [
        f"**mode** {s.mode} · **state** {state} · **scenario** {nobreak(s.scenario)}",
        f"**ŝ** {_fmt(s.s_hat)} · **deformation** {_fmt(s.deformation_pct, ' %', 1)} · "
        f"**modulation time** {_fmt(s.modulation_time_s, ' s', 1)}",
        f"**sim time** {_fmt(s.sim_time, ' s', 1)} · **TCP** ({tcp}){NBSP}m",
        # Always there (its words change, not the lines), so it never moves the buttons below.
        f"**input:** {s.input_line or PAGE_INPUT}",
    ]
    if s.outcome:
        lines.append(f"**result** {s.outcome}")
    if s.hint:
        lines.append(f"**next** {s.hint}")
    if s.mode == "recording":
        line = f"**recorded** {s.recorded_samples} samples"
        if s.recording_phase is not None:
            line += f" · **phase** {s.recording_phase} · **stick** {s.stick_mode}"
        lines.append(line)
    if s.mode == "playback":
        lines.append(f"**sample** {s.playback_index + 1} / {s.playback_length}")
    if s.notice:
        lines.append(f"_{s.notice}_")
    return "  \n".join(lines)


def role_markdown(client: int, s: Snapshot) -> str:
    """The line on top of a browser's panel: who it is and who steers."""
    names = s.names or {}
    me = names.get(client, "this browser")
    if client == s.pilot:
        return f"**You steer** ({me})."
    pilot = names.get(s.pilot, "nobody") if s.pilot is not None else "nobody"
    return f"**You are watching** ({me}): {pilot} steers; your controls are off."
