"""Kernels (docs/design.md §3.2): closed forms, k(s, s) = 1, symmetry, positive
semi-definiteness."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sct_sim.errors import InvalidInputError
from sct_sim.learning import RBF, Matern

A = np.array([0.0, 0.1, 0.35, 0.9])
B = np.array([0.05, 0.5, 1.0])


def _r(l):
    return np.abs(A[:, None] - B[None, :]) / l


def test_matern52_closed_form():
    l = 0.2
    r = np.abs(A[:, None] - B[None, :])
    expected = (1 + np.sqrt(5) * r / l + 5 * r**2 / (3 * l**2)) * np.exp(-np.sqrt(5) * r / l)
    np.testing.assert_allclose(Matern(nu=2.5, length_scale=l)(A, B), expected, rtol=1e-14)


def test_matern12_and_32_and_rbf_closed_forms():
    l = 0.3
    r = _r(l)
    np.testing.assert_allclose(Matern(nu=0.5, length_scale=l)(A, B), np.exp(-r), rtol=1e-14)
    np.testing.assert_allclose(
        Matern(nu=1.5, length_scale=l)(A, B),
        (1 + np.sqrt(3) * r) * np.exp(-np.sqrt(3) * r),
        rtol=1e-14,
    )
    np.testing.assert_allclose(RBF(length_scale=l)(A, B), np.exp(-0.5 * r**2), rtol=1e-14)


def test_defaults_are_the_papers():
    k = Matern()
    assert (k.nu, k.length_scale) == (2.5, 0.2)
    assert Matern(1.5, 0.3) == Matern(nu=1.5, length_scale=0.3)


def test_known_value():
    # r = l: (1 + √5 + 5/3) e^{−√5}
    assert Matern(2.5, 0.2)([0.0], [0.2])[0, 0] == pytest.approx(
        (1 + np.sqrt(5) + 5 / 3) * np.exp(-np.sqrt(5)), rel=1e-13
    )


@pytest.mark.parametrize("kernel", [Matern(0.5, 0.1), Matern(1.5, 0.1), Matern(), RBF(0.1)])
def test_unit_diagonal_shape_and_decay(kernel):
    g = kernel(A)
    assert g.shape == (4, 4)
    np.testing.assert_array_equal(np.diag(g), 1.0)
    assert kernel(A, B).shape == (3 + 1, 3)
    assert kernel(0.0, [0.0])[0, 0] == 1.0
    # Monotone decay with distance.
    row = kernel([0.0], np.linspace(0, 1, 50))[0]
    assert np.all(np.diff(row) < 0)


finite_inputs = arrays(
    float, st.integers(1, 30), elements=st.floats(0, 1, allow_nan=False, allow_infinity=False)
)


@settings(max_examples=40, deadline=None)
@given(x=finite_inputs, l=st.floats(0.01, 2.0), which=st.integers(0, 3))
def test_gram_symmetric_positive_semidefinite(x, l, which):
    kernel = [Matern(0.5, l), Matern(1.5, l), Matern(2.5, l), RBF(l)][which]
    g = kernel(x)
    np.testing.assert_allclose(g, g.T, atol=0, rtol=0)
    assert np.linalg.eigvalsh(g).min() > -1e-9 * len(x)
    assert np.all((g >= 0) & (g <= 1))


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Matern(nu=2.0), "nu"),
        (lambda: Matern(length_scale=0.0), "length_scale"),
        (lambda: RBF(length_scale=-1.0), "length_scale"),
        (lambda: RBF(length_scale=float("nan")), "length_scale"),
    ],
)
def test_bad_hyper_parameters(make, match):
    with pytest.raises(InvalidInputError, match=match):
        make()


def test_bad_inputs():
    k = Matern()
    with pytest.raises(InvalidInputError, match="1-D"):
        k(np.zeros((2, 2)))
    with pytest.raises(InvalidInputError, match="finite"):
        k([0.0, np.nan])
