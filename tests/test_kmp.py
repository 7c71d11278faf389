"""KMP mean (1), covariance (2) and via-points, against the dense formulas of _kmp_dense."""

import numpy as np
import pytest
from _kmp_dense import DenseKMP, matern52, random_spd
from hypothesis import given, settings
from hypothesis import strategies as st

from sct_sim.errors import InvalidInputError, NotFittedError
from sct_sim.learning import KMP, RBF, Matern, NullSpaceAction


def _problem(seed=0, n=15, d=3):
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n)
    mu = rng.normal(size=(n, d))
    return s, mu, random_spd(rng, n, d)


def test_mean_and_covariance_match_dense_formulas():
    s, mu, sigma = _problem()
    kmp = KMP(lambda1=0.25, lambda2=0.6, alpha=0.75).fit(s, mu, sigma)
    dense = DenseKMP(s, mu, sigma, lam1=0.25, lam2=0.6, alpha=0.75)
    q = np.array([0.0, 0.13, 0.5, 0.77, 1.0])
    mean, cov = kmp.predict(q)
    assert mean.shape == (5, 3) and cov.shape == (5, 3, 3)
    for i, qi in enumerate(q):
        np.testing.assert_allclose(mean[i], dense.mean(qi), atol=1e-10)
        np.testing.assert_allclose(cov[i], dense.cov(qi), atol=1e-12)
    np.testing.assert_allclose(kmp.predict_mean(q), mean, atol=0)


def test_paper_defaults():
    kmp = KMP()
    assert kmp.kernel == Matern(nu=2.5, length_scale=0.2)
    assert (kmp.lambda1, kmp.lambda2, kmp.alpha) == (0.25, 0.25, 0.75)


@pytest.mark.parametrize("l", [0.05, 0.3])
def test_other_kernels_match_dense(l):
    s, mu, sigma = _problem(seed=1, n=10, d=2)
    for kernel, kern in [
        (RBF(l), lambda a, b: np.exp(-0.5 * np.subtract.outer(a, b) ** 2 / l**2)),
        (Matern(2.5, l), lambda a, b: matern52(a, b, l)),
    ]:
        kmp = KMP(kernel=kernel).fit(s, mu, sigma)
        dense = DenseKMP(s, mu, sigma, kern=kern)
        mean, cov = kmp.predict([0.42])
        np.testing.assert_allclose(mean[0], dense.mean(0.42), atol=1e-10)
        np.testing.assert_allclose(cov[0], dense.cov(0.42), atol=1e-10)


def test_far_from_data_mean_to_zero_cov_to_alpha_identity():
    rng = np.random.default_rng(2)
    s = np.linspace(0, 0.3, 12)  # data only on part of [0, 1]
    mu = rng.normal(size=(12, 3)) + 5.0
    kmp = KMP(kernel=Matern(2.5, 0.02), alpha=0.75).fit(s, mu, random_spd(rng, 12, 3))
    mean, cov = kmp.predict([1.0])
    np.testing.assert_allclose(mean[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(cov[0], 0.75 * np.eye(3), atol=1e-9)


def test_tiny_sigma_interpolates_the_reference_means():
    s, mu, _ = _problem(seed=3, n=20)
    sigma = np.broadcast_to(1e-10 * np.eye(3), (20, 3, 3))
    kmp = KMP(lambda1=1e-3).fit(s, mu, sigma)
    mean, cov = kmp.predict(s)
    np.testing.assert_allclose(mean, mu, atol=1e-6)
    # The same tiny Σ makes the covariance collapse at the reference inputs.
    assert np.abs(cov).max() < 1e-6


def test_covariance_symmetric_psd_and_below_prior():
    s, mu, sigma = _problem(seed=4)
    _, cov = KMP().fit(s, mu, sigma).predict(np.linspace(0, 1, 33))
    np.testing.assert_array_equal(cov, cov.transpose(0, 2, 1))
    ev = np.linalg.eigvalsh(cov)
    assert ev.min() > -1e-12 and ev.max() <= 0.75 + 1e-12


def test_fit_returns_self_and_predict_is_pure():
    s, mu, sigma = _problem(seed=5)
    kmp = KMP()
    assert kmp.fit(s, mu, sigma) is kmp
    np.testing.assert_array_equal(kmp.s_, s)
    np.testing.assert_array_equal(kmp.mu_, mu)
    np.testing.assert_array_equal(kmp.sigma_, sigma)
    assert kmp.psi_mu_.shape == (15, 3) and kmp.n_dims_ == 3
    first = kmp.predict([0.3, 0.6])
    again = kmp.predict([0.3, 0.6])
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(2, 12),
    d=st.integers(1, 3),
    lam1=st.floats(1e-3, 10.0),
    lam2=st.floats(1e-3, 10.0),
    l=st.floats(0.05, 1.0),
)
def test_property_random_problems_match_dense(seed, n, d, lam1, lam2, l):
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0, 1, n))
    mu = rng.normal(size=(n, d))
    sigma = random_spd(rng, n, d, scale=rng.uniform(1e-3, 1.0))
    kmp = KMP(kernel=Matern(2.5, l), lambda1=lam1, lambda2=lam2, alpha=0.5).fit(s, mu, sigma)
    dense = DenseKMP(s, mu, sigma, lam1, lam2, 0.5, kern=lambda a, b: matern52(a, b, l))
    q = rng.uniform(0, 1, 4)
    mean, cov = kmp.predict(q)
    for i in range(4):
        scale = 1 + np.abs(dense.mean(q[i])).max()
        np.testing.assert_allclose(mean[i], dense.mean(q[i]), atol=1e-7 * scale)
        np.testing.assert_allclose(cov[i], dense.cov(q[i]), atol=1e-7)


