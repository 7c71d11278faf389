"""Projection onto the generalized cylinder (docs/design.md §3.10), as properties.

Every check is computed here from the means and covariances (ellipsoid equation, plane through
μ_i ⟂ t_i, brute-force distances) or is a property of the map (identity inside, idempotence,
continuity); none reuses the implementation's interpolation.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sct_sim.constraints import GeneralizedCylinder, closest_on_ellipse, closest_on_ellipses

N_STD = 5.0
SETTINGS = settings(max_examples=25, deadline=None)


def smooth_cylinder(seed: int, n: int = 60):
    """A random gently curved directrix with smoothly varying correlated covariances."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, n)
    basis = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    length = rng.uniform(0.3, 0.6)
    amp = rng.uniform(0.0, 0.3, size=2) / np.array([1.0, 4.0])
    omega = rng.uniform(0.5, 2.0)
    local = np.stack(
        [length * s, amp[0] * np.sin(omega * s) / omega**2 * 2.0, amp[1] * s**2], axis=1
    )
    means = local @ basis.T + rng.normal(size=3)
    l0 = np.tril(rng.normal(size=(3, 3)), -1) * 0.3 + np.diag(rng.uniform(0.5, 1.0, 3))
    l1 = np.tril(rng.normal(size=(3, 3)), -1) * 0.3 + np.diag(rng.uniform(0.5, 1.0, 3))
    scale = rng.uniform(0.001, 0.004)
    chol = scale * ((1.0 - s)[:, None, None] * l0 + s[:, None, None] * l1)
    covs = chol @ chol.transpose(0, 2, 1)
    return means, covs


def tangents_of(means):
    """Independent tangent: bisector of the normalized neighbouring segments."""
    seg = np.diff(means, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    t = np.concatenate([seg[:1], seg[:-1] + seg[1:], seg[-1:]])
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def plane_basis(t):
    a = np.eye(3)[np.argmin(np.abs(t))]
    e1 = np.cross(t, a)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(t, e1)])


def mahalanobis2(x, mu, cov):
    d = x - mu
    return float(d @ np.linalg.solve(cov, d))


def near_points(means, covs, rng, k):
    """Points around the tube, between and beyond the end planes."""
    idx = rng.integers(0, len(means), k)
    radius = np.sqrt(np.linalg.eigvalsh(covs[idx])[:, -1]) * N_STD
    return means[idx] + rng.normal(size=(k, 3)) * radius[:, None] * rng.uniform(0.1, 2.5, (k, 1))


# ---------------------------------------------------------------------------- 2-D ellipse


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_ellipse_closest_point_is_exact(seed):
    rng = np.random.default_rng(seed)
    m = rng.normal(size=(2, 2))
    q = m @ m.T + np.diag(rng.uniform(0.01, 1.0, 2)) * rng.uniform(0.1, 100.0)
    theta = np.linspace(0.0, 2.0 * np.pi, 200_000, endpoint=False)
    w = np.stack([np.cos(theta), np.sin(theta)], 1)
    boundary = w / np.sqrt(np.einsum("ka,ab,kb->k", w, q, w))[:, None]
    scale = np.abs(boundary).max()
    for _ in range(10):
        y = rng.normal(size=2) * scale * rng.uniform(0.5, 5.0)
        if y @ q @ y <= 1.0:
            continue
        x = np.array(closest_on_ellipse(q[0, 0], q[0, 1], q[1, 1], *y))
        assert x @ q @ x == pytest.approx(1.0, abs=1e-12)
        # First-order optimality: y − x is along the outward normal Q x.
        normal = q @ x
        r = y - x
        cross = abs(r[0] * normal[1] - r[1] * normal[0])
        assert cross <= 1e-9 * np.linalg.norm(r) * np.linalg.norm(normal)
        assert r @ normal > 0.0
        # Global optimality against a dense boundary sampling.
        brute = np.linalg.norm(boundary - y, axis=1).min()
        assert np.linalg.norm(r) <= brute + 1e-12
        assert brute - np.linalg.norm(r) <= 1e-6 * scale
        batch = closest_on_ellipses(q[None], y[None])[0]
        np.testing.assert_allclose(batch, x, rtol=0, atol=1e-13 * scale)


