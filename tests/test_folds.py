"""No folds (issue 12 item 3): whatever the user pushes, no stretch of the bent directrix
FOLD_SCALE_M long turns back against the learned direction of travel, and a refused push
leaves the preview unchanged."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sct_sim.learning import NullSpaceAction
from sct_sim.resources import OBJECT_ONLY_SCT
from sct_sim.sct import SharedControlTemplate
from sct_sim.sct.correction import CorrectionSession, CorrectionSettings
from sct_sim.sct.folds import FOLD_SCALE_M, MAX_TURN_DEG, FoldCheck, first_fold

STATE = SharedControlTemplate.load(OBJECT_ONLY_SCT).states[0]
LEARNED = STATE.fitted_kmp.predict_mean(STATE.inputs)
CHECK = FoldCheck(LEARNED)


def turned_back(bent: np.ndarray, learned: np.ndarray = LEARNED, tol: float = 0.0) -> list[int]:
    """Direct loop, independent of FoldCheck: the points i whose stretch to the first point
    at least FOLD_SCALE_M further along the learned path goes back (90°: a negative dot
    product with the learned stretch); a stretch that reaches the last point is not judged."""
    out = []
    for i in range(len(learned) - 1):
        j, arc = i, 0.0
        while j < len(learned) - 1 and (arc < FOLD_SCALE_M or j == i):
            arc += float(np.linalg.norm(learned[j + 1] - learned[j]))
            j += 1
        if j < len(learned) - 1 and (bent[j] - bent[i]) @ (learned[j] - learned[i]) < -tol:
            out.append(i)
    return out


push = st.tuples(
    st.floats(0.0, 1.0),  # where
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),  # which way
    st.floats(0.05, 4.0),  # how long, s
)


def test_fold_check_sees_a_fold():
    """The fold check against the direct loop: the learned path has none, a reversed stretch
    several centimetres long is one, random bends agree point by point."""
    assert MAX_TURN_DEG == 90.0  # the direct loop above checks 90°
    assert not CHECK.folds(LEARNED).any() and turned_back(LEARNED) == []
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(LEARNED, axis=0), axis=1))])
    i0 = int(np.searchsorted(arc, 0.10))
    i1 = int(np.searchsorted(arc, 0.14))
    folded = LEARNED.copy()
    folded[i0:i1] = folded[i0:i1][::-1]  # 4 cm run backwards
    assert CHECK.folds(folded)[i0 : i1 - 5].all()
    rng = np.random.default_rng(0)
    for _ in range(20):
        bent = LEARNED + np.cumsum(rng.normal(0.0, 0.003, LEARNED.shape), axis=0)
        np.testing.assert_array_equal(np.flatnonzero(CHECK.folds(bent)), turned_back(bent))


def test_a_millimetre_kink_is_not_a_fold():
    """Below the fold scale a wiggle does not count: a pilot's target moves centimetres."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(LEARNED, axis=0), axis=1))])
    i = int(np.searchsorted(arc, 0.10))
    kinked = LEARNED.copy()
    kinked[i] = LEARNED[i] - 0.3 * FOLD_SCALE_M * CHECK.travel[i]  # one point 3 mm back
    assert np.all(np.sum(np.diff(kinked, axis=0)[i - 1 : i + 1] * CHECK.travel[i - 1 : i + 1],
                         axis=1) != 0.0)
    assert not CHECK.folds(kinked).any()


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pushes=st.lists(push, min_size=1, max_size=6), gain=st.floats(0.05, 0.5),
       gamma=st.sampled_from([0.0, 0.5, 1.0]))
