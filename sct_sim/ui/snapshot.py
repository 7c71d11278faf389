"""What the teleop page shows of the session at one moment (docs/design.md §8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Snapshot:
    """What the page shows, copied under the lock so drawing never reads a moving sim."""

    mode: str
    scenario: str
    state: str
    s_hat: float | None
    deformation_pct: float
    modulation_time_s: float | None
    sim_time: float
    tcp_pos: np.ndarray
    target: np.ndarray
    target_quat: np.ndarray
    correction_point: np.ndarray | None
    body_xpos: np.ndarray
    body_xmat: np.ndarray
    notice: str
    pilot: int | None
    geometry_version: int
    scene_version: int
    playback_index: int
    playback_length: int
    playing: bool
    recorded_samples: int
    outcome: str | None = None
    hint: str | None = None
    travel_direction: np.ndarray | None = None
    names: dict[int, str] | None = None
    tilt_deg: float | None = None  # the commanded tilt in a hand-coded tilt state
    has_constraint: bool = True  # False in a hand-coded state: nothing to draw
    stick_mode: str | None = None  # "translation" or "rotation" while recording
    recording_phase: str | None = None  # the phase being recorded
    notice_at: float = 0.0  # when the notice was said (the session's clock)
    input_line: str = ""  # which input steers, and whether it is stale or lost (input_words)
    calibrating: bool = False  # a calibration runs (the page's Calibrate button)