def test_ellipse_on_axis_limit():
    # Circle of radius 2 and a point on an axis: the answer is the radial scaling.
    q = np.eye(2) / 4.0
    close = {"rtol": 0, "atol": 1e-14}
    np.testing.assert_allclose(closest_on_ellipse(0.25, 0.0, 0.25, 3.0, 4.0), (1.2, 1.6), **close)
    # Axis-aligned ellipse (a = 3, b = 1), points beyond the ends of the axes.
    np.testing.assert_allclose(closest_on_ellipse(1 / 9, 0.0, 1.0, 5.0, 0.0), (3, 0), **close)
    np.testing.assert_allclose(closest_on_ellipse(1 / 9, 0.0, 1.0, 0.0, -2.0), (0, -1), **close)
    np.testing.assert_allclose(
        closest_on_ellipses(q[None], np.array([[0.0, -5.0]])), [[0, -2]], **close
    )
    # Off the axes of an elongated ellipse (a = 3, b = 1) radial scaling would be wrong: the
    # exact answer satisfies the normal condition.
    x = np.array(closest_on_ellipse(1 / 9, 0.0, 1.0, 4.0, 0.5))
    assert x[0] ** 2 / 9 + x[1] ** 2 == pytest.approx(1.0, abs=1e-14)
    r, normal = np.array([4.0, 0.5]) - x, np.array([x[0] / 9, x[1]])
    assert abs(r[0] * normal[1] - r[1] * normal[0]) < 1e-14


