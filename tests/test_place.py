"""A point's place along the cylinder (the compiled search of ``sct_sim.constraints.sweep``)
against an independent block search (tests/_place_reference.py), on the points where the tie
rules decide: on section planes, at the vertices, on and beyond the end planes; and far or
malformed queries."""

import numpy as np
import pytest
from _place_reference import places as reference_places
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_end_planes import bent_tubes
from test_projection import N_STD, near_points, smooth_cylinder

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.constraints.cylinder import MAX_COORDINATE_M
from sct_sim.constraints.sweep import place
from sct_sim.errors import InvalidInputError

SETTINGS = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _probe_points(gc: GeneralizedCylinder, rng: np.random.Generator) -> np.ndarray:
    """Points where several candidates can be equally near: on every section plane (out to
    three times its section), at every vertex and midpoint, around and far from the tube,
    beyond both ends, and those projected onto the end caps (on the last plane to rounding,
    where a bent end's segment root and the end itself give the same centre)."""
    c, (e1, e2) = gc.centers, gc.frames.transpose(1, 0, 2)
    r = gc.semi_axes.max()
    ab = rng.uniform(-3.0 * r, 3.0 * r, (2, len(c), 2))
    on_planes = [c + ab[i, :, :1] * e1 + ab[i, :, 1:] * e2 for i in range(2)]
    mid = 0.5 * (c[:-1] + c[1:])
    around = c[rng.integers(0, len(c), 200)] + rng.normal(0.0, 2.0 * r, (200, 3))
    far = c[rng.integers(0, len(c), 50)] + rng.normal(0.0, 30.0 * r, (50, 3))
    ends = [c[e] + s * rng.uniform(0.0, 3.0 * r, (30, 1)) * gc.tangents[e]
            + rng.normal(0.0, r, (30, 3)) for e, s in ((0, -1.0), (-1, 1.0))]  # fmt: skip
    capped = [gc.project(c[e] + rng.normal(0.0, 2.0 * r, (100, 3))) for e in (0, -1)]
    return np.concatenate([*on_planes, c, mid, around, far, *ends, *capped])


def _assert_places_agree(gc: GeneralizedCylinder, p: np.ndarray) -> None:
    planes, segments = gc._planes.planes, gc._planes.segments
    got = np.array([place(planes, segments, *q) for q in p.tolist()])
    j, u, shift = reference_places(gc.centers, gc.tangents, p)
    np.testing.assert_array_equal(got[:, 0], j)
    np.testing.assert_array_equal(got[:, 1], u)
    np.testing.assert_array_equal(got[:, 2], shift)
    # closest() reports the same place, for one point and for a block.
    n1 = len(gc.centers) - 1
    np.testing.assert_array_equal(gc.closest(p)[0], (j + u) / n1)
    np.testing.assert_array_equal([gc.closest(q)[0] for q in p[::7]], ((j + u) / n1)[::7])


@SETTINGS
@given(bent_tubes())
def test_places_on_tubes_with_bent_ends_are_the_independent_searchs(tube):
    gc, rng = tube
    _assert_places_agree(gc, _probe_points(gc, rng))


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(2, 80))
def test_places_on_smooth_tubes_are_the_independent_searchs(seed, n):
    means, covs = smooth_cylinder(seed, n)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    rng = np.random.default_rng(seed)
    _assert_places_agree(gc, np.concatenate([_probe_points(gc, rng),
                                             near_points(means, covs, rng, 200)]))  # fmt: skip


def test_a_point_in_two_planes_at_one_distance_takes_the_lower_segment():
    """A half circle around the origin: the origin lies in every section plane, each centre
    exactly 1 m away (the circle's points are exact on the axes). Of the tying segments the
    place is the lowest one the signs of F pick, as the reference says."""
    angle = np.linspace(0.0, np.pi, 3)  # (1, 0), (0, 1), (-1, 0): exact
    centers = np.stack([np.round(np.cos(angle)), np.round(np.sin(angle)), np.zeros(3)], axis=1)
    covs = np.array([np.eye(3) * 1e-3] * 3)
    gc = GeneralizedCylinder.from_distribution(centers, covs)
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.01]])
    _assert_places_agree(gc, p)


def test_queries_far_beyond_any_reach_are_refused_in_one_line():
    line = np.stack([np.linspace(0, 0.3, 20), np.zeros(20), np.zeros(20)], 1)
    gc = GeneralizedCylinder.from_distribution(line, np.tile(np.eye(3) * 1e-4, (20, 1, 1)))
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (20, 1))
    for bad in ([1e155, 0.0, 0.0], [0.0, -2e6, 0.0], [np.nan, 0.0, 0.0], [0.0, 0.0, np.inf]):
        p = np.array(bad)
        for query in (gc.project, gc.contains, gc.closest, lambda q: gc.orientation(q, quats)):
            with pytest.raises(InvalidInputError, match=r"^p: expected finite coordinates within"):
                query(p)
            with pytest.raises(InvalidInputError, match="expected finite coordinates within"):
                query(np.stack([np.zeros(3), p]))
    for query in (gc.project, gc.contains, gc.closest):
        with pytest.raises(InvalidInputError, match=r"^p: expected numbers, got could not convert"):
            query([[0.0, 0.1, "a"]])
    with pytest.raises(InvalidInputError, match=r"^quaternions: expected numbers"):
        gc.orientation(np.zeros(3), [["x"] * 4] * 20)
    # Up to the limit every projection is admissible.
    rng = np.random.default_rng(5)
    p = rng.normal(size=(3000, 3))
    p *= 0.999 * MAX_COORDINATE_M * rng.uniform(1e-6, 1.0, (3000, 1))
    p /= np.abs(p).max(1, keepdims=True)
    assert gc.contains(gc.project(p)).all()
    assert all(gc.contains(gc.project(q)) for q in p[:300])


def test_a_cylinder_sent_through_an_object_store_gets_writable_arrays():
    """Ray hands arrays back read-only; the compiled searches would compile a second version of
    every function for them, so unpickling makes the packed geometry writable again."""
    import pickle

    line = np.stack([np.linspace(0, 0.3, 20), np.zeros(20), np.zeros(20)], 1)
    gc = GeneralizedCylinder.from_distribution(line, np.tile(np.eye(3) * 1e-4, (20, 1, 1)))
    state = pickle.loads(pickle.dumps(gc._planes.__dict__))
    for value in state.values():
        value.flags.writeable = False
    planes = type(gc._planes).__new__(type(gc._planes))
    planes.__setstate__(state)
    assert planes.planes.flags.writeable and planes.segments.flags.writeable
    np.testing.assert_array_equal(planes.planes, gc._planes.planes)
    copy = pickle.loads(pickle.dumps(gc))
    np.testing.assert_array_equal(copy.project(line + 0.05), gc.project(line + 0.05))
