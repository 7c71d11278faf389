"""GMM→GMR reference distribution: known Gaussian conditional, mixture moments, floor."""

import numpy as np
import pytest
from scipy.stats import norm

from sct_sim.errors import InvalidInputError
from sct_sim.learning import gmr, reference_distribution
from sct_sim.learning.reference import REG_COVAR


def _conditional(mean, cov, s):
    """ξ | s for a joint Gaussian in (s, ξ)."""
    gain = cov[1:, 0] / cov[0, 0]
    return mean[1:] + np.outer(s - mean[0], gain), cov[1:, 1:] - np.outer(gain, cov[0, 1:])


def test_one_component_recovers_a_known_gaussian_conditional():
    rng = np.random.default_rng(0)
    mean = np.array([0.5, 1.0, 2.0, 3.0])
    a = rng.normal(size=(4, 4))
    cov = 0.05 * a @ a.T + np.diag([0.02, 0.1, 0.1, 0.1])
    x = rng.multivariate_normal(mean, cov, size=20_000)
    s_n, mu, sigma = reference_distribution(
        x[:, 0], x[:, 1:], n_points=7, n_components=1, cov_floor=0.0
    )
    np.testing.assert_allclose(s_n, np.linspace(0, 1, 7))
    # Exactly the conditional of the fitted (sample) Gaussian; sklearn adds reg_covar.
    mu_fit, sigma_fit = _conditional(x.mean(0), np.cov(x.T, bias=True) + REG_COVAR * np.eye(4),
                                     s_n)
    np.testing.assert_allclose(mu, mu_fit, atol=1e-8)
    np.testing.assert_allclose(sigma, np.broadcast_to(sigma_fit, (7, 3, 3)), atol=1e-8)
    # And close to the true conditional (sampling error only).
    mu_true, sigma_true = _conditional(mean, cov, s_n)
    np.testing.assert_allclose(mu, mu_true, atol=0.05)
    np.testing.assert_allclose(sigma, np.broadcast_to(sigma_true, (7, 3, 3)), atol=0.02)


def test_gmr_two_components_matches_a_pointwise_mixture_computation():
    weights = np.array([0.3, 0.7])
    means = np.array([[0.2, 0.0, 1.0], [0.8, 1.0, -1.0]])
    covs = np.array(
        [[[0.05, 0.02, 0.0], [0.02, 0.1, 0.01], [0.0, 0.01, 0.2]],
         [[0.03, -0.01, 0.01], [-0.01, 0.05, 0.0], [0.01, 0.0, 0.1]]]
    )
    s = np.linspace(0, 1, 9)
    mu, sigma = gmr(weights, means, covs, s)
    for n, sn in enumerate(s):
        h = np.array([w * norm.pdf(sn, m[0], np.sqrt(c[0, 0]))
                      for w, m, c in zip(weights, means, covs, strict=True)])
        h /= h.sum()
        ms, cs = [], []
        for m, c in zip(means, covs, strict=True):
            m_c, c_c = _conditional(m, c, np.array([sn]))
            ms.append(m_c[0])
            cs.append(c_c)
        m_mix = sum(hk * mk for hk, mk in zip(h, ms, strict=True))
        c_mix = sum(hk * (ck + np.outer(mk - m_mix, mk - m_mix))
                    for hk, mk, ck in zip(h, ms, cs, strict=True))
        np.testing.assert_allclose(mu[n], m_mix, atol=1e-12)
        np.testing.assert_allclose(sigma[n], c_mix, atol=1e-12)


def test_identical_demos_get_a_positive_definite_floor():
    s = np.linspace(0, 1, 50)
    demo = np.stack([s, 2 * s, 0.5 - s], axis=1)  # linear: the GMM has no spread to add
    xi = np.stack([demo] * 5)
    _, mu, sigma = reference_distribution(s, xi, n_points=20, cov_floor=1e-4)
    assert np.linalg.eigvalsh(sigma).min() >= 1e-4
    np.testing.assert_allclose(np.linalg.eigvalsh(sigma).max(), 1e-4, rtol=0.1)
    # Biased only by the GMM's reg_covar on the s variance.
    np.testing.assert_allclose(mu[:, 1], 2 * np.linspace(0, 1, 20), atol=1e-4)


def test_default_shapes_and_reproducibility():
    rng = np.random.default_rng(1)
    s = np.linspace(0, 1, 60)
    xi = np.stack([np.stack([s, np.sin(3 * s), s**2], 1) + 0.01 * rng.normal(size=(60, 3))
                   for _ in range(4)])
    first = reference_distribution(s, xi)
    second = reference_distribution(s, xi)
    assert [a.shape for a in first] == [(100,), (100, 3), (100, 3, 3)]
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.linalg.eigvalsh(first[2]).min() > 0


@pytest.mark.parametrize(
    "s, xi, kwargs, match",
    [
        (np.zeros(5), np.zeros(5), {}, "xi: expected shape"),
        (np.zeros(4), np.zeros((2, 5, 3)), {}, "broadcastable"),
        (np.zeros(5), np.full((5, 3), np.nan), {}, "finite"),
        (np.zeros(5), np.zeros((5, 3)), {"n_components": 6}, "n_components"),
        (np.zeros(5), np.zeros((5, 3)), {"n_points": 0}, "n_points"),
        (np.zeros(5), np.zeros((5, 3)), {"cov_floor": -1.0}, "cov_floor"),
    ],
)
def test_bad_input(s, xi, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        reference_distribution(s, xi, **kwargs)