# ---------------------------------------------------------------------------- cylinder


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(2, 100))
def test_inside_unchanged_outside_on_boundary_idempotent(seed, n):
    means, covs = smooth_cylinder(seed, n)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    rng = np.random.default_rng(seed + 1)
    p = near_points(means, covs, rng, 300)
    proj = gc.project(p)
    inside = gc.contains(p, tol=0.0)
    assert inside.any() and (~inside).any()
    np.testing.assert_array_equal(proj[inside], p[inside])
    # Idempotent, and every result is admissible.
    np.testing.assert_allclose(gc.project(proj), proj, rtol=0, atol=1e-12)
    assert gc.contains(proj).all()
    # Outside points land on the boundary: just past the result towards p is outside, just
    # before it is inside (1e-6 m steps; the tube is millimetres to centimetres wide).
    out = ~inside
    step = p[out] - proj[out]
    step /= np.linalg.norm(step, axis=1, keepdims=True)
    clamped = np.abs(np.einsum("ij,ij->i", p[out] - proj[out], step)) > 0  # all moved
    assert clamped.all()
    between = (gc.closest(proj[out])[0] > 1e-9) & (gc.closest(proj[out])[0] < 1 - 1e-9)
    beyond = proj[out][between] + 1e-6 * step[between]
    before = proj[out][between] - 1e-6 * step[between]
    assert not gc.contains(beyond, tol=0.0).any()
    assert gc.contains(before, tol=0.0).all()
    # One-point and batch paths agree.
    for k in range(0, 300, 37):
        np.testing.assert_allclose(gc.project(p[k]), proj[k], rtol=0, atol=1e-14)
        assert gc.contains(p[k], tol=0.0) == inside[k]


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(2, 100))
def test_one_point_path_matches_the_batch_path(seed, n):
    """A block is a compiled loop over the one-point functions, with its own entry (array
    checks, the compiled loop, the offsets written into arrays): project, contains and closest
    of a block and of its points one by one agree on points in, around and far from the tube
    and beyond its ends."""
    means, covs = smooth_cylinder(seed, n)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    rng = np.random.default_rng(seed + 7)
    radius = gc.semi_axes.max()
    ends = [means[e] + s * rng.uniform(0.0, 3.0 * radius, (50, 1)) * gc.tangents[e]
            + rng.normal(0.0, radius, (50, 3)) for e, s in ((0, -1.0), (-1, 1.0))]  # fmt: skip
    far = means[rng.integers(0, n, 50)] + rng.normal(0.0, 10.0 * radius, (50, 3))
    p = np.concatenate([near_points(means, covs, rng, 300), far, *ends])
    proj = gc.project(p)
    np.testing.assert_allclose([gc.project(q) for q in p], proj, rtol=0, atol=1e-12)
    for tol in (0.0, 1e-9):
        np.testing.assert_array_equal([gc.contains(q, tol=tol) for q in p], gc.contains(p, tol))
    s, index, offset = gc.closest(p)
    one = [gc.closest(q) for q in p]
    np.testing.assert_allclose([o[0] for o in one], s, rtol=0, atol=1e-12)
    np.testing.assert_array_equal([o[1] for o in one], index)
    np.testing.assert_allclose([o[2] for o in one], offset, rtol=0, atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_vertex_plane_points_meet_the_ellipsoid(seed):
    """A point in the plane through μ_i ⟂ t_i projects onto that exact central section."""
    means, covs = smooth_cylinder(seed)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    rng = np.random.default_rng(seed + 2)
    tangents = tangents_of(means)
    for i in rng.integers(1, len(means) - 1, 8):
        b = plane_basis(tangents[i])
        radius = N_STD * np.sqrt(np.linalg.eigvalsh(covs[i])[-1])
        y = rng.normal(size=2)
        y *= radius * rng.uniform(1.5, 3.0) / np.linalg.norm(y)
        p = means[i] + y @ b
        x = gc.project(p)
        assert mahalanobis2(x, means[i], covs[i]) == pytest.approx(N_STD**2, rel=1e-9)
        assert abs((x - means[i]) @ tangents[i]) <= 1e-12
        # Closest in the plane: compare with a dense sampling of the section boundary.
        theta = np.linspace(0.0, 2.0 * np.pi, 100_000, endpoint=False)
        w = np.stack([np.cos(theta), np.sin(theta)], 1) @ b
        prec = np.linalg.inv(covs[i])
        r = N_STD / np.sqrt(np.einsum("ka,ab,kb->k", w, prec, w))
        brute = np.linalg.norm(means[i] + r[:, None] * w - p, axis=1).min()
        assert np.linalg.norm(x - p) <= brute + 1e-12
        assert brute - np.linalg.norm(x - p) <= 1e-6 * radius
        # Points in that plane inside the section are untouched.
        for frac in (0.0, 0.5, 0.95):
            a = gc.semi_axes[i] * frac / np.sqrt(2.0)
            q = means[i] + a[0] * gc.axes[i, 0] + a[1] * gc.axes[i, 1]
            np.testing.assert_array_equal(gc.project(q), q)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_tangent_component_untouched_between_end_planes(seed):
    means, covs = smooth_cylinder(seed)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    rng = np.random.default_rng(seed + 3)
    p = near_points(means, covs, rng, 200)
    s, _, _ = gc.closest(p)
    mid = (s > 0.0) & (s < 1.0)
    proj = gc.project(p[mid])
    s2, _, _ = gc.closest(proj)
    np.testing.assert_allclose(s2, s[mid], rtol=0, atol=1e-9)  # same place along Γ
    # The section normal there is the blend of the neighbouring tangents.
    x = s[mid] * (len(means) - 1)
    j = np.minimum(x.astype(int), len(means) - 2)
    u = (x - j)[:, None]
    t = tangents_of(means)
    n = (1.0 - u) * t[j] + u * t[j + 1]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    moved = proj - p[mid]
    assert np.abs(np.einsum("ij,ij->i", moved, n)).max() <= 1e-12


def test_straight_cylinder_keeps_axial_coordinate():
    """Limit case: a straight directrix along x; projection never changes x between the ends."""
    n = 50
    means = np.stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)], 1)
    s = np.linspace(0.0, 1.0, n)
    covs = np.zeros((n, 3, 3))
    covs[:, 0, 0] = 1e-4
    covs[:, 1, 1] = (0.01 + 0.01 * s) ** 2
    covs[:, 2, 2] = 0.005**2
    covs[:, 1, 2] = covs[:, 2, 1] = 0.3 * np.sqrt(covs[:, 1, 1] * covs[:, 2, 2])
    gc = GeneralizedCylinder.from_distribution(means, covs)
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0.0, 1.0, 500), rng.normal(size=(500, 2)) * 0.2])
    proj = gc.project(p)
    np.testing.assert_allclose(proj[:, 0], p[:, 0], rtol=0, atol=1e-15)
    # On this directrix the linear blend of sections between x_j and x_{j+1} is exact for the
    # ellipsoid cut at x only at the vertices, so check the vertices independently.
    for i in (0, 17, 49):
        q = np.array([means[i, 0], 0.3, -0.2])
        assert mahalanobis2(gc.project(q), means[i], covs[i]) == pytest.approx(25.0, rel=1e-9)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_beyond_end_planes_is_clamped(seed):
    means, covs = smooth_cylinder(seed)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    t = tangents_of(means)
    rng = np.random.default_rng(seed + 4)
    for end, sign in ((0, -1.0), (-1, 1.0)):
        radius = N_STD * np.sqrt(np.linalg.eigvalsh(covs[end])[-1])
        b = plane_basis(t[end])
        for _ in range(5):
            y = rng.normal(size=2) * radius * rng.uniform(0.0, 2.0)
            p = means[end] + y @ b + sign * rng.uniform(1e-3, 0.05) * t[end]
            x = gc.project(p)
            assert abs((x - means[end]) @ t[end]) <= 1e-12  # on the end plane
            assert mahalanobis2(x, means[end], covs[end]) <= N_STD**2 * (1 + 1e-9)
            assert not gc.contains(p)
            assert gc.closest(p)[0] == (0.0 if end == 0 else 1.0)