def test_random_corrections_never_fold(pushes, gain, gamma):
    session = CorrectionSession(
        STATE, 0.5, CorrectionSettings(gain=gain, stiffness_compensation=gamma)
    )
    for s_hat, direction, seconds in pushes:
        session.s_hat = s_hat
        u = np.asarray(direction)
        if not np.any(u):
            continue
        u = u / np.abs(u).max()
        for _ in range(int(seconds / 0.1)):  # held, in ticks of 0.1 s
            before = session.mean.copy()
            if not session.tick(u, 0.1):
                np.testing.assert_array_equal(session.mean, before)  # refused: unchanged
            session.s_hat = s_hat  # the person holds the place (the tick may slide ŝ)
    bent = session.preview.centers
    # The incremental mean (each push's response through the projector) equals the rebuilt
    # one (eq 7 solved again) to round-off, although a push's stiffness-compensated actions are
    # large where the demonstrations agree: both are Cholesky solves against smooth columns.
    bend = np.abs(session.mean - STATE.constraint.centers).max()
    np.testing.assert_allclose(bent, session.mean, atol=1e-7 * bend + 1e-12)
    assert turned_back(session.mean) == []  # never back against the way the pilot travels
    assert turned_back(bent) == []


def _move_end(state, by: list[float]) -> NullSpaceAction:
    """One action at s = 1 that moves the end of ``state``'s directrix by ``by`` metres (eq 5:
    the decorrelated projector's diagonal there)."""
    p = np.diagonal(state.fitted_kmp.projector(np.array([1.0]), 1.0)[0])
    return NullSpaceAction(1.0, np.asarray(by) / p)


def test_moving_the_path_s_end_is_not_a_fold():
    """The lift's demonstrations stop at its top, so the last centimetre of its learned path
    points nowhere in particular: moving that end 5 cm (here toward the table's far side) turns
    the stretches that reach it back (measured by a direct chord computation). The rule does
    not judge them, in a file as in correction mode, where a push there is accepted tick after
    tick (it was refused at every tick when they were judged)."""
    lift = SharedControlTemplate.load(OBJECT_ONLY_SCT).state("lift")
    kmp, s = lift.fitted_kmp, lift.inputs
    learned = kmp.predict_mean(s)
    check = FoldCheck(learned)
    moved = kmp.predict_mean(s, [_move_end(lift, [0.05, 0.0, 0.0])])
    np.testing.assert_allclose(moved[-1] - learned[-1], [0.05, 0.0, 0.0], atol=1e-6)
    last = np.flatnonzero(check.ends == len(learned) - 1)
    chord = moved[-1] - moved[last]
    travel = learned[-1] - learned[last]
    assert np.any(np.sum(chord * travel, axis=1) < 0.0)  # turned back, by the plain definition
    assert not check.folds(moved).any()
    assert first_fold(kmp, s, [[_move_end(lift, [0.05, 0.0, 0.0])]], True) is None
    session = CorrectionSession(lift, 1.0, CorrectionSettings())
    accepted = 0
    for _ in range(20):  # 2 s pushing at the top of the lift
        session.s_hat = 1.0
        accepted += session.tick(np.array([1.0, 0.0, 0.0]), 0.1)
    assert accepted == 20 and session.mean[-1, 0] - learned[-1, 0] > 0.05


def test_first_fold_names_the_correction_that_folds():
    """A file's corrections are judged in order, each on top of the ones before it."""
    kmp, s = STATE.fitted_kmp, STATE.inputs
    i = len(s) // 2
    p = np.diagonal(kmp.projector(s[i : i + 1], s[i])[0])
    spike = [NullSpaceAction(float(s[i]), np.array([-0.3, 0.0, 0.0]) / p)]  # 30 cm back
    small = [NullSpaceAction(0.3, np.array([0.0, 0.0, 1e3]))]
    assert first_fold(kmp, s, [small], True) is None
    fold = first_fold(kmp, s, [small, small, spike], True)
    assert fold is not None and fold.correction == 2 and fold.turn_deg > MAX_TURN_DEG
    assert abs(fold.s - s[i]) < 0.1
    assert turned_back(kmp.predict_mean(s, [*small, *spike])) != []  # the direct loop agrees
