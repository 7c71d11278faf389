"""Generalized cylinder construction (paper §IV-A, docs/design.md §3.9).

Sections are checked against the ellipsoid equation and against the conditional-covariance
(Schur complement) form of a central cut, both written here; the frame against the geometry of
planar curves; the mesh against the ellipsoids; from_kmp against kmp.predict.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.errors import InvalidInputError
from sct_sim.learning import KMP, NullSpaceAction


def random_spd(rng, n, scale=1e-3):
    m = rng.normal(size=(n, 3, 3))
    return scale**2 * (m @ m.transpose(0, 2, 1) + 0.1 * np.eye(3))


def curve(n=80, seed=0):
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, n)
    means = np.stack([0.4 * s, 0.08 * np.sin(2.5 * s), 0.05 * s**2 - 0.02 * s], 1)
    return means, random_spd(rng, n)


def test_sections_lie_on_the_ellipsoid_and_in_the_normal_plane():
    means, covs = curve()
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=5.0)
    seg = np.diff(means, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    t = seg[:-1] + seg[1:]
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    np.testing.assert_allclose(gc.tangents[1:-1], t, atol=1e-12)
    theta = np.linspace(0.0, 2.0 * np.pi, 64)
    for i in range(len(means)):
        a, b = gc.semi_axes[i]
        assert a >= b
        pts = (
            means[i]
            + a * np.cos(theta)[:, None] * gc.axes[i, 0]
            + b * np.sin(theta)[:, None] * gc.axes[i, 1]
        )
        d = pts - means[i]
        maha = np.einsum("ka,ka->k", d, np.linalg.solve(covs[i], d.T).T)
        np.testing.assert_allclose(maha, 25.0, rtol=1e-10)
        np.testing.assert_allclose(d @ gc.tangents[i], 0.0, atol=1e-14)
        # The semi-axes are the extreme radii of the cut: no in-plane direction goes further.
        w = np.cross(gc.tangents[i], np.random.default_rng(i).normal(size=(200, 3)))
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        r = 5.0 / np.sqrt(np.einsum("ka,ab,kb->k", w, np.linalg.inv(covs[i]), w))
        assert r.max() <= a * (1 + 1e-12) and r.min() >= b * (1 - 1e-12)
    np.testing.assert_allclose(np.einsum("nkc,nlc->nkl", gc.axes, gc.axes), np.broadcast_to(
        np.eye(2), (len(means), 2, 2)), atol=1e-12)


def test_diagonal_covariance_on_an_axis_gives_n_std_sigma():
    n = 10
    means = np.stack([np.zeros(n), np.linspace(0.0, 1.0, n), np.zeros(n)], 1)  # along y
    sig = np.array([0.02, 0.5, 0.01])
    covs = np.broadcast_to(np.diag(sig**2), (n, 3, 3))
    gc = GeneralizedCylinder.from_distribution(means, covs, n_std=3.0)
    np.testing.assert_allclose(gc.semi_axes, np.broadcast_to([0.06, 0.03], (n, 2)), rtol=1e-12)
    np.testing.assert_allclose(np.abs(gc.axes[:, 0]), np.broadcast_to([1, 0, 0], (n, 3)),
                               atol=1e-12)
    np.testing.assert_allclose(np.abs(gc.axes[:, 1]), np.broadcast_to([0, 0, 1], (n, 3)),
                               atol=1e-12)


def test_section_is_the_cut_not_the_shadow():
    """Cut of a correlated ellipsoid by x = 0: the conditional (Schur) covariance, not Σ_yz."""
    n = 5
    means = np.stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)], 1)
    cov = np.array([[4.0, 1.5, -1.0], [1.5, 2.0, 0.3], [-1.0, 0.3, 1.0]]) * 1e-4
    gc = GeneralizedCylinder.from_distribution(means, np.broadcast_to(cov, (n, 3, 3)))
    schur = cov[1:, 1:] - np.outer(cov[1:, 0], cov[0, 1:]) / cov[0, 0]
    expected = 5.0 * np.sqrt(np.linalg.eigvalsh(schur))[::-1]
    shadow = 5.0 * np.sqrt(np.linalg.eigvalsh(cov[1:, 1:]))[::-1]
    np.testing.assert_allclose(gc.semi_axes, np.broadcast_to(expected, (n, 2)), rtol=1e-12)
    assert not np.allclose(expected, shadow, rtol=1e-2)


def test_frames_are_orthonormal_and_rotation_minimizing():
    n = 200
    s = np.linspace(0.0, 1.0, n)
    planar = np.stack([np.cos(3 * s), np.sin(3 * s) + s, np.zeros(n)], 1)  # in z = 0
    covs = np.broadcast_to(np.eye(3) * 1e-4, (n, 3, 3))
    gc = GeneralizedCylinder.from_distribution(planar, covs)
    e1, e2, t = gc.frames[:, 0], gc.frames[:, 1], gc.tangents
    for a, b in ((e1, e2), (e1, t), (e2, t)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(e1, e2), t, atol=1e-12)  # right-handed
    # A planar curve's RMF keeps one vector on the plane normal: no twist at all.
    normal_part = np.abs(gc.frames[:, :, 2])
    assert (np.abs(normal_part - normal_part[0]) < 1e-9).all()
    # Helix: frame i → i+1 is a rotation about an axis ⟂ the mean tangent (no twist about it),
    # whereas the Frenet frame twists by torsion·step about the tangent.
    helix = np.stack([np.cos(6 * s), np.sin(6 * s), 2 * s], 1)
    gc = GeneralizedCylinder.from_distribution(helix, covs)
    f = np.concatenate([gc.frames, gc.tangents[:, None]], axis=1)  # rows e1, e2, t
    rotvec = Rotation.from_matrix(np.einsum("nai,naj->nij", f[1:], f[:-1])).as_rotvec()
    t_mid = gc.tangents[1:] + gc.tangents[:-1]
    t_mid /= np.linalg.norm(t_mid, axis=1, keepdims=True)
    twist = np.abs(np.einsum("ij,ij->i", rotvec, t_mid))
    step = np.linalg.norm(np.diff(helix, axis=0), axis=1)
    torsion = (1 / 3) / (1 + 1 / 9)  # h / (R² + h²): radius R = 1, rise h = 2/6 per radian
    assert twist.max() < 1e-2 * torsion * step.min()
    assert np.linalg.norm(rotvec, axis=1).min() > 0.01  # but it does turn with the curve


def test_mesh_is_watertight_and_rings_lie_on_sections():
    means, covs = curve()
    gc = GeneralizedCylinder.from_distribution(means, covs)
    m = 24
    mesh = gc.to_trimesh(n_around=m)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0.0  # outward normals
    rings = mesh.vertices[: len(means) * m].reshape(len(means), m, 3)
    for i in range(len(means)):
        d = rings[i] - means[i]
        maha = np.einsum("ka,ka->k", d, np.linalg.solve(covs[i], d.T).T)
        np.testing.assert_allclose(maha, 25.0, rtol=1e-10)
        np.testing.assert_allclose(d @ gc.tangents[i], 0.0, atol=1e-14)
    # A straight elliptic tube: volume ≈ π a b L.
    n = 30
    line = np.stack([np.linspace(0.0, 2.0, n), np.zeros(n), np.zeros(n)], 1)
    tube = GeneralizedCylinder.from_distribution(
        line, np.broadcast_to(np.diag([1.0, 0.04, 0.01]), (n, 3, 3)), n_std=1.0
    )
    vol = tube.to_trimesh(n_around=256).volume
    assert vol == pytest.approx(np.pi * 0.2 * 0.1 * 2.0, rel=1e-3)


def test_length_and_closest_on_the_directrix():
    means, covs = curve()
    gc = GeneralizedCylinder.from_distribution(means, covs)
    assert gc.length == pytest.approx(np.linalg.norm(np.diff(means, axis=0), axis=1).sum())
    np.testing.assert_allclose(gc.inputs, np.linspace(0, 1, len(means)))
    for i in (0, 1, 33, len(means) - 1):
        s, idx, off = gc.closest(means[i])
        assert s == pytest.approx(i / (len(means) - 1), abs=1e-12) and idx == i
        np.testing.assert_allclose(off, 0.0, atol=1e-15)
    # Midway along a segment, offset in the normal plane at the blended tangent.
    p = 0.5 * (means[10] + means[11]) + 1e-3 * gc.frames[10, 0]
    s, idx, off = gc.closest(p)
    assert 10 / 79 < s < 11 / 79 and idx in (10, 11)
    assert np.linalg.norm(off) == pytest.approx(1e-3, rel=1e-2)
    s_b, idx_b, off_b = gc.closest(np.stack([p, means[0], means[-1]]))
    assert s_b[0] == pytest.approx(s) and list(idx_b[1:]) == [0, len(means) - 1]
    np.testing.assert_allclose(off_b[0], off)
    # Beyond the end: s = 1 and the offset keeps the distance along the tangent.
    q = means[-1] + 0.1 * gc.tangents[-1]
    s, idx, off = gc.closest(q)
    assert s == 1.0 and idx == len(means) - 1
    np.testing.assert_allclose(off, 0.1 * gc.tangents[-1], atol=1e-14)


def test_transformed_is_the_rigid_image():
    means, covs = curve()
    gc = GeneralizedCylinder.from_distribution(means, covs)
    r = Rotation.from_rotvec([0.3, -1.1, 0.7]).as_matrix()
    t = np.array([0.5, -0.2, 1.0])
    moved = gc.transformed(r, t)
    rebuilt = GeneralizedCylinder.from_distribution(means @ r.T + t, r @ covs @ r.T)
    np.testing.assert_allclose(moved.centers, rebuilt.centers, atol=1e-14)
    np.testing.assert_allclose(moved.semi_axes, rebuilt.semi_axes, rtol=1e-10)
    np.testing.assert_allclose(moved.covariances, rebuilt.covariances, atol=1e-18)
    assert moved.length == pytest.approx(gc.length)
    rng = np.random.default_rng(3)
    p = means[rng.integers(0, len(means), 200)] + rng.normal(size=(200, 3)) * 0.02
    np.testing.assert_allclose(moved.project(p @ r.T + t), gc.project(p) @ r.T + t, atol=1e-13)
    np.testing.assert_array_equal(moved.contains(p @ r.T + t, tol=1e-9), gc.contains(p, tol=0))
    with pytest.raises(InvalidInputError):
        gc.transformed(np.diag([1.0, 1.0, -1.0]), t)  # a reflection
    with pytest.raises(InvalidInputError):
        gc.transformed(2 * r, t)
    with pytest.raises(InvalidInputError):
        gc.transformed(r, t[:2])


def test_from_kmp_matches_kmp_predict():
    n = 40
    s = np.linspace(0.0, 1.0, n)
    mu = np.stack([0.5 * s, 0.1 * np.sin(3 * s), 0.2 * s**2], 1)
    sigma = random_spd(np.random.default_rng(5), n, scale=0.1)
    kmp = KMP().fit(s, mu, sigma)
    gc = GeneralizedCylinder.from_kmp(kmp, n_points=60, n_std=4.0)
    mean, cov = kmp.predict(np.linspace(0.0, 1.0, 60))
    np.testing.assert_allclose(gc.centers, mean, rtol=0, atol=1e-15)
    ref = GeneralizedCylinder.from_distribution(mean, cov, n_std=4.0)
    np.testing.assert_allclose(gc.semi_axes, ref.semi_axes, rtol=1e-12)
    assert len(gc.centers) == 60 and gc.n_std == 4.0
    # A modulated KMP moves the directrix; the covariance (hence the cut shape) is unchanged.
    actions = (NullSpaceAction(0.5, np.array([0.0, 0.0, 0.05])),)
    for decorrelate in (True, False):
        bent = GeneralizedCylinder.from_kmp(kmp, 60, 4.0, actions, decorrelate)
        mean_a, _ = kmp.predict(np.linspace(0.0, 1.0, 60), actions, decorrelate)
        np.testing.assert_allclose(bent.centers, mean_a, rtol=0, atol=1e-15)
        assert np.abs(bent.centers - gc.centers).max() > 1e-6  # small: the projector is soft
    np.testing.assert_allclose(
        GeneralizedCylinder.from_kmp(kmp).centers, kmp.predict(np.linspace(0, 1, 100))[0]
    )
    for bad in (1, 2.5, True):
        with pytest.raises(InvalidInputError):
            GeneralizedCylinder.from_kmp(kmp, n_points=bad)


def test_orientation_slerps_the_table():
    means, covs = curve(n=30)
    gc = GeneralizedCylinder.from_distribution(means, covs)
    rng = np.random.default_rng(7)
    rots = Rotation.from_rotvec(np.cumsum(rng.normal(size=(30, 3)) * 0.2, axis=0))
    quat = rots.as_quat()  # scipy: scalar-last (x, y, z, w)
    quat[::3] *= -1.0  # sign flips between neighbours must not matter
    ref = Slerp(np.linspace(0.0, 1.0, 30), rots)
    s = rng.uniform(0.0, 1.0, 50)
    got = gc.orientation_at(s, quat)
    want = ref(s).as_quat()
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", got, want)), 1.0, atol=1e-12)
    np.testing.assert_allclose(gc.orientation_at(1.0, quat), quat[-1] / np.linalg.norm(quat[-1]))
    p = 0.3 * means[4] + 0.7 * means[5]
    np.testing.assert_allclose(gc.orientation(p, quat), gc.orientation_at(gc.closest(p)[0], quat))
    with pytest.raises(InvalidInputError):
        gc.orientation_at(0.5, quat[:-1])
    with pytest.raises(InvalidInputError):
        gc.orientation_at(1.5, quat)
    with pytest.raises(InvalidInputError):
        gc.orientation_at(float("nan"), quat)
    with pytest.raises(InvalidInputError):
        gc.orientation_at(np.array([0.2, np.nan]), quat)


@pytest.mark.parametrize(
    "means, covs",
    [
        (np.zeros((1, 3)), np.broadcast_to(np.eye(3), (1, 3, 3))),  # fewer than 2 points
        (np.zeros((5, 2)), np.broadcast_to(np.eye(3), (5, 3, 3))),  # wrong dimension
        (np.arange(15.0).reshape(5, 3), np.broadcast_to(np.eye(3), (4, 3, 3))),  # count
        (np.arange(15.0).reshape(5, 3), np.broadcast_to(np.eye(2), (5, 2, 2))),
        (np.full((5, 3), np.nan), np.broadcast_to(np.eye(3), (5, 3, 3))),  # NaN
        (np.arange(15.0).reshape(5, 3), np.broadcast_to(np.diag([1.0, 1.0, -1.0]), (5, 3, 3))),
        (np.arange(15.0).reshape(5, 3), np.broadcast_to(np.diag([1.0, 1.0, 0.0]), (5, 3, 3))),
        (np.arange(15.0).reshape(5, 3), np.broadcast_to(np.triu(np.ones((3, 3))), (5, 3, 3))),
        (np.ones((5, 3)), np.broadcast_to(np.eye(3), (5, 3, 3))),  # zero-length directrix
    ],
)
def test_bad_input_is_rejected(means, covs):
    with pytest.raises(InvalidInputError):
        GeneralizedCylinder.from_distribution(means, covs)


def test_bad_queries_are_rejected():
    means, covs = curve(n=10)
    gc = GeneralizedCylinder.from_distribution(means, covs)
    for p in (np.array([0.0, np.nan, 0.0]), [0.0, 1.0], np.zeros((4, 2)), np.zeros((2, 2, 3)),
              np.array([[0.0, 0.0, np.inf]])):
        for method in (gc.project, gc.contains, gc.closest):
            with pytest.raises(InvalidInputError):
                method(p)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(InvalidInputError):
            GeneralizedCylinder.from_distribution(means, covs, n_std=bad)
    with pytest.raises(InvalidInputError):
        gc.to_trimesh(n_around=2)
    covs_bad = covs.copy()
    covs_bad[3] = -covs_bad[3]
    with pytest.raises(InvalidInputError, match=r"covs\[3\]"):
        GeneralizedCylinder.from_distribution(means, covs_bad)
    # Lists and integer arrays are accepted like float arrays.
    np.testing.assert_allclose(gc.project(list(means[2])), means[2])
    np.testing.assert_allclose(gc.project(np.zeros(3, dtype=int)), gc.project(np.zeros(3)))


@pytest.mark.slow
def test_bench_gc_smoke(tmp_path, capsys):
    """The benchmark runs end to end and writes its JSON (timings themselves are not checked)."""
    import json

    from sct_sim import cli

    out = tmp_path / "gc.json"
    assert cli.main(["bench", "gc", "--quick", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert set(result["one_point_us"]) >= {"project_inside", "project_outside", "orientation"}
    assert result["batch"]["K"] == 10_000 and result["N"] == 100
    assert "correction_rebuild" in result["build_ms"]
    assert "project_inside" in capsys.readouterr().out