@pytest.mark.slow
@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_sweep_is_continuous(seed):
    """A point moved in small steps through and around the tube never makes the result jump."""
    means, covs = smooth_cylinder(seed)
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=N_STD)
    rng = np.random.default_rng(seed + 5)
    radius = N_STD * np.sqrt(np.linalg.eigvalsh(covs)[:, -1].max())
    h = 1e-4 * gc.length
    for _ in range(4):
        # A straight line from beyond one end to beyond the other, offset sideways by up to
        # twice the tube radius, plus a line across the tube.
        a = means[0] - 0.05 * gc.tangents[0] + rng.normal(size=3) * radius
        b = means[-1] + 0.05 * gc.tangents[-1] + rng.normal(size=3) * radius
        i = rng.integers(5, len(means) - 5)
        c = means[i] + rng.normal(size=3) * 3 * radius
        d = 2 * means[i] - c
        for start, stop in ((a, b), (c, d)):
            k = int(np.linalg.norm(stop - start) / h) + 2
            line = start + np.linspace(0.0, 1.0, k)[:, None] * (stop - start)
            step = np.linalg.norm(line[1] - line[0])
            jumps = np.linalg.norm(np.diff(gc.project(line), axis=0), axis=1)
            assert jumps.max() <= 3.0 * step


def test_repeated_points_give_finite_projection():
    n = 40
    s = np.linspace(0.0, 1.0, n)
    means = np.stack([s, 0.1 * s**2, np.zeros(n)], 1)
    means[10] = means[11] = means[12]  # a stall
    means[:3] = means[0]  # repeats at the start
    covs = np.broadcast_to(np.diag([1e-4, 2e-4, 3e-4]), (n, 3, 3)).copy()
    gc = GeneralizedCylinder.from_distribution(means, covs)
    for a in (gc.tangents, gc.frames, gc.semi_axes, gc.axes):
        assert np.isfinite(a).all()
    np.testing.assert_allclose(np.linalg.norm(gc.tangents, axis=1), 1.0)
    rng = np.random.default_rng(1)
    p = means[rng.integers(0, n, 400)] + rng.normal(size=(400, 3)) * 0.1
    proj = gc.project(p)
    assert np.isfinite(proj).all()
    np.testing.assert_allclose(gc.project(proj), proj, atol=1e-12)
    assert gc.contains(proj).all()
    q = means[11] + np.array([0.0, 0.5, 0.5])
    assert np.isfinite(gc.project(q)).all()
    assert gc.to_trimesh().is_watertight