# ---------------------------------------------------------------- via-points


@pytest.mark.parametrize("mode", ["add", "replace"])
def test_via_point_passes_through_and_shrinks_covariance(mode):
    s, mu, sigma = _problem(seed=6, n=30)
    kmp = KMP().fit(s, mu, sigma)
    before = (kmp.s_.copy(), kmp.mu_.copy(), kmp.sigma_.copy())
    s_bar, mu_bar = 0.51, np.array([1.0, -2.0, 0.5])
    via = kmp.with_via_point(s_bar, mu_bar, 1e-9 * np.eye(3), mode=mode)
    assert via is not kmp and isinstance(via, KMP)
    assert via.s_.shape == ((31,) if mode == "add" else (30,))
    mean, cov = via.predict([s_bar])
    np.testing.assert_allclose(mean[0], mu_bar, atol=1e-5)
    _, cov0 = kmp.predict([s_bar])
    assert np.trace(cov[0]) < 0.01 * np.trace(cov0[0])
    # The original is unchanged.
    for a, b in zip(before, (kmp.s_, kmp.mu_, kmp.sigma_), strict=True):
        np.testing.assert_array_equal(a, b)


def test_via_point_add_matches_dense_on_augmented_reference():
    s, mu, sigma = _problem(seed=7, n=12)
    via = KMP().fit(s, mu, sigma).with_via_point(
        [0.2, 0.7], [[0, 0, 1], [1, 0, 0]], [0.01 * np.eye(3)] * 2, mode="add"
    )
    dense = DenseKMP(
        np.r_[s, 0.2, 0.7],
        np.r_[mu, [[0, 0, 1], [1, 0, 0]]],
        np.r_[sigma, [0.01 * np.eye(3)] * 2],
    )
    mean, cov = via.predict([0.33])
    np.testing.assert_allclose(mean[0], dense.mean(0.33), atol=1e-10)
    np.testing.assert_allclose(cov[0], dense.cov(0.33), atol=1e-12)


def test_via_point_replace_overwrites_the_nearest_point():
    s, mu, sigma = _problem(seed=8, n=11)  # s = 0, 0.1, ..., 1
    via = KMP().fit(s, mu, sigma).with_via_point(0.52, np.ones(3), np.eye(3), mode="replace")
    assert via.s_[5] == 0.52
    np.testing.assert_array_equal(via.mu_[5], 1.0)
    np.testing.assert_array_equal(np.delete(via.mu_, 5, 0), np.delete(mu, 5, 0))


def test_via_point_bad_inputs():
    s, mu, sigma = _problem(seed=9, n=11)
    kmp = KMP().fit(s, mu, sigma)
    with pytest.raises(InvalidInputError, match="mode"):
        kmp.with_via_point(0.5, np.zeros(3), np.eye(3), mode="insert")
    with pytest.raises(InvalidInputError, match="mu_bar"):
        kmp.with_via_point(0.5, np.zeros(2), np.eye(3))
    with pytest.raises(InvalidInputError, match="sigma_bar"):
        kmp.with_via_point(0.5, np.zeros(3), np.eye(2))
    with pytest.raises(InvalidInputError, match="s_bar"):
        kmp.with_via_point(1.5, np.zeros(3), np.eye(3))
    with pytest.raises(InvalidInputError, match="same one"):
        kmp.with_via_point([0.5, 0.51], np.zeros((2, 3)), [np.eye(3)] * 2, mode="replace")
    with pytest.raises(InvalidInputError, match="positive definite"):
        kmp.with_via_point(0.5, np.zeros(3), -np.eye(3))


# ---------------------------------------------------------------- bad input


def test_predict_before_fit():
    for call in (
        lambda k: k.predict([0.5]),
        lambda k: k.predict_mean([0.5]),
        lambda k: k.projector([0.5], 0.5),
        lambda k: k.with_via_point(0.5, np.zeros(3), np.eye(3)),
    ):
        with pytest.raises(NotFittedError, match="fit"):
            call(KMP())


