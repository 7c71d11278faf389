"""What a scripted drink did, tick by tick (:class:`DrinkLog`), and the measures it is judged by
(:class:`DrinkReport`, :func:`drink_report`; docs/design.md §5.1): the grasp held, the rim at
the mouth and tipped there, never tipped away from it, no push on the person, the arm clear of
table and person."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class DrinkLog:
    """What happened during :func:`scripted_drink`, one row per control tick."""

    time: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    target_pos: list[np.ndarray] = field(default_factory=list)
    tcp_pos: list[np.ndarray] = field(default_factory=list)
    ik_error: list[float] = field(default_factory=list)
    object_pos: list[np.ndarray] = field(default_factory=list)
    tilt_deg: list[float] = field(default_factory=list)
    rim_distance: list[float] = field(default_factory=list)
    lift: list[float] = field(default_factory=list)
    grasped: list[bool] = field(default_factory=list)
    finger_table: list[bool] = field(default_factory=list)
    finger_person: list[bool] = field(default_factory=list)
    arm_person: list[bool] = field(default_factory=list)
    object_person: list[bool] = field(default_factory=list)
    person_force: list[float] = field(default_factory=list)

    def rows(self, *phases: str) -> np.ndarray:
        """Indices of the ticks in any of ``phases``."""
        return np.array([i for i, p in enumerate(self.phase) if p in phases], dtype=int)

    def longest(self, mask: np.ndarray) -> float:
        """Longest continuous time where ``mask`` (one flag per tick) holds, s."""
        dt = self.time[1] - self.time[0] if len(self.time) > 1 else 0.0
        best = run = 0
        for flag in mask:
            run = run + 1 if flag else 0
            best = max(best, run)
        return best * dt


@dataclass(frozen=True)
class DrinkReport:
    """The measures a drink is judged by (see :meth:`DrinkReport.problems`).

    Attributes:
        held: Both fingers on the cup at every tick of the lift, carry and tilt.
        min_rim_distance: Nearest the rim came to the mouth, m.
        tilted_at_mouth: Longest time the cup was tipped ≥ ``tilt_min`` with the rim within
            ``at_mouth`` of the mouth, s.
        max_tilt_away: Largest tilt while the rim was farther than ``near`` from the mouth
            (after the lift began), degrees.
        max_person_force: Largest total contact force on the person, N.
        finger_table, arm_person, finger_person: Any such contact at any tick.
        object_person: The cup touched the person at some tick (allowed: the lips may touch
            the rim; what counts is ``max_person_force``).
        max_ik_error: Largest distance between the TCP and its target after the approach, m
            (tracking lag included).
        end_distance: Distance of the rim from the mouth at the end, m.
        end_tilt: The cup's tilt at the end, degrees.
    """

    held: bool
    min_rim_distance: float
    tilted_at_mouth: float
    max_tilt_away: float
    max_person_force: float
    finger_table: bool
    arm_person: bool
    finger_person: bool
    object_person: bool
    max_ik_error: float
    end_distance: float
    end_tilt: float

    def problems(
        self,
        at_mouth: float = 0.03,
        tilt_time: float = 1.0,
        max_tilt_away: float = 10.0,
        max_force: float = 5.0,
        max_ik_error: float = 0.02,
        end_distance: float = 0.15,
    ) -> list[str]:
        """What fails the drinking criteria (docs/design.md §5.1); empty if nothing does."""
        out = []
        if not self.held:
            out.append("the grasp did not hold through lift, carry and tilt")
        if self.min_rim_distance > at_mouth:
            closest = 100 * self.min_rim_distance
            out.append(f"the rim came within {closest:.1f} cm of the mouth only")
        if self.tilted_at_mouth < tilt_time:
            out.append(f"tipped at the mouth for only {self.tilted_at_mouth:.2f} s")
        if self.max_tilt_away > max_tilt_away:
            out.append(f"tipped {self.max_tilt_away:.1f}° away from the mouth")
        if self.max_person_force > max_force:
            out.append(f"pressed on the person with {self.max_person_force:.1f} N")
        if self.finger_table:
            out.append("a finger touched the table")
        if self.arm_person or self.finger_person:
            out.append("the arm or the gripper touched the person")
        if self.max_ik_error > max_ik_error:
            out.append(f"the TCP was {100 * self.max_ik_error:.1f} cm off its target")
        if self.end_distance < end_distance:
            out.append(f"the cup ended only {100 * self.end_distance:.1f} cm from the mouth")
        return out


def drink_report(
    log: DrinkLog, at_mouth: float = 0.03, tilt_min: float = 30.0, near: float = 0.05
) -> DrinkReport:
    """Measure a drink (see :class:`DrinkReport`)."""
    tilt = np.array(log.tilt_deg)
    dist = np.array(log.rim_distance)
    held_rows = log.rows("lift", "carry", "tilt")
    after = log.rows("lift", "carry", "tilt", "return")
    away = after[dist[after] > near] if len(after) else after
    moving = log.rows("lift", "carry", "tilt", "return")
    return DrinkReport(
        held=bool(len(held_rows)) and all(log.grasped[i] for i in held_rows),
        min_rim_distance=float(dist.min()),
        tilted_at_mouth=log.longest((tilt >= tilt_min) & (dist <= at_mouth)),
        max_tilt_away=float(tilt[away].max()) if len(away) else 0.0,
        max_person_force=float(max(log.person_force)),
        finger_table=any(log.finger_table),
        arm_person=any(log.arm_person),
        finger_person=any(log.finger_person),
        object_person=any(log.object_person),
        max_ik_error=float(max(log.ik_error[i] for i in moving)) if len(moving) else 0.0,
        end_distance=float(dist[-1]),
        end_tilt=float(tilt[-1]),
    )
