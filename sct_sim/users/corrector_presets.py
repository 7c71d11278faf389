"""How each simulated corrector preset uses correction mode (docs/design.md §5.3).

Kept apart from :mod:`sct_sim.users.corrector` so that the registry of people
(:mod:`sct_sim.users.registry`) names the presets without importing correction mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sct_sim.errors import InvalidInputError


@dataclass(frozen=True)
class CorrectorParams:
    """How a simulated person uses correction mode.

    Attributes:
        rate_hz: Timing resolution: stroke durations are whole multiples of 1/rate_hz.
        reaction_s: Pause between strokes (looking at the result, reacting), s.
        push: Deflection of a push, (0, 1].
        noise_std: Gaussian noise per axis of a stroke's deflection.
        s_tol: The red sphere counts as "there" within this distance in s (a person never
            aims finer than one stroke of their timing resolution can place it).
        clearance: Wanted height of the path above the table top where it crosses it, m.
        back_margin: Wanted distance of the rising part of the path in front of the edge, m.
        grasp_tol: Accepted shortfall of the end of the approach below the grasp height, m.
        grasp_level: How far before the grasp (horizontally) the path should already run at
            grasp height, m.
        ramp_slope: Steepest rise (height per horizontal metre) the person wants on the way up
            to the grasp height.
        max_stroke_s: Longest single stroke, s.
        aim: Fraction of the problem seen that a push is timed to fix. A person stops a little
            short and tops up after looking: an overshoot cannot be taken back without a push
            the other way, and it leaves a bump.
        quantize: Commands reduced to {−1, 0, 1} per axis (EMG-like interfaces).
    """

    rate_hz: float = 10.0
    reaction_s: float = 0.25
    push: float = 1.0
    noise_std: float = 0.02
    s_tol: float = 0.015
    clearance: float = 0.03
    back_margin: float = 0.03
    grasp_tol: float = 0.01
    grasp_level: float = 0.02
    ramp_slope: float = 1.0
    max_stroke_s: float = 2.0
    aim: float = 0.8
    quantize: bool = False

    def __post_init__(self) -> None:
        for name in ("rate_hz", "push", "s_tol", "max_stroke_s", "ramp_slope"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidInputError(f"corrector {name} must be a finite number > 0, got {v!r}")
        if not (np.isfinite(self.aim) and 0.0 < self.aim <= 1.0):
            raise InvalidInputError(f"corrector aim must be in (0, 1], got {self.aim!r}")
        if not self.push <= 1.0:
            raise InvalidInputError(f"corrector push must be in (0, 1], got {self.push!r}")


CORRECTOR_PRESETS: dict[str, CorrectorParams] = {
    "expert": CorrectorParams(),
    "novice": CorrectorParams(
        rate_hz=4.0, reaction_s=0.6, push=0.7, noise_std=0.15, s_tol=0.03, max_stroke_s=1.5
    ),
    "low-bandwidth": CorrectorParams(
        rate_hz=2.0, reaction_s=0.5, push=1.0, noise_std=0.0, s_tol=0.03, quantize=True
    ),
}
