"""Task-parameterised references: one reference distribution per task frame, fused by a product.

A state learned in several *task frames* (TP-GMM, Calinon 2016; TP-KMP, Huang et al. 2019)
keeps one reference distribution {s_n, μn⁽ᵖ⁾, Σn⁽ᵖ⁾} per frame p, each learned from the
demonstrations expressed in that frame. Where the demonstrations agree in a frame (all of them
start where the arm rested, all of them end at the grasp), that frame's Σ is small and its
Gaussian dominates. For a new situation each frame's Gaussians are carried to where the frame
now is and multiplied (docs/design.md §3.12)::

    Σn = (Σ_p Σn⁽ᵖ⁾⁻¹)⁻¹,     μn = Σn Σ_p Σn⁽ᵖ⁾⁻¹ (μn⁽ᵖ⁾ + o⁽ᵖ⁾)

with o⁽ᵖ⁾ the frame's origin. The frames here keep the world's axes (the objects are rotationally
symmetric and the start is a position), so carrying a frame is a translation and its Σ is
unchanged. The KMP is then fitted on the fused reference as on any other (paper eqs 1-2).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from sct_sim.errors import InvalidInputError

#: The task frames a reference can be learned in: ``"object"``, at the object's position when
#: the state is entered; ``"start"``, at the TCP's position then.
FrameKind = Literal["object", "start"]
FRAME_KINDS: tuple[FrameKind, ...] = get_args(FrameKind)


@dataclass(frozen=True)
class FrameReference:
    """One frame's reference distribution: inputs (N,), means (N, D), covariances (N, D, D)."""

    kind: FrameKind
    s: np.ndarray
    mu: np.ndarray
    sigma: np.ndarray

    def __post_init__(self) -> None:
        if self.kind not in FRAME_KINDS:
            raise InvalidInputError(f"frame kind must be one of {FRAME_KINDS}, got {self.kind!r}")


def fuse_frames(
    frames: Sequence[FrameReference], origins: Mapping[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The product of the frames' Gaussians at each input, each frame moved to its origin.

    Args:
        frames: References on one grid of inputs, same D.
        origins: Each frame kind's origin (D,), in the frame the result is wanted in.

    Returns:
        s (N,), μ (N, D), Σ (N, D, D) of the fused reference.
    """
    if not frames:
        raise InvalidInputError("fuse_frames: expected at least one frame, got none")
    s = frames[0].s
    for f in frames[1:]:
        if f.s.shape != s.shape or not np.allclose(f.s, s, rtol=0.0, atol=1e-12):
            raise InvalidInputError("fuse_frames: the frames' references have other inputs")
    precision_sum = np.zeros_like(frames[0].sigma)
    weighted = np.zeros_like(frames[0].mu)
    for f in frames:
        if f.kind not in origins:
            raise InvalidInputError(f"fuse_frames: no origin given for the {f.kind!r} frame")
        precision = np.linalg.inv(f.sigma)
        precision_sum += precision
        weighted += np.einsum("nij,nj->ni", precision, f.mu + np.asarray(origins[f.kind]))
    sigma = np.linalg.inv(precision_sum)
    sigma = 0.5 * (sigma + sigma.transpose(0, 2, 1))  # exactly symmetric, as the KMP checks
    mu = np.einsum("nij,nj->ni", sigma, weighted)
    return s.copy(), mu, sigma


__all__ = ["FRAME_KINDS", "FrameKind", "FrameReference", "fuse_frames"]