def _bad_sigma_asym():
    _, _, sigma = _problem()
    sigma = sigma.copy()
    sigma[3, 0, 1] += 0.1
    return sigma


def _bad_sigma_indefinite():
    _, _, sigma = _problem()
    sigma = sigma.copy()
    sigma[4] = np.diag([1.0, -1.0, 1.0])
    return sigma


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda s, mu, sg: (s[:-1], mu, sg), r"mu: expected shape \(14, D\)"),
        (lambda s, mu, sg: (s, mu[:, :2], sg), r"sigma: expected shape \(15, 2, 2\)"),
        (lambda s, mu, sg: (s[None], mu, sg), "1-D"),
        (lambda s, mu, sg: (s + 0.5, mu, sg), r"s: expected values in \[0, 1\]"),
        (lambda s, mu, sg: (np.r_[np.nan, s[1:]], mu, sg), "s: expected finite"),
        (lambda s, mu, sg: (s, np.where(mu > 1, np.nan, mu), sg), "mu: expected finite"),
        (lambda s, mu, sg: (s, mu, sg * np.nan), "sigma: expected finite"),
        (lambda s, mu, sg: (s, mu, _bad_sigma_asym()), r"sigma\[3\]: expected a symmetric"),
        (lambda s, mu, sg: (s, mu, _bad_sigma_indefinite()), r"sigma\[4\]: expected a positive"),
    ],
)
def test_fit_bad_input(change, match):
    with pytest.raises(InvalidInputError, match=match):
        KMP().fit(*change(*_problem()))


@pytest.mark.parametrize(
    "kmp, match",
    [
        (KMP(lambda1=0.0), "lambda1"),
        (KMP(lambda2=-1.0), "lambda2"),
        (KMP(alpha=float("nan")), "alpha"),
        (KMP(kernel="matern"), "kernel"),
    ],
)
def test_fit_bad_hyper_parameters(kmp, match):
    with pytest.raises(InvalidInputError, match=match):
        kmp.fit(*_problem())


def test_predict_bad_queries():
    kmp = KMP().fit(*_problem())
    with pytest.raises(InvalidInputError, match=r"s_star: expected values in \[0, 1\]"):
        kmp.predict([0.5, 1.01])
    with pytest.raises(InvalidInputError, match="s_star: expected finite"):
        kmp.predict_mean([np.nan])
    with pytest.raises(InvalidInputError, match="s_star: expected a non-empty 1-D"):
        kmp.predict(np.zeros((2, 2)))


def test_repeated_queries_return_fresh_equal_arrays():
    kmp = KMP().fit(*_problem(seed=10))
    q = np.linspace(0, 1, 9)
    mean, cov = kmp.predict(q)
    mean[:] = 0.0
    cov[:] = 0.0
    mean2, cov2 = kmp.predict(q)  # served from the query cache
    dense = DenseKMP(*_problem(seed=10))
    np.testing.assert_allclose(mean2[4], dense.mean(q[4]), atol=1e-10)
    np.testing.assert_allclose(cov2[4], dense.cov(q[4]), atol=1e-12)
    mean3, cov3 = kmp.predict(q[:5])  # another grid replaces the cached one
    np.testing.assert_allclose(cov3, cov2[:5], atol=1e-14)
    np.testing.assert_allclose(mean3, mean2[:5], atol=1e-14)


def test_with_means_is_a_fresh_fit_bit_for_bit_and_leaves_the_original():
    s, mu, sigma = _problem(seed=4)
    q = np.linspace(0.0, 1.0, 20)
    kmp = KMP(lambda1=0.3, lambda2=0.5).fit(s, mu, sigma)
    before = kmp.predict(q)  # fills the query cache the new KMP shares
    other = mu + np.random.default_rng(5).normal(size=mu.shape)
    moved = kmp.with_means(other)
    fresh = KMP(lambda1=0.3, lambda2=0.5).fit(s, other, sigma)
    assert np.array_equal(moved.psi_mu_, fresh.psi_mu_)
    for a, b in zip(moved.predict(q), fresh.predict(q), strict=True):
        assert np.array_equal(a, b)
    action = [NullSpaceAction(0.4, np.array([0.01, -0.02, 0.0]))]
    assert np.array_equal(moved.predict_mean(q, action), fresh.predict_mean(q, action))
    assert np.array_equal(moved.predict([0.33])[0], fresh.predict([0.33])[0])  # another grid
    for a, b in zip(kmp.predict(q), before, strict=True):
        assert np.array_equal(a, b)
    with pytest.raises(InvalidInputError, match="mu"):
        kmp.with_means(other[:-1])
    with pytest.raises(InvalidInputError, match="mu"):
        kmp.with_means(np.full_like(other, np.nan))
