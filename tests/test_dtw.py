"""DTW alignment (paper §IV-A): optimality against a plain DP, warped copies, index maps."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sct_sim.errors import InvalidInputError
from sct_sim.learning import AlignedDemos, align_demos, dtw_path


def _curve(t):
    return np.stack([np.sin(3 * t), t**2, np.cos(2 * t)], axis=1)


def _dp_cost(a, b):
    """Textbook O(nm) double loop."""
    c = np.linalg.norm(a[:, None] - b[None], axis=-1)
    acc = np.full((len(a) + 1, len(b) + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(len(a)):
        for j in range(len(b)):
            acc[i + 1, j + 1] = c[i, j] + min(acc[i, j], acc[i, j + 1], acc[i + 1, j])
    return acc[-1, -1]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 15), m=st.integers(1, 15))
def test_path_is_optimal_monotone_and_complete(seed, n, m):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
    i, j = dtw_path(a, b)
    assert (i[0], j[0]) == (0, 0) and (i[-1], j[-1]) == (n - 1, m - 1)
    steps = np.stack([np.diff(i), np.diff(j)], axis=1)
    assert all(tuple(st_) in {(1, 0), (0, 1), (1, 1)} for st_ in steps)
    cost = np.linalg.norm(a[i] - b[j], axis=1).sum()
    assert cost == pytest.approx(_dp_cost(a, b), rel=1e-12, abs=1e-12)


def test_identical_sequences_map_one_to_one():
    x = _curve(np.linspace(0, 1, 40))
    i, j = dtw_path(x, x)
    np.testing.assert_array_equal(i, np.arange(40))
    np.testing.assert_array_equal(j, np.arange(40))


def test_time_warped_copy_aligns_back_onto_the_original():
    t = np.linspace(0, 1, 150)
    original = _curve(t)
    tau = np.linspace(0, 1, 230)
    warp = tau**1.6  # slow start, fast end
    warped = _curve(warp)
    out = align_demos([original, warped], n_samples=100, reference=0)
    assert isinstance(out, AlignedDemos)
    np.testing.assert_allclose(out.s, np.linspace(0, 1, 100))
    assert out.positions.shape == (2, 100, 3)
    # The reference is only resampled (linear interpolation between its samples).
    np.testing.assert_allclose(out.positions[0], _curve(out.s), atol=1e-3)
    np.testing.assert_allclose(out.positions[1], out.positions[0], atol=0.01)
    # Without alignment the same copy is far off.
    naive = warped[np.round(np.linspace(0, 229, 100)).astype(int)]
    assert np.abs(naive - out.positions[0]).max() > 0.2
    # The index map of the copy inverts the warp: tau(idx) ** 1.6 ≈ s.
    np.testing.assert_allclose((out.index_maps[1] / 229) ** 1.6, out.s, atol=0.01)


def test_default_reference_is_the_median_length_demo():
    t = np.linspace(0, 1, 300)
    demos = [_curve(t)[::k] for k in (1, 3, 2)]  # lengths 300, 100, 150
    out = align_demos(demos, n_samples=50)
    assert out.reference == 2
    np.testing.assert_allclose(out.index_maps[2], np.linspace(0, 149, 50), rtol=1e-14)
    for h, x in enumerate(demos):
        assert out.index_maps[h][0] == 0 and out.index_maps[h][-1] == len(x) - 1
        assert np.all(np.diff(out.index_maps[h]) >= 0)


def test_warp_carries_extra_arrays_through_the_same_path():
    t = np.linspace(0, 1, 80)
    demos = [_curve(t), _curve(np.linspace(0, 1, 120) ** 1.3)]
    out = align_demos(demos, n_samples=60)
    for h, x in enumerate(demos):
        np.testing.assert_allclose(out.warp(h, x), out.positions[h], atol=1e-12)
    # Nearest-sample mode returns rows of the input untouched (e.g. unit quaternions).
    rng = np.random.default_rng(0)
    quats = rng.normal(size=(120, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    carried = out.warp(1, quats, interpolate=False)
    assert carried.shape == (60, 4)
    assert all(np.any(np.all(quats == row, axis=1)) for row in carried)
    np.testing.assert_allclose(out.warp(1, np.arange(120.0)), out.index_maps[1], atol=1e-12)
    with pytest.raises(InvalidInputError, match="rows"):
        out.warp(1, quats[:50])


@pytest.mark.parametrize(
    "demos, kwargs, match",
    [
        ([np.zeros((5, 3))], {}, "at least 2"),
        ([np.zeros((5, 3)), np.zeros((6, 2))], {}, r"demos\[1\]"),
        ([np.zeros((5, 3)), np.zeros((1, 3))], {}, r"demos\[1\]"),
        ([np.zeros(5), np.zeros(5)], {}, r"demos\[0\]"),
        ([np.zeros((5, 3)), np.full((6, 3), np.nan)], {}, "finite"),
        ([np.zeros((5, 3))] * 2, {"n_samples": 1}, "n_samples"),
        ([np.zeros((5, 3))] * 2, {"reference": 2}, "reference"),
    ],
)
def test_bad_input(demos, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        align_demos(demos, **kwargs)