@pytest.mark.parametrize("kind", ["reversal", "jitter"])
def test_degenerate_directrix_stays_finite(kind):
    """A directrix that turns back on itself, or jitters in place during a stall."""
    rng = np.random.default_rng(2)
    if kind == "reversal":
        means = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 0, 0], [0, 0, 0]])
    else:
        s = np.linspace(0.0, 1.0, 60)
        means = np.stack([s, 0 * s, 0 * s], 1)
        means[20:40] = means[20] + rng.normal(size=(20, 3)) * 1e-7
    n = len(means)
    gc = GeneralizedCylinder.from_distribution(means, np.broadcast_to(np.eye(3) * 1e-3, (n, 3, 3)))
    p = means[rng.integers(0, n, 2000)] + rng.normal(size=(2000, 3)) * 0.3
    proj = gc.project(p)
    assert np.isfinite(proj).all()
    np.testing.assert_allclose(np.array([gc.project(q) for q in p[:300]]), proj[:300], atol=1e-14)
    np.testing.assert_allclose(gc.project(proj), proj, atol=1e-12)
    assert gc.to_trimesh().is_watertight


@pytest.mark.parametrize("state", [0, 1])
def test_far_points_project_into_the_cylinder(state):
    """Issue 14 (the soak's 17 mm after an undo): a point farther out than the directrix's
    radius of curvature lies in several section planes. Its boundary point in the plane of its
    own place used to have a place with a nearer centre where it is outside, so contains()
    rejected what project() returned (5 % of points up to 15 cm around the shipped tubes,
    the worst 34 mm out). Every projection must be admissible, one point or many."""
    from sct_sim.resources import OBJECT_ONLY_SCT
    from sct_sim.sct import SharedControlTemplate

    gc = SharedControlTemplate.load(OBJECT_ONLY_SCT).states[state].constraint
    rng = np.random.default_rng(14)
    p = rng.uniform(gc.centers.min(0) - 0.15, gc.centers.max(0) + 0.15, (4000, 3))
    one = np.array([gc.project(x) for x in p])
    assert all(gc.contains(x) for x in one)
    idem = np.array([gc.project(x) for x in one])
    np.testing.assert_allclose(idem, one, rtol=0, atol=1e-12)  # idempotent
    batch = gc.project(p)
    np.testing.assert_allclose(batch, one, rtol=0, atol=1e-12)
    inside = gc.contains(p, tol=0.0)
    np.testing.assert_array_equal(batch[inside], p[inside])


def test_the_last_resort_pulls_in_towards_the_directrix():
    """The bisection that project() falls back on (no shipped tube needs it: the re-projection
    settles first) gives, from any point, an admissible point on the segment from the point's
    directrix point c(u) to its base, and for most points well away from c(u)."""
    from sct_sim.constraints import projection
    from sct_sim.resources import OBJECT_ONLY_SCT
    from sct_sim.sct import SharedControlTemplate

    gc = SharedControlTemplate.load(OBJECT_ONLY_SCT).states[0].constraint
    planes, segments, length = gc._planes.planes, gc._planes.segments, gc.length
    rng = np.random.default_rng(3)
    p = rng.uniform(gc.centers.min(0) - 0.15, gc.centers.max(0) + 0.15, (300, 3))
    reach = []
    for q in p[~gc.contains(p)]:
        pulled = np.array(projection._pull_in(planes, segments, length, *q))
        assert gc.contains(pulled)
        section = gc._planes.section_of(*q)
        base = np.array(section[3:6])  # q clamped onto its section plane
        centre = base - np.array(section[12:15])  # c(u)
        along = np.cross(pulled - centre, base - centre)
        np.testing.assert_allclose(along, 0.0, atol=1e-12)  # on the line from c(u) to the base
        lam = (pulled - centre).dot(base - centre) / (base - centre).dot(base - centre)
        assert 0.0 <= lam <= 1.0
        reach.append(lam)
    assert len(reach) > 100 and np.median(reach) > 0.05  # it went out, not stayed at c(u)
