"""The outcome judge: classifies a pick trial from per-tick samples (docs/design.md §6.1).

* success: the object at least 0.10 m above its rest height, grasped (both fingers on it),
  continuously for 1 s, within the time limit;
* failures, named: ``finger_table_contact`` (the first finger–table contact ends the trial),
  ``knocked_over`` (tilt > 30°), ``dropped`` (the object was held up, then both fingers were
  off it for 0.2 s), ``sim_unstable`` (the physics diverged), ``timeout``.

A pure state machine: it never sees the simulator, so it is tested on synthetic samples.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from sct_sim.errors import InvalidInputError

#: Trial length of each task by default, s (then the judge says ``timeout``): a pick takes a
#: pilot 5-15 s; a drink 25-35 s with the SCT and 45-70 s with mode switching.
TIME_LIMITS = {"pick": 30.0, "drink": 90.0}
#: Failure reasons in the order they are checked and reported.
FAILURE_REASONS = ("finger_table_contact", "knocked_over", "dropped", "sim_unstable", "timeout")
_EPS = 1e-9


@dataclass(frozen=True)
class Sample:
    """What the judge looks at after one control tick."""

    time: float
    lift_height: float
    grasped: bool
    tilt_deg: float
    finger_table: bool


@dataclass(frozen=True)
class Outcome:
    """How a trial ended: ``reason`` is ``"success"`` or one of :data:`FAILURE_REASONS`."""

    success: bool
    reason: str
    time: float


class OutcomeJudge:
    """Classifies a trial from its samples, tick by tick (a pure state machine; no simulator).

    Args:
        lift_height: Height above rest the object must reach, m.
        hold_s: Time it must stay there, grasped, s.
        time_limit: Trial length, s.
        max_tilt_deg: Tilt beyond which the object counts as knocked over, degrees.
        held_height: The object counts as held once grasped at least this high, m.
        drop_grace_s: A held object is dropped once ungrasped this long, s (brief losses of
            contact while the pads slip are not drops).

    Attributes:
        outcome: The outcome once decided, else None.
    """

    def __init__(
        self,
        lift_height: float = 0.10,
        hold_s: float = 1.0,
        time_limit: float = 30.0,
        max_tilt_deg: float = 30.0,
        held_height: float = 0.02,
        drop_grace_s: float = 0.2,
    ) -> None:
        if not (np.isfinite(time_limit) and time_limit > 0):
            raise InvalidInputError(f"time limit must be a finite number > 0 s, got {time_limit}")
        self.lift_height = lift_height
        self.hold_s = hold_s
        self.time_limit = time_limit
        self.max_tilt_deg = max_tilt_deg
        self.held_height = held_height
        self.drop_grace_s = drop_grace_s
        self.outcome: Outcome | None = None
        self._up_since: float | None = None
        self._lost_since: float | None = None
        self._was_held = False

    def _end(self, reason: str, time: float) -> Outcome:
        self.outcome = Outcome(reason == "success", reason, float(time))
        return self.outcome

    def update(self, s: Sample) -> Outcome | None:
        """Take one sample; return the outcome once it is decided (then always the same)."""
        if self.outcome is not None:
            return self.outcome
        if s.finger_table:
            return self._end("finger_table_contact", s.time)
        if s.tilt_deg > self.max_tilt_deg:
            return self._end("knocked_over", s.time)
        if s.grasped and s.lift_height >= self.lift_height:
            self._up_since = s.time if self._up_since is None else self._up_since
            if s.time - self._up_since >= self.hold_s - _EPS:
                return self._end("success", s.time)
        else:
            self._up_since = None
        if s.grasped:
            self._lost_since = None
            self._was_held = self._was_held or s.lift_height >= self.held_height
        elif self._was_held:
            self._lost_since = s.time if self._lost_since is None else self._lost_since
            if s.time - self._lost_since >= self.drop_grace_s - _EPS:
                return self._end("dropped", s.time)
        if s.time >= self.time_limit - _EPS:
            return self._end("timeout", s.time)
        return None

    def unstable(self, time: float) -> Outcome:
        """The physics diverged at ``time``."""
        return self._end("sim_unstable", time) if self.outcome is None else self.outcome


def classify(samples: Iterable[Sample], **judge_args: float) -> Outcome | None:
    """The outcome of a whole sequence of samples (None if undecided when it ends)."""
    judge = OutcomeJudge(**judge_args)
    for s in samples:
        if (out := judge.update(s)) is not None:
            return out
    return None


__all__ = ["FAILURE_REASONS", "Outcome", "OutcomeJudge", "Sample", "classify"]
