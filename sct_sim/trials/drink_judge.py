"""The outcome judge of a drinking trial (docs/design.md §6.6).

* success: the cup was *drunk from* — its rim within :data:`MOUTH_RADIUS_M` of the mouth while
  tilted at least :data:`DRINK_TILT_DEG` for :data:`DRINK_HOLD_S` without a break — and then
  *brought back*: held, upright within :data:`UPRIGHT_DEG`, its rim at least
  :data:`AWAY_M` from the mouth, for :data:`BACK_HOLD_S`;
* failures, named, in the order they are checked: ``finger_table_contact``, ``face_contact``
  (more than :data:`MAX_FACE_FORCE_N` on the person), ``knocked_over`` (tilted beyond 30° before
  it was ever held), ``spilled`` (once it has been held, tilted beyond :data:`SPILL_TILT_DEG`
  while the rim is farther than :data:`MOUTH_REGION_M` from the mouth: in the fingers or just
  out of them, the drink is on the floor either way), ``dropped`` (held up, then both fingers
  off it for 0.2 s), ``sim_unstable``, ``timeout``.

A pure state machine, like the pick's :class:`~sct_sim.trials.judge.OutcomeJudge`: it never
sees the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sct_sim.errors import InvalidInputError
from sct_sim.trials.judge import Outcome

#: Failure reasons in the order they are checked.
DRINK_FAILURE_REASONS = ("finger_table_contact", "face_contact", "knocked_over", "spilled",
                         "dropped", "sim_unstable", "timeout")
#: The rim counts as at the mouth within this distance, m.
MOUTH_RADIUS_M = 0.03
#: Tilt that pours, degrees, and how long it must be held there, s.
DRINK_TILT_DEG = 30.0
DRINK_HOLD_S = 1.0
#: The largest force on the face (head and torso) a person accepts, N.
MAX_FACE_FORCE_N = 5.0
#: Beyond this tilt away from the mouth the drink spills, degrees; "away" is farther than
#: :data:`MOUTH_REGION_M` from it (the region the cup may tip in), m.
SPILL_TILT_DEG = 20.0
MOUTH_REGION_M = 0.05
#: Brought back: upright within this, degrees, rim at least this far from the mouth, m, for
#: this long, s.
UPRIGHT_DEG = 10.0
AWAY_M = 0.10
BACK_HOLD_S = 0.5
#: Knocked over on the table (before it was ever held), degrees.
KNOCKED_TILT_DEG = 30.0
#: Held: grasped this high above its rest, m; dropped: ungrasped this long after, s.
HELD_HEIGHT_M = 0.02
DROP_GRACE_S = 0.2
_EPS = 1e-9


@dataclass(frozen=True)
class DrinkSample:
    """What the judge looks at after one control tick."""

    time: float
    lift_height: float
    grasped: bool
    tilt_deg: float
    rim_to_mouth_m: float
    face_force_n: float
    finger_table: bool


class DrinkJudge:
    """Classifies a drinking trial tick by tick (module docstring).

    Attributes:
        outcome: The outcome once decided, else None.
        drunk_at: Time the drink's hold was complete, else None.
    """

    def __init__(self, time_limit: float = 60.0) -> None:
        if not (np.isfinite(time_limit) and time_limit > 0):
            raise InvalidInputError(f"time limit must be a finite number > 0 s, got {time_limit}")
        self.time_limit = float(time_limit)
        self.outcome: Outcome | None = None
        self.drunk_at: float | None = None
        self._pour_since: float | None = None
        self._back_since: float | None = None
        self._lost_since: float | None = None
        self._was_held = False

    def _end(self, reason: str, time: float) -> Outcome:
        self.outcome = Outcome(reason == "success", reason, float(time))
        return self.outcome

    @staticmethod
    def _held_for(since: float | None, ok: bool, t: float) -> float | None:
        return (t if since is None else since) if ok else None

    def update(self, s: DrinkSample) -> Outcome | None:
        """Take one sample; return the outcome once it is decided (then always the same)."""
        if self.outcome is not None:
            return self.outcome
        t = s.time
        if s.finger_table:
            return self._end("finger_table_contact", t)
        if s.face_force_n > MAX_FACE_FORCE_N:
            return self._end("face_contact", t)
        if not self._was_held and s.tilt_deg > KNOCKED_TILT_DEG:
            return self._end("knocked_over", t)
        held = s.grasped and s.lift_height >= HELD_HEIGHT_M
        self._was_held = self._was_held or held
        if self._was_held and s.tilt_deg > SPILL_TILT_DEG and s.rim_to_mouth_m > MOUTH_REGION_M:
            return self._end("spilled", t)
        if s.grasped:
            self._lost_since = None
        elif self._was_held:
            self._lost_since = t if self._lost_since is None else self._lost_since
            if t - self._lost_since >= DROP_GRACE_S - _EPS:
                return self._end("dropped", t)
        if self.drunk_at is None:
            pouring = s.grasped and s.tilt_deg >= DRINK_TILT_DEG and \
                s.rim_to_mouth_m <= MOUTH_RADIUS_M
            self._pour_since = self._held_for(self._pour_since, pouring, t)
            if self._pour_since is not None and t - self._pour_since >= DRINK_HOLD_S - _EPS:
                self.drunk_at = t
        else:
            back = s.grasped and s.tilt_deg <= UPRIGHT_DEG and s.rim_to_mouth_m >= AWAY_M
            self._back_since = self._held_for(self._back_since, back, t)
            if self._back_since is not None and t - self._back_since >= BACK_HOLD_S - _EPS:
                return self._end("success", t)
        if t >= self.time_limit - _EPS:
            return self._end("timeout", t)
        return None

    def unstable(self, time: float) -> Outcome:
        """The physics diverged at ``time``."""
        return self._end("sim_unstable", time) if self.outcome is None else self.outcome


__all__ = ["DRINK_FAILURE_REASONS", "DrinkJudge", "DrinkSample"]
