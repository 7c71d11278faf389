"""Soft null-space actions, eqs (3), (5), (6), (7), against the dense formulas of _kmp_dense."""

import dataclasses

import numpy as np
import pytest
from _kmp_dense import DenseKMP, random_spd
from hypothesis import given, settings
from hypothesis import strategies as st

from sct_sim.errors import InvalidInputError
from sct_sim.learning import KMP, NullSpaceAction, spread_actions


def _correlated_problem(seed=0, n=20):
    """Σn with strong x–y–z correlation, so the plain projector has off-diagonal blocks."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n)
    mu = rng.normal(size=(n, 3))
    c = np.array([[1.0, 0.9, 0.5], [0.9, 1.0, 0.7], [0.5, 0.7, 1.0]])
    sigma = 0.05 * np.broadcast_to(c, (n, 3, 3)) + random_spd(rng, n, 3, scale=1e-3)
    return s, mu, sigma


Q = np.array([0.0, 0.21, 0.4, 0.45, 0.8, 1.0])


def test_projector_matches_dense():
    s, mu, sigma = _correlated_problem()
    kmp, dense = KMP().fit(s, mu, sigma), DenseKMP(s, mu, sigma)
    p = kmp.projector(Q, 0.4)
    assert p.shape == (6, 3, 3)
    for i, q in enumerate(Q):
        np.testing.assert_allclose(p[i], dense.projector(q, 0.4), atol=1e-12)
    pp = kmp.projector(Q, [0.4, 0.9])
    assert pp.shape == (6, 2, 3, 3)
    np.testing.assert_allclose(pp[:, 0], p, atol=1e-14)
    np.testing.assert_allclose(pp[2, 1], dense.projector(0.4, 0.9), atol=1e-12)


@pytest.mark.parametrize("decorrelate", [False, True])
def test_single_action_matches_dense(decorrelate):
    s, mu, sigma = _correlated_problem(seed=1)
    kmp, dense = KMP().fit(s, mu, sigma), DenseKMP(s, mu, sigma)
    action = NullSpaceAction(0.45, [0.1, -0.05, 0.2])
    mean = kmp.predict_mean(Q, [action], decorrelate=decorrelate)
    pair = [(0.45, action.xi_hat)]
    for i, q in enumerate(Q):
        expected = dense.mean_decorrelated(q, pair) if decorrelate else dense.mean_plain(q, pair)
        np.testing.assert_allclose(mean[i], expected, atol=1e-12)


def test_decorrelated_is_diagonal_of_projector_times_xi():
    s, mu, sigma = _correlated_problem(seed=2)
    kmp = KMP().fit(s, mu, sigma)
    xi = np.array([0.3, 0.1, -0.2])
    delta = kmp.predict_mean(Q, [NullSpaceAction(0.7, xi)]) - kmp.predict_mean(Q)
    p = kmp.projector(Q, 0.7)
    np.testing.assert_allclose(delta, np.diagonal(p, axis1=1, axis2=2) * xi, atol=1e-12)


def test_decorrelated_action_never_moves_another_axis_but_plain_does():
    s, mu, sigma = _correlated_problem(seed=3)
    kmp = KMP().fit(s, mu, sigma)
    q = np.linspace(0, 1, 101)
    base = kmp.predict_mean(q)
    for axis in range(3):
        xi = np.zeros(3)
        xi[axis] = 0.2
        actions = spread_actions(0.5, xi, 7, 0.3, 0.01)
        others = [a for a in range(3) if a != axis]
        dec = kmp.predict_mean(q, actions) - base
        plain = kmp.predict_mean(q, actions, decorrelate=False) - base
        assert np.abs(dec[:, others]).max() <= 1e-12
        assert np.abs(dec[:, axis]).max() > 1e-3
        # With correlated data the plain (3) leaks into the other axes.
        assert np.abs(plain[:, others]).max() > 1e-3


def test_projector_small_where_sigma_small_and_near_identity_where_large():
    n = 41
    s = np.linspace(0, 1, n)
    # "Large" means large against the row sums of K (≈ 10 here); "small" means tiny.
    for var, check in [
        (1e4, lambda p: np.testing.assert_allclose(p, np.eye(3), atol=0.01)),
        (1e-6, lambda p: np.testing.assert_array_less(np.abs(p), 1e-4)),
    ]:
        kmp = KMP().fit(s, np.zeros((n, 3)), np.broadcast_to(var * np.eye(3), (n, 3, 3)))
        for q in (0.1, 0.5, 0.9):
            check(kmp.projector([q], q)[0])
    # Within one model: wide at the start, stiff at the end.
    var = np.where(s < 0.5, 1e4, 1e-6)
    kmp = KMP().fit(s, np.zeros((n, 3)), var[:, None, None] * np.eye(3))
    assert np.diag(kmp.projector([0.1], 0.1)[0]).min() > 0.9
    assert np.abs(kmp.projector([0.9], 0.9)[0]).max() < 1e-4


def test_multiple_actions_equal_sum_of_singles_and_dense():
    s, mu, sigma = _correlated_problem(seed=4)
    kmp, dense = KMP().fit(s, mu, sigma), DenseKMP(s, mu, sigma)
    actions = spread_actions(0.3, [0.05, 0.1, -0.1], 6, 0.4, 1 / 19)
    pairs = [(a.s_hat, a.xi_hat) for a in actions]
    base = kmp.predict_mean(Q)
    for decorrelate in (False, True):
        together = kmp.predict_mean(Q, actions, decorrelate=decorrelate)
        loop = base + sum(
            kmp.predict_mean(Q, [a], decorrelate=decorrelate) - base for a in actions
        )
        np.testing.assert_allclose(together, loop, atol=1e-12)
        for i, q in enumerate(Q):
            expected = (dense.mean_decorrelated if decorrelate else dense.mean_plain)(q, pairs)
            np.testing.assert_allclose(together[i], expected, atol=1e-12)


def test_actions_never_change_the_covariance():
    s, mu, sigma = _correlated_problem(seed=5)
    kmp = KMP().fit(s, mu, sigma)
    actions = spread_actions(0.6, [0.1, 0.2, 0.3], 5, 0.5, 0.05)
    for decorrelate in (False, True):
        mean_a, cov_a = kmp.predict(Q, actions, decorrelate=decorrelate)
        mean_0, cov_0 = kmp.predict(Q)
        np.testing.assert_array_equal(cov_a, cov_0)
        np.testing.assert_allclose(mean_a, kmp.predict_mean(Q, actions, decorrelate), atol=0)
        assert not np.allclose(mean_a, mean_0)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(3, 15),
    d=st.integers(1, 3),
    p=st.integers(1, 6),
    decorrelate=st.booleans(),
)
def test_property_random_actions_match_dense(seed, n, d, p, decorrelate):
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0, 1, n))
    mu = rng.normal(size=(n, d))
    sigma = random_spd(rng, n, d, scale=rng.uniform(1e-3, 1.0))
    kmp, dense = KMP().fit(s, mu, sigma), DenseKMP(s, mu, sigma)
    actions = [NullSpaceAction(rng.uniform(0, 1), rng.normal(size=d)) for _ in range(p)]
    pairs = [(a.s_hat, a.xi_hat) for a in actions]
    q = rng.uniform(0, 1, 3)
    mean = kmp.predict_mean(q, actions, decorrelate=decorrelate)
    for i in range(3):
        expected = (dense.mean_decorrelated if decorrelate else dense.mean_plain)(q[i], pairs)
        np.testing.assert_allclose(mean[i], expected, atol=1e-8 * (1 + np.abs(expected).max()))


# ---------------------------------------------------------------- spread_actions


def test_spread_actions_law_odd():
    actions = spread_actions(0.5, [0.0, 0.0, 1.0], 5, 0.7, 0.1)
    np.testing.assert_allclose([a.s_hat for a in actions], [0.3, 0.4, 0.5, 0.6, 0.7])
    mags = np.array([a.xi_hat[2] for a in actions])
    np.testing.assert_allclose(mags, np.exp(-0.7 * np.array([2, 1, 0, 1, 2])))
    assert all(a.xi_hat[0] == 0 and a.xi_hat[1] == 0 for a in actions)


def test_spread_actions_law_even_and_single():
    actions = spread_actions(0.5, [2.0], 2, 1.0, 0.1)
    np.testing.assert_allclose([a.s_hat for a in actions], [0.45, 0.55])
    np.testing.assert_allclose([a.xi_hat[0] for a in actions], 2 * np.exp(-0.5))
    (single,) = spread_actions(0.2, [1.0, 2.0], 1, 3.0, 0.1)
    assert single.s_hat == 0.2
    np.testing.assert_array_equal(single.xi_hat, [1.0, 2.0])


def test_spread_actions_clip_at_the_ends_keeps_every_action():
    actions = spread_actions(0.0, [1.0], 5, 0.5, 0.1)
    np.testing.assert_allclose([a.s_hat for a in actions], [0.0, 0.0, 0.0, 0.1, 0.2])
    assert len(actions) == 5
    actions = spread_actions(1.0, [1.0], 3, 0.5, 0.25)
    np.testing.assert_allclose([a.s_hat for a in actions], [0.75, 1.0, 1.0])


@pytest.mark.parametrize(
    "args, match",
    [
        ((0.5, [1.0], 0, 0.5, 0.1), "n_actions"),
        ((0.5, [1.0], 2.0, 0.5, 0.1), "n_actions"),
        ((0.5, [1.0], 3, -0.1, 0.1), "decay"),
        ((0.5, [1.0], 3, 0.5, 0.0), "spacing"),
        ((1.5, [1.0], 3, 0.5, 0.1), "s_hat"),
        ((0.5, [np.nan], 3, 0.5, 0.1), "xi_hat"),
    ],
)
def test_spread_actions_bad_input(args, match):
    with pytest.raises(InvalidInputError, match=match):
        spread_actions(*args)


# ---------------------------------------------------------------- NullSpaceAction


def test_action_is_frozen_and_copies_xi():
    xi = np.array([1.0, 2.0, 3.0])
    a = NullSpaceAction(0.5, xi)
    xi[0] = 99.0
    assert a.xi_hat[0] == 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.s_hat = 0.1
    with pytest.raises(ValueError):
        a.xi_hat[0] = 5.0


@pytest.mark.parametrize(
    "s_hat, xi, match",
    [
        (-0.1, [1.0], r"s_hat: expected a value in \[0, 1\]"),
        (float("nan"), [1.0], "s_hat"),
        (0.5, [[1.0, 2.0]], r"xi_hat: expected shape \(D,\)"),
        (0.5, [], "xi_hat"),
        (0.5, [1.0, np.inf], "xi_hat: expected finite"),
    ],
)
def test_action_validation(s_hat, xi, match):
    with pytest.raises(InvalidInputError, match=match):
        NullSpaceAction(s_hat, xi)


def test_predict_rejects_bad_actions():
    kmp = KMP().fit(*_correlated_problem()[:3])
    with pytest.raises(InvalidInputError, match=r"xi_hat of shape \(3,\)"):
        kmp.predict_mean([0.5], [NullSpaceAction(0.5, [1.0, 2.0])])
    with pytest.raises(InvalidInputError, match="NullSpaceAction"):
        kmp.predict([0.5], [(0.5, np.zeros(3))])


def test_query_cache_paths_agree_with_dense():
    """Q ≤ N (cached k*Ψ) and Q > N (Ψ mat-vec) routes, repeated and in-place-mutated queries."""
    s, mu, sigma = _correlated_problem(seed=6, n=8)
    kmp, dense = KMP().fit(s, mu, sigma), DenseKMP(s, mu, sigma)
    actions = spread_actions(0.55, [0.1, -0.2, 0.05], 3, 0.5, 0.1)
    pairs = [(a.s_hat, a.xi_hat) for a in actions]
    for q in (np.linspace(0, 1, 5), np.linspace(0, 1, 23)):
        for _ in range(2):  # the second call is served from the query cache
            mean = kmp.predict_mean(q, actions)
            for i, qi in enumerate(q):
                np.testing.assert_allclose(mean[i], dense.mean_decorrelated(qi, pairs), atol=1e-12)
    q = np.linspace(0, 1, 5)
    first = kmp.predict_mean(q, actions)
    q[2] = 0.9  # the caller mutates its array in place: no stale cached result
    np.testing.assert_allclose(
        kmp.predict_mean(q, actions)[2], dense.mean_decorrelated(0.9, pairs), atol=1e-12
    )
    assert not np.allclose(first[2], kmp.predict_mean(q, actions)[2])
    # Returned arrays are the caller's to modify.
    out = kmp.predict_mean(q)
    out[:] = 0.0
    assert np.abs(kmp.predict_mean(q)).max() > 0


def test_projector_at_its_own_input_is_the_covariance_over_alpha():
    """For λ1 = λ2, P(ŝ, ŝ) = k** − k*ΨK̂ with K̂ = k*ᵀ, i.e. exactly D[ξ(ŝ)] / α (eq 2)."""
    s, mu, sigma = _correlated_problem(seed=7)
    kmp = KMP(lambda1=0.4, lambda2=0.4, alpha=0.6).fit(s, mu, sigma)
    q = np.array([0.0, 0.33, 0.9])
    _, cov = kmp.predict(q)
    for i, qi in enumerate(q):
        np.testing.assert_allclose(kmp.projector([qi], qi)[0], cov[i] / 0.6, atol=1e-12)


def test_decorrelated_actions_stay_accurate_where_sigma_is_tiny():
    """Where the demonstrations agree, Σn ~ 1e-8 m² makes K + λΣ ill-conditioned (~1e8) and
    each projector entry a difference of two O(1) terms that agree to ~1e-8. Against the
    push-through form, free of that cancellation: for diagonal Σn every axis is its own KMP
    and, for actions at reference inputs s_j, K̂ = K e_j gives
    P_a(s_i, s_j) = λσ_aj δ_ij − λσ_ai [(K + λΣ_a)⁻¹]_ij λσ_aj."""
    n, lam = 100, 0.25
    s = np.linspace(0, 1, n)
    mu = np.stack([0.3 * s, 0.1 * np.sin(3 * s), 0.2 * s**2], axis=1)
    var = np.stack([np.geomspace(1e-5, 1e-8, n), np.geomspace(1e-6, 1e-8, n),
                    np.full(n, 1e-8)], axis=1)  # (N, D): softest at the start, as the demos
    kmp = KMP(lambda1=lam).fit(s, mu, var[:, :, None] * np.eye(3))
    j = np.arange(80, 100)  # a stroke over the stiff end
    rng = np.random.default_rng(3)
    xi = rng.uniform(0.01, 0.02, size=(len(j), 3)) / (lam * var[j])  # bends by ~cm
    actions = [NullSpaceAction(float(s[k]), x) for k, x in zip(j, xi, strict=True)]
    moved = kmp.predict_mean(s, actions) - kmp.predict_mean(s)
    k = kmp.kernel(s)
    expected = np.empty((n, 3))
    for a in range(3):
        noise = lam * var[:, a]
        inv_cols = np.linalg.solve(k + np.diag(noise), np.eye(n)[:, j])  # (N, |j|)
        p = -noise[:, None] * inv_cols * noise[j][None, :]
        p[j, np.arange(len(j))] += noise[j]
        expected[:, a] = p @ xi[:, a]
    assert np.abs(expected).max() > 5e-3  # a bend a person sees
    np.testing.assert_allclose(moved, expected, atol=1e-5 * np.abs(expected).max())
    twice = np.concatenate([s, s])  # more queries than reference points: the uncached solve
    moved_twice = kmp.predict_mean(twice, actions) - kmp.predict_mean(twice)
    np.testing.assert_allclose(moved_twice[n:], expected, atol=1e-5 * np.abs(expected).max())
    # The projector (a solve against its kernel column) agrees with it too.
    proj = np.diagonal(kmp.projector(s, s[j]), axis1=2, axis2=3)  # (N, |j|, D)
    np.testing.assert_allclose(np.einsum("qpd,pd->qd", proj, xi), expected,
                               atol=1e-5 * np.abs(expected).max())
