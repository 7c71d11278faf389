"""Correction mode (paper §IV-B–D): splitting the command, the nullify rule, the live preview,
commit, discard and undo, and the decorrelated effect of the accumulated command (eq 4, 5, 7)."""

import numpy as np
import pytest

from sct_sim.learning import NullSpaceAction
from sct_sim.resources import SHIPPED_SCT_DIR
from sct_sim.sct import Runtime, SharedControlTemplate
from sct_sim.sct.correction import (
    REACH_PER_LENGTH_SCALE,
    CorrectionSession,
    CorrectionSettings,
    projector_softness,
)
from sct_sim.sim import load_scenario

SCT_PATH = SHIPPED_SCT_DIR / "pick_cup_object.json"


@pytest.fixture(params=["pick_cup.json", "pick_cup_object.json"], ids=["shipped", "object"])
def runtime(request):
    """Correction mode on the shipped start-and-object SCT and on the paper's object-only one
    (eqs 3-7 act on either KMP)."""
    return Runtime(load_scenario("cup-edge"),
                   SharedControlTemplate.load(SHIPPED_SCT_DIR / request.param))


@pytest.fixture(scope="module", params=["pick_cup.json", "pick_cup_object.json"],
                ids=["shipped", "object"])
def softness(request):
    """For tests that only read the state (a bend's preview leaves it as loaded): one runtime
    per SCT for the module, its first state, its directrix as loaded, and the dense
    projector's softness (its Q × Q × D × D projector is the costly part)."""
    sct = SharedControlTemplate.load(SHIPPED_SCT_DIR / request.param)
    state = Runtime(load_scenario("cup-edge"), sct).state
    return state, state.constraint.centers.copy(), *_dense_softness(state)


@pytest.mark.slow
def test_arm_holds_still_in_correction_mode(runtime):
    sim = runtime.sim
    for _ in range(100):  # let the arm settle on its first target
        runtime.tick(np.zeros(3))
    runtime.enter_correction()
    tcp, t = sim.tcp_pose()[0], sim.time
    for _ in range(100):
        runtime.tick([0.3, -1.0, 0.7], trigger=True)  # the trigger is ignored too
    assert sim.time > t + 0.9  # physics ran...
    assert np.linalg.norm(sim.tcp_pose()[0] - tcp) < 1e-3  # ...and the arm did not move
    assert runtime.state.name == "approach" and runtime.mode == "correction"


def test_has_constraint_says_whether_there_is_a_preview_without_building_it(runtime):
    assert runtime.has_constraint and runtime.preview_constraint is not None
    runtime.enter_correction()
    assert runtime.has_constraint and runtime.preview_constraint is not None
    runtime.leave_correction(commit=False)
    runtime.constraint = None  # what a hand-coded state (the drink's tilt) has
    assert not runtime.has_constraint and runtime.preview_constraint is None


def test_slide_and_bend_at_the_same_time(runtime):
    """u∥ moves ŝ while u⊥ bends (paper §IV-B); only a dominant u∥ suppresses the bend."""
    runtime.enter_correction()
    session = runtime.correction
    t = session.tangent()
    normal = np.cross(t, [0.0, 1.0, 0.0])
    normal /= np.linalg.norm(normal)
    s0, before = session.s_hat, runtime.preview_constraint.centers.copy()
    runtime.tick(0.4 * t + 0.9 * normal)
    assert session.s_hat > s0
    assert np.abs(runtime.preview_constraint.centers - before).max() > 0


def test_undo_in_correction_mode_discards_only_the_open_bend(runtime):
    runtime.enter_correction()
    _push(runtime, [-1.0, 0.0, 1.0], 30)  # across the path's start (rising forward)
    runtime.leave_correction()
    committed = runtime.constraint.centers.copy()  # world frame, like the preview
    runtime.enter_correction()
    _push(runtime, [0.0, 1.0, 0.0], 30)
    assert runtime.undo_correction()  # drops the open bend...
    assert runtime.mode == "correction" and not runtime.correction.actions
    np.testing.assert_array_equal(runtime.preview_constraint.centers, committed)
    assert len(runtime.state.corrections) == 1  # ...and keeps the committed correction
    assert not runtime.undo_correction()  # nothing open to undo
    runtime.leave_correction()
    assert runtime.last_correction is not None
    assert runtime.undo_correction() and not runtime.state.corrections
    assert runtime.last_correction is None and runtime.state.correction_records == []


