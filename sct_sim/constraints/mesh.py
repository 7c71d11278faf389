"""A watertight triangle mesh of a generalized cylinder, for display (docs/design.md §3.9).

Ring vertex k of section i is μ_i + r(φ_k)(cos φ_k e1_i + sin φ_k e2_i) with r chosen so that
it lies exactly on the section ellipse yᵀ S_i y = c²; using the rotation-minimizing frame angle
(not the principal axes, whose order can swap) keeps the tube from twisting.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sct_sim.errors import check_int

if TYPE_CHECKING:
    import trimesh


def tube_mesh(
    centers: np.ndarray, frames: np.ndarray, sections: np.ndarray, n_std: float, n_around: int
) -> trimesh.Trimesh:
    """One ring per section plus two end caps.

    Args:
        centers: μ_i, (N, 3); frames: rows e1_i, e2_i, (N, 2, 3); sections: S_i, (N, 2, 2).
        n_std: c, the boundary is yᵀ S y = c².
        n_around: vertices per ring, ≥ 3.
    """
    import trimesh  # only for display: keeps importing the control-loop code light

    n, m = len(centers), check_int("n_around", n_around, 3)
    phi = np.linspace(0.0, 2.0 * np.pi, m, endpoint=False)
    w = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (M, 2) frame directions
    radius = n_std / np.sqrt(np.einsum("ma,nab,mb->nm", w, sections, w))
    rings = centers[:, None] + radius[..., None] * (w @ frames)
    vertices = np.concatenate([rings.reshape(-1, 3), centers[[0, -1]]])
    i = np.arange(n - 1)[:, None] * m
    k = np.arange(m)[None, :]
    a, b = i + k, i + (k + 1) % m
    c, d = a + m, b + m
    side = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)]).reshape(-1, 3)
    start, end = n * m, n * m + 1
    kk = np.arange(m)
    cap0 = np.stack([np.full(m, start), (kk + 1) % m, kk], -1)
    cap1 = np.stack([np.full(m, end), (n - 1) * m + kk, (n - 1) * m + (kk + 1) % m], -1)
    faces = np.concatenate([side, cap0, cap1])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
