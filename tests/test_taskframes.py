"""Task-parameterised references: the product of the frames' Gaussians (design §3.12)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sct_sim.demos import DemoSet
from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.learning.taskframes import FrameReference, fuse_frames
from sct_sim.resources import CUP_EDGE_DEMOS, DEFAULT_SCT, OBJECT_ONLY_SCT
from sct_sim.sct import SharedControlTemplate
from sct_sim.sct.learn import learn_state


def _random_reference(rng, kind, n=7):
    a = rng.normal(size=(n, 3, 3))
    sigma = a @ a.transpose(0, 2, 1) * 1e-3 + 1e-4 * np.eye(3)
    return FrameReference(kind, np.linspace(0, 1, n), rng.normal(size=(n, 3)), sigma)


def test_product_matches_the_two_gaussian_formula():
    # Independent form of the product of N(μ1, Σ1) and N(μ2, Σ2):
    # Σ = Σ1 (Σ1 + Σ2)⁻¹ Σ2, μ = μ2 + Σ2 (Σ1 + Σ2)⁻¹ (μ1 − μ2).
    rng = np.random.default_rng(0)
    a, b = _random_reference(rng, "object"), _random_reference(rng, "start")
    start = np.array([-0.2, 0.05, -0.07])
    s, mu, sigma = fuse_frames([a, b], {"object": np.zeros(3), "start": start})
    for n in range(len(s)):
        m1, m2 = a.mu[n], b.mu[n] + start
        gain = b.sigma[n] @ np.linalg.inv(a.sigma[n] + b.sigma[n])
        np.testing.assert_allclose(sigma[n], a.sigma[n] @ np.linalg.inv(a.sigma[n] + b.sigma[n])
                                   @ b.sigma[n], rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(mu[n], m2 + gain @ (m1 - m2), rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(sigma, sigma.transpose(0, 2, 1))


def test_one_frame_is_only_moved_and_a_sure_frame_dominates():
    rng = np.random.default_rng(1)
    a = _random_reference(rng, "start")
    origin = np.array([0.3, -0.1, 0.02])
    _, mu, sigma = fuse_frames([a], {"start": origin})
    np.testing.assert_allclose(mu, a.mu + origin, atol=1e-12)
    np.testing.assert_allclose(sigma, a.sigma, rtol=1e-9)
    sure = FrameReference("object", a.s, rng.normal(size=(7, 3)), np.broadcast_to(
        1e-12 * np.eye(3), (7, 3, 3)).copy())
    _, mu, _ = fuse_frames([a, sure], {"start": origin, "object": np.zeros(3)})
    np.testing.assert_allclose(mu, sure.mu, atol=1e-6)


def test_fusion_refuses_missing_origins_and_other_grids():
    rng = np.random.default_rng(2)
    a, b = _random_reference(rng, "object"), _random_reference(rng, "start", n=5)
    with pytest.raises(InvalidInputError, match="other inputs"):
        fuse_frames([a, b], {"object": np.zeros(3), "start": np.zeros(3)})
    with pytest.raises(InvalidInputError, match="no origin"):
        fuse_frames([a], {})


def test_shipped_state_follows_its_frames_and_keeps_its_file_form(tmp_path):
    sct = SharedControlTemplate.load(DEFAULT_SCT)
    st = sct.state("approach")
    assert [f.kind for f in st.frames] == ["object", "start"]
    # The rest TCP relative to a cup at cup-edge, and at (0.95, -0.40).
    near, far = np.array([-0.255, -0.003, -0.014]), np.array([-0.555, -0.253, -0.014])
    st.situate(near)
    a = st.constraint.centers.copy()
    st.situate(far)
    b = st.constraint.centers.copy()
    # The start follows the arm; the end stays at the grasp (object frame) within the end
    # section's own width: the GMR leaves the object frame's Σ at s = 1 at 2 cm, so the start
    # frame still pulls on it a little when the arm starts 0.4 m away.
    assert np.linalg.norm(a[0] - near) < 0.02 and np.linalg.norm(b[0] - far) < 0.02
    assert np.linalg.norm(a[-1] - b[-1]) < st.constraint.semi_axes[-1].max() + 0.01
    st.situate(near)
    np.testing.assert_allclose(st.constraint.centers, a, atol=1e-12)  # a function of where
    back = SharedControlTemplate.load(sct.save(tmp_path / "tp.json")).state("approach")
    back.situate(near)
    np.testing.assert_allclose(back.constraint.centers, a, atol=1e-9)


def test_old_files_load_object_only_and_unknown_frames_are_one_line(tmp_path):
    assert not SharedControlTemplate.load(OBJECT_ONLY_SCT).state("approach").frames
    d = json.loads(DEFAULT_SCT.read_text())
    d["states"][0]["frames"][1]["type"] = "table"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    with pytest.raises(FileFormatError) as err:
        SharedControlTemplate.load(bad)
    assert "states[0].frames[1].type: must be one of" in str(err.value)
    assert len(str(err.value).splitlines()) == 1


def test_a_start_frame_from_one_placement_is_refused():
    demos = DemoSet.load(CUP_EDGE_DEMOS)
    with pytest.raises(InvalidInputError, match="one placement, a start frame has nothing"):
        learn_state(demos, "approach", frames=("start", "object"))


def test_sample_reference_is_numpys_mean_and_covariance_per_input():
    from sct_sim.learning.reference import sample_reference

    rng = np.random.default_rng(3)
    x = rng.normal(size=(6, 9, 3))
    s, mu, sigma = sample_reference(x, cov_floor=1e-6)
    np.testing.assert_allclose(s, np.linspace(0, 1, 9))
    for n in range(9):
        np.testing.assert_allclose(mu[n], x[:, n].mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(sigma[n], np.cov(x[:, n].T) + 1e-6 * np.eye(3), atol=1e-12)
    with pytest.raises(InvalidInputError, match="H >= 2"):
        sample_reference(x[:1])


def test_a_bend_moves_with_the_object_frame_unchanged():
    # Carrying the frames changes the fused mean, not the fused covariance, so a correction
    # made at one placement bends the path by the same displacement at every other one.
    from sct_sim.learning import NullSpaceAction

    st = SharedControlTemplate.load(DEFAULT_SCT).state("approach")
    near, far = np.array([-0.255, -0.003, -0.014]), np.array([-0.555, -0.253, -0.014])
    bends = []
    for start in (near, far):
        st.corrections.clear()
        st.correction_records.clear()
        st.situate(start)
        st.rebuild()
        before, sigma = st.constraint.centers.copy(), st.sigma.copy()
        st.commit([NullSpaceAction(0.6, [0.0, 0.0, 1e3]), NullSpaceAction(0.9, [1e4, 0.0, 0.0])])
        bends.append(st.constraint.centers - before)
        if start is near:
            sigma_near = sigma
    np.testing.assert_allclose(sigma, sigma_near, rtol=1e-12, atol=0.0)
    assert np.abs(bends[0]).max() > 0.01  # a real bend
    np.testing.assert_allclose(bends[1], bends[0], atol=1e-9)


def test_a_start_frame_needs_enough_demonstrations():
    # Each frame's covariance is estimated from the demos at each input: from 3 it would be flat.
    from sct_sim.resources import SHIPPED_DEMOS

    demos = DemoSet.load(SHIPPED_DEMOS)
    few = DemoSet(demos.demos[:4], demos.scene)  # four placements, well spread
    with pytest.raises(InvalidInputError, match="needs at least 5 demonstrations"):
        learn_state(few, "approach", frames=("start", "object"))