def test_nullify_rule_and_split(runtime):
    runtime.enter_correction()
    session = runtime.correction
    t = session.tangent()
    normal = np.cross(t, [0.0, 0.0, 1.0] if abs(t[2]) < 0.9 else [1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    u = 0.8 * t + 0.5 * normal  # mostly along the directrix: no bending at all
    u_par, u_perp = session.split(u)
    np.testing.assert_allclose(u_par, 0.8 * t, atol=1e-12)
    assert not np.any(u_perp)
    u = 0.3 * t + 0.9 * normal  # mostly across: u⊥ is kept, exactly orthogonal to t
    u_par, u_perp = session.split(u)
    np.testing.assert_allclose(u_perp, 0.9 * normal, atol=1e-12)
    assert abs(u_perp @ t) < 1e-12
    centers = runtime.preview_constraint.centers.copy()
    s0 = session.s_hat
    runtime.tick(0.8 * t + 0.5 * normal)
    assert session.s_hat > s0  # slid along Γ...
    np.testing.assert_array_equal(runtime.preview_constraint.centers, centers)  # ...unbent


def test_s_hat_stays_in_unit_interval(runtime):
    runtime.enter_correction()
    session = runtime.correction
    for sign in (1.0, -1.0):
        for _ in range(800):  # 8 s at full speed: more than the whole directrix
            runtime.tick(np.clip(sign * session.tangent(), -1, 1))
            assert 0.0 <= session.s_hat <= 1.0
        assert session.s_hat == (1.0 if sign > 0 else 0.0)


def _push(runtime, u, ticks):
    for _ in range(ticks):
        runtime.tick(u)


def test_push_up_raises_the_mean_and_keeps_covariance(runtime):
    runtime.enter_correction()
    session = runtime.correction
    while session.s_hat < 0.85:  # slide to the level part of the approach (tangent ≈ +x)
        runtime.tick(session.tangent())
    before = runtime.state.constraint
    _push(runtime, [0.0, 0.0, 1.0], 100)
    after = runtime.correction.preview
    dz = after.centers[:, 2] - before.centers[:, 2]
    assert dz.max() > 5e-3 and dz.min() > -0.1 * dz.max()  # the mean went up (side lobes small)
    # Actions never change the covariance (eq 3).
    np.testing.assert_array_equal(after.covariances, before.covariances)
    assert runtime.deformation_pct != 0.0
    # Decorrelated (eq 5): the z parts of the same actions alone never move x or y.
    z_only = [NullSpaceAction(a.s_hat, [0.0, 0.0, a.xi_hat[2]]) for a in session.actions]
    bent = runtime.state.rebuild(extra=z_only)
    np.testing.assert_allclose(bent.centers[:, :2], before.centers[:, :2], atol=1e-12, rtol=0)
    assert np.abs(bent.centers[:, 2] - before.centers[:, 2]).max() > 5e-3


def test_commit_equals_preview_then_undo_restores(runtime, tmp_path):
    original = runtime.state.constraint.centers.copy()
    runtime.enter_correction()
    while runtime.correction.s_hat < 0.5:
        runtime.tick(runtime.correction.tangent())
    _push(runtime, [0.0, -1.0, 0.0], 60)  # across the path (sideways) wherever it runs
    preview = runtime.preview_constraint.centers.copy()
    target = runtime.target.copy()
    record = runtime.leave_correction()
    assert record["modulation_time_s"] > 0 and record["n_commands"] > 0
    np.testing.assert_array_equal(runtime.constraint.centers, preview)
    np.testing.assert_array_equal(runtime.target, target)  # the bend moves no arm
    assert runtime.entering != bool(runtime.constraint.contains(runtime.target, tol=1e-9))
    # The file keeps the actions: the loaded SCT rebuilds the same bent constraint.
    path = runtime.sct.save(tmp_path / "adapted.json")
    loaded = SharedControlTemplate.load(path)
    if runtime.state.frames:  # a task-parameterised state: where the runtime entered it
        loaded.states[0].situate(runtime.state.situation)
    np.testing.assert_array_equal(
        loaded.states[0].constraint.centers, runtime.state.constraint.centers
    )
    assert len(loaded.states[0].corrections) == 1
    assert runtime.undo_correction()
    np.testing.assert_array_equal(runtime.state.constraint.centers, original)
    assert not runtime.undo_correction()


def test_undo_leaves_the_target_inside_the_restored_constraint(runtime):
    """Issue 14 (the soak's "after undo: target 17.099 mm outside the constraint"), and issue
    25 (no motion without a command): from deep inside a strong bend the restored tube is far
    away. Undo leaves the target where it is; outside the restored tube the entry stage leads
    it back in, along the travel direction, only as the user pushes."""
    unbent = runtime.constraint
    runtime.enter_correction()
    runtime.correction.s_hat = 0.2  # near the start, where the approach curves most
    for _ in range(250):  # sideways: across the path wherever it runs
        runtime.correction.tick(np.array([0.0, -1.0, 0.0]), 0.01)
        runtime.correction.s_hat = 0.2
    runtime.leave_correction()
    bent, correction = runtime.constraint, runtime.state.corrections[-1]
    assert np.abs(bent.centers - unbent.centers).max() > 0.05
    tried = 0
    for i in range(0, 60, 2):  # points across the bent tube, where the target may be
        for a in range(2):
            for side in (-0.95, 0.0, 0.95):
                x = bent.centers[i] + side * bent.semi_axes[i, a] * bent.axes[i, a]
                if not bent.contains(x):
                    continue
                tried += 1
                runtime.target = x
                assert runtime.undo_correction()
                np.testing.assert_array_equal(runtime.target, x)
                inside = bool(runtime.constraint.contains(x))
                assert runtime.entering != inside, (i, a, side)
                if not inside:  # the arrow points the way back in
                    way = runtime.constraint.project(x) - x
                    assert runtime.travel_direction @ way > 0, (i, a, side)
                runtime.state.commit(correction)  # bend again for the next point
                runtime.reload()
    assert tried > 100


def test_discarded_correction_leaves_sct_unchanged(runtime):
    before = runtime.sct.to_dict()
    runtime.enter_correction()
    _push(runtime, [0.0, 1.0, 0.0], 40)
    assert runtime.leave_correction(commit=False) is None
    assert runtime.sct.to_dict() == before
    assert runtime.mode == "teleop"


def _dense_softness(state):
    """p_a(s) = P_aa(s, s) from the dense projector, (Q, D), and its per-axis maximum."""
    s = state.inputs
    p = state.fitted_kmp.projector(s, s)
    diag = np.array([np.diag(p[i, i]) for i in range(len(s))])
    return diag, diag.max(axis=0)


def test_the_softness_is_the_dense_projectors_diagonal(softness):
    state, _, diag, _ = softness
    np.testing.assert_allclose(projector_softness(state), diag, rtol=1e-12)


@pytest.mark.parametrize("gamma", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("n_actions", [1, 5, None])
@pytest.mark.parametrize("i", [0, 30, 60, 95])
def test_stroke_gain_per_axis(softness, gamma, n_actions, i):
    """One command-second on axis a moves the mean at ŝ by g (p_a(ŝ)/p_a,max)^(1−γ) metres,
    on every axis, for any P and ŝ (also where the spread is cut at s = 0): the softest place of
    each axis moves g. Measured on the rebuilt directrix against the dense projector."""
    state, centers, diag, p_max = softness
    np.testing.assert_array_equal(state.constraint.centers, centers)  # no test bent it for good
    g = 0.05
    settings = CorrectionSettings(gain=g, n_actions=n_actions, stiffness_compensation=gamma)
    want = g * (diag[i] / p_max) ** (1.0 - gamma)
    for axis in range(3):
        session = CorrectionSession(state, state.inputs[i], settings)
        command = np.zeros(3)
        command[axis] = 0.01  # small, so that no push folds the path (eq 3 is linear in ξ̂)
        assert session._bend(command)
        moved = (session.preview.centers[i] - state.constraint.centers[i]) / 0.01
        assert moved[axis] == pytest.approx(want[axis], rel=1e-6)
        others = np.delete(moved, axis)
        np.testing.assert_allclose(others, 0.0, atol=1e-12)  # decorrelated (eq 5)


def _bent_profile(state, i, command):
    """How far one push of ``command`` at reference input i moves every point (along the
    command, per unit command), on the rebuilt directrix; and the reach in reference spacings."""
    settings = CorrectionSettings(gain=0.05, stiffness_compensation=1.0)
    session = CorrectionSession(state, state.inputs[i], settings)
    assert session._bend(command)
    moved = (session.preview.centers - state.constraint.centers) @ command
    reach = int(round(REACH_PER_LENGTH_SCALE * state.kmp.kernel.length_scale
                      * (state.n_points - 1)))
    return moved / float(command @ command), reach


@pytest.mark.parametrize("i", [50, 0, 99])
def test_stroke_bends_a_stretch_by_the_decay_profile(runtime, i):
    """One push moves the whole of ŝ ± r (r = 2l, l the kernel length scale) by the exponential
    decay profile of eqs (6)/(7), 3 e-folds to the window's ends (where it fades out to zero
    over a few spacings instead of stepping) and nothing beyond, also where
    the window is cut by an end of the path: the end moves most, like its neighbours, not less
    (which left a hook)."""
    dx, reach = _bent_profile(runtime.state, i, np.array([-0.2, 0.0, 0.0]))
    k = np.arange(len(dx)) - i
    inside = np.abs(k) <= reach - 2
    expected = 0.05 * np.exp(-3.0 * np.abs(k[inside]) / reach)
    assert dx[i] == pytest.approx(0.05, rel=1e-6)
    # (atol: where the projector is a few spacings wide, wider than the profile's cusp, the
    # cusp is rounded off: at the object-only SCT's start, and at the end of the task-
    # parameterised one, whose demonstrations meet 6 mm wide instead of 0.5 mm)
    np.testing.assert_allclose(dx[inside], expected, atol=0.08 * 0.05)
    assert np.argmax(dx) == i
    assert np.all(np.abs(dx[np.abs(k) == reach]) < 0.06 * 0.05)
    far = np.abs(k) > reach + 5
    assert np.abs(dx[far]).max(initial=0.0) < 0.01 * 0.05  # nothing far away moves


def test_settings_validated():
    from sct_sim.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="n_actions"):
        CorrectionSettings(n_actions=0)
    with pytest.raises(InvalidInputError, match="reach"):
        CorrectionSettings(reach=0.0)
    with pytest.raises(InvalidInputError, match="gain"):
        CorrectionSettings(gain=float("nan"))


@pytest.mark.parametrize("offset", [0.3, -0.45])
def test_a_push_between_two_directrix_points_bends_at_the_nearest(runtime, offset):
    """Near the grasp, where Σn is the demonstrations' (sub-millimetre), the projector is
    narrower than the spacing of the directrix points: actions placed between them moved
    neither as meant and left a hook at the end. A push bends at the nearest point instead,
    exactly as one made there."""
    state = runtime.state
    i = 97
    h = 1.0 / (state.n_points - 1)
    bent = {}
    for where in (state.inputs[i], state.inputs[i] + offset * h):
        session = CorrectionSession(state, where, CorrectionSettings(gain=0.05))
        assert session._bend(np.array([0.0, 0.0, 0.2]))
        bent[where] = session.preview.centers
    at, between = bent.values()
    np.testing.assert_array_equal(between, at)
    dz = at[:, 2] - state.constraint.centers[:, 2]
    assert np.argmax(dz) == i and np.all(np.diff(dz[i:]) <= 0)  # no hook beyond ŝ
