"""The one-point and batch paths of GeneralizedCylinder.contains() make one decision on the end
planes (issue 31 item 3): points on or a hair off an end plane of a tube with a bent end (a
corrected SCT's, or the lift's top where the demonstrations stop), including the points
project() clamps onto a cap, are judged alike by both paths and whatever block they are in.

On such an end the plane before the last one is crossed by the cap, so a point on the cap can
be behind both last planes by a rounding error: the sign of F = (p − μ)·t decides which places
the point has, so one point and a block must compute F alike (they share one compiled search;
tests/test_place.py checks that search against an independent one). Random points in space
never hit a plane exactly; these are built on it."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sct_sim.constraints import GeneralizedCylinder

SETTINGS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def bent_tubes(draw):
    """A tube 5-30 points long, roughly straight, whose first and last 1-3 steps turn hard or
    nearly stop; somewhere in the workspace (world coordinates of order 1 m)."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 30))
    steps = rng.normal(0.0, 0.002, (n - 1, 3)) + np.array([0.01, 0.0, 0.0])
    k = int(rng.integers(1, 4))
    for ends in (slice(None, k), slice(-k, None)):
        steps[ends] = rng.normal(0.0, 1.0, (k, 3)) * rng.choice([0.0005, 0.005, 0.01])
    means = np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)]) + rng.uniform(-1, 1, 3)
    covs = np.array([np.diag(rng.uniform(1e-6, 4e-4, 3)) for _ in range(n)])
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=float(rng.uniform(1.0, 5.0)))
    return gc, rng


def _end_plane_points(gc: GeneralizedCylinder, rng: np.random.Generator, end: int):
    """Points on end plane ``end`` out to 1.5 times its section and the same a hair (1e-12 m)
    off it; and points around the end projected (most land on the cap or its rim)."""
    e1, e2 = gc.frames[end]
    r = 1.5 * gc.semi_axes[end].max()
    ab = rng.uniform(-r, r, (200, 2))
    on = gc.centers[end] + ab[:, :1] * e1 + ab[:, 1:] * e2
    off = on + rng.normal(0.0, 1e-12, (200, 1)) * gc.tangents[end]
    around = gc.centers[end] + rng.normal(0.0, r, (200, 3))
    return np.concatenate([on, off]), gc.project(around)


def _judged_alike(gc: GeneralizedCylinder, p: np.ndarray, tol: float, block: int) -> None:
    batch = gc.contains(p, tol=tol)
    one = np.array([gc.contains(q, tol=tol) for q in p])
    np.testing.assert_array_equal(batch, one)
    blocks = np.concatenate([gc.contains(p[i : i + block], tol=tol)
                             for i in range(0, len(p), block)])
    np.testing.assert_array_equal(blocks, batch)


@SETTINGS
@given(bent_tubes(), st.integers(1, 700))
def test_one_point_and_batch_agree_on_end_planes(tube, block):
    """Also with no tolerance at all: a point on the plane is then inside only if F is 0
    exactly, so F itself must be the same. Projected points lie on the section's boundary
    too, where rounding in the section decides at tol = 0: they are judged at the default
    tolerance, the one project() guarantees."""
    gc, rng = tube
    for end in (0, -1):
        planar, projected = _end_plane_points(gc, rng, end)
        for tol in (0.0, 1e-9):
            _judged_alike(gc, planar, tol, block)
        _judged_alike(gc, projected, 1e-9, block)
        assert gc.contains(projected).all()
