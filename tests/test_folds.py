"""No folds (issue 12 item 3): whatever the user pushes, the bent directrix never turns back
against the learned direction of travel, and a refused push leaves the preview unchanged."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sct_sim.resources import SHIPPED_SCT_DIR
from sct_sim.sct import SharedControlTemplate
from sct_sim.sct.correction import (
    MAX_TURN_DEG,
    CorrectionSession,
    CorrectionSettings,
    fold_segments,
    travel_directions,
)

STATE = SharedControlTemplate.load(SHIPPED_SCT_DIR / "pick_cup.json").states[0]
LEARNED = STATE.fitted_kmp.predict_mean(STATE.inputs)
TRAVEL = travel_directions(LEARNED)

push = st.tuples(
    st.floats(0.0, 1.0),  # where
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),  # which way
    st.floats(0.05, 4.0),  # how long, s
)


def test_fold_check_sees_a_fold():
    """Independent check of the fold test itself: reversing a stretch is a fold, the learned
    path is not."""
    assert not fold_segments(LEARNED, TRAVEL).any()
    folded = LEARNED.copy()
    folded[40:50] = folded[40:50][::-1]
    assert fold_segments(folded, TRAVEL)[40:49].all()
    assert MAX_TURN_DEG <= 90.0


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
    # The incremental mean equals the rebuilt one up to the round-off of a different solve of
    # the ill-conditioned K + λΣ (within 0.2 % of the bend; 10 µm for a 1 cm bend).
    bend = np.abs(session.mean - STATE.constraint.centers).max()
    np.testing.assert_allclose(bent, session.mean, atol=2e-3 * bend + 1e-9)
    seg = np.diff(session.mean, axis=0)
    along = np.sum(seg * TRAVEL, axis=1)
    assert np.all(along >= -1e-12)  # never back against the way the pilot travels
    seg = np.diff(bent, axis=0)
    assert np.all(np.sum(seg * TRAVEL, axis=1) >= -2e-3 * bend)
