"""The no-fold rule (docs/design.md §9.8): one home for correction mode and the SCT file.

A bent directrix folds where a stretch of it at least :data:`FOLD_SCALE_M` long (on the learned
path) turns more than :data:`MAX_TURN_DEG` from the learned direction of that stretch: the
pilot, travelling along the path, would be sent back the way they came. Correction mode refuses
a tick that makes a fold (:class:`sct_sim.sct.correction.CorrectionSession`); a file's
corrections are held to the same rule when it is read (:func:`first_fold`).

Stretches that reach the path's end are not judged. Near the end the demonstrations slow down
and stop (at the top of a lift the learned path moves 0.05 mm a step), so the last centimetre of
learned arc has no direction worth keeping; and moving the end moves the goal itself (a
correction that lifts the grasp pose for a taller object turns the stretches that end there)
rather than sending the pilot back along the path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from sct_sim.learning import KMP, NullSpaceAction

#: A stretch of the directrix turned more than this from its learned direction is a fold.
MAX_TURN_DEG = 90.0
#: Folds are judged over stretches at least this long on the learned directrix, m. A pilot moves
#: the target centimetres at a time inside a tube centimetres wide, so a millimetre kink neither
#: stops nor turns them back. Where the demonstrations moved slowly (the start of a motion) a
#: reference spacing is a millimetre or less, and judging single segments there refused every
#: bend that lifts the start of a rise more than its top.
FOLD_SCALE_M = 0.01


class FoldCheck:
    """Finds folds of a bent directrix against the learned one (module docstring).

    Args:
        learned: The learned directrix μ*(s*_i), (N, D), object frame.

    Attributes:
        ends: (N − 1,) for each point i < N − 1, the first point j > i at least FOLD_SCALE_M
            further along the learned directrix (the last point where none is).
        travel: (N − 1, D) unit learned direction of each stretch i → ends[i].
        judged: (N − 1,) the stretches that end before the path's last point (the others are
            not judged, see the module docstring).
    """

    def __init__(self, learned: np.ndarray) -> None:
        learned = np.asarray(learned, dtype=float)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(learned, axis=0), axis=1))])
        n = len(learned)
        starts = np.arange(n - 1)
        ends = np.searchsorted(arc, arc[:-1] + FOLD_SCALE_M, side="left")
        self.ends = np.clip(np.maximum(ends, starts + 1), 1, n - 1)
        self.judged = self.ends < n - 1
        v = learned[self.ends] - learned[starts]
        norm = np.linalg.norm(v, axis=1, keepdims=True)
        self.travel = v / np.where(norm > 0, norm, 1.0)

    def turn_deg(self, centers: np.ndarray) -> np.ndarray:
        """(N − 1,) how far each stretch of ``centers`` turned from its learned direction,
        degrees (0 for a stretch that is not judged or has shrunk to a point)."""
        chord = centers[self.ends] - centers[: len(self.ends)]
        length = np.linalg.norm(chord, axis=1)
        cos = np.sum(chord * self.travel, axis=1) / np.where(length > 0, length, 1.0)
        return np.where(self.judged & (length > 0),
                        np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), 0.0)

    def folds(self, centers: np.ndarray) -> np.ndarray:
        """Boolean (N − 1,): judged stretches of ``centers`` turned more than MAX_TURN_DEG."""
        chord = centers[self.ends] - centers[: len(self.ends)]
        length = np.linalg.norm(chord, axis=1)
        along = np.sum(chord * self.travel, axis=1)
        return self.judged & (along < math.cos(math.radians(MAX_TURN_DEG)) * length - 1e-12)


class Fold(NamedTuple):
    """The first fold a file's corrections make: which correction, where, how far it turns."""

    correction: int
    s: float
    turn_deg: float


def first_fold(kmp: KMP, inputs: np.ndarray, corrections: Sequence[Sequence[NullSpaceAction]],
               decorrelate: bool) -> Fold | None:
    """The first correction that folds the directrix, applied in order on top of the ones
    before it, as correction mode judged it (a correction may not add a fold; one it started
    with is not its own); None if none does.

    Args:
        kmp: The state's fitted KMP; inputs: its directrix inputs s*_i (N,).
        corrections: The committed corrections, each a sequence of null-space actions.
        decorrelate: Apply them with eq (5)/(7) (True) or eq (3)/(6).
    """
    if not corrections:
        return None
    check = FoldCheck(kmp.predict_mean(inputs))
    folded = np.zeros(len(check.ends), dtype=bool)
    actions: list[NullSpaceAction] = []
    for k, correction in enumerate(corrections):
        actions.extend(correction)
        bent = kmp.predict_mean(inputs, actions, decorrelate=decorrelate)
        new = check.folds(bent) & ~folded
        if new.any():
            i = int(np.argmax(check.turn_deg(bent) * new))
            return Fold(k, float(inputs[i]), float(check.turn_deg(bent)[i]))
        folded = check.folds(bent)
    return None
