"""Dynamic time warping of demonstrations onto one normalized time base (paper §IV-A).

Reference demo: unless the caller picks one, the demo whose length is the median of the
lengths (lowest index on ties). Every other demo is warped onto its timeline, so the common
time base is neither squeezed into the fastest demo nor stretched to the slowest. The aligned
demos are then resampled to M samples at s_m = m / (M − 1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sct_sim.errors import InvalidInputError, check_int


def dtw_path(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal DTW path between sequences a (n, D) and b (m, D), Euclidean local cost.

    Steps (1, 0), (0, 1), (1, 1), path from (0, 0) to (n−1, m−1). Each row of the accumulated
    cost is one vectorized scan: with a_j = min(D[i−1, j−1], D[i−1, j]) and row cost c_j,
    D[i, j] = min(a_j + c_j, D[i, j−1] + c_j) unrolls to C_j + min_{k ≤ j}(a_k − C_{k−1}),
    C being the running sum of c, which is a ``np.minimum.accumulate``.

    Returns:
        (i, j): index arrays of equal length, both non-decreasing.
    """
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
    n, m = cost.shape
    acc = np.empty((n, m))
    acc[0] = np.cumsum(cost[0])
    for i in range(1, n):
        prev = acc[i - 1]
        best_from_above = np.minimum(prev, np.concatenate(([np.inf], prev[:-1])))
        csum = np.cumsum(cost[i])
        shifted = np.concatenate(([0.0], csum[:-1]))
        acc[i] = csum + np.minimum.accumulate(best_from_above - shifted)
    # Backtrack; prefer the diagonal on ties so that equal sequences map one-to-one.
    i, j = n - 1, m - 1
    path = [(i, j)]
    while i > 0 or j > 0:
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            step = int(np.argmin((acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])))
            i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
        path.append((i, j))
    ij = np.array(path[::-1])
    return ij[:, 0], ij[:, 1]


@dataclass(frozen=True)
class AlignedDemos:
    """Demonstrations warped onto a common time base.

    Attributes:
        s: common inputs s_m = m / (M − 1), shape (M,).
        positions: warped demos, shape (H, M, D).
        index_maps: per demo, a fractional, non-decreasing index into the original demo for each
            s_m, shape (H, M); ``positions[h] = interp(demos[h], index_maps[h])``.
        reference: index of the reference demo.
    """

    s: np.ndarray
    positions: np.ndarray
    index_maps: np.ndarray
    reference: int

    def warp(self, h: int, values: ArrayLike, interpolate: bool = True) -> np.ndarray:
        """Carry another per-sample array of demo h through the same warp.

        Args:
            h: demo index.
            values: array with one row per original sample of demo h, shape (M_h, ...).
            interpolate: linear interpolation between neighbouring samples (for positions,
                gripper opening ...); False takes the nearest sample, for quantities that must
                not be blended linearly (e.g. quaternions).

        Returns:
            Array of shape (M, ...).
        """
        values = np.asarray(values)
        idx = self.index_maps[h]
        if values.ndim == 0 or values.shape[0] < int(np.ceil(idx[-1])) + 1:
            raise InvalidInputError(
                f"values: expected at least {int(np.ceil(idx[-1])) + 1} rows for demo {h}, "
                f"got shape {values.shape}"
            )
        if not interpolate:
            return values[np.rint(idx).astype(int)]
        lo = np.floor(idx).astype(int)
        hi = np.minimum(lo + 1, values.shape[0] - 1)
        t = (idx - lo).reshape((-1,) + (1,) * (values.ndim - 1))
        return (1.0 - t) * values[lo] + t * values[hi]


def _check_demos(demos: Sequence[ArrayLike]) -> list[np.ndarray]:
    if len(demos) < 2:
        raise InvalidInputError(f"demos: expected at least 2 demonstrations, got {len(demos)}")
    out = [np.asarray(x, dtype=float) for x in demos]
    d = out[0].shape[-1] if out[0].ndim == 2 else None
    for h, x in enumerate(out):
        if x.ndim != 2 or x.shape[0] < 2 or x.shape[1] == 0 or x.shape[1] != d:
            raise InvalidInputError(
                f"demos[{h}]: expected shape (M_h >= 2, {d}), got shape {x.shape}"
            )
        if not np.all(np.isfinite(x)):
            raise InvalidInputError(f"demos[{h}]: expected finite values, got NaN or inf")
    return out


def align_demos(
    demos: Sequence[ArrayLike], n_samples: int = 200, reference: int | None = None
) -> AlignedDemos:
    """Align H demonstrations of different lengths with DTW onto s ∈ [0, 1].

    Each demo is matched against the reference demo by :func:`dtw_path`. For every reference
    sample the matched samples of demo h form a contiguous run; its midpoint is the fractional
    index of demo h at that reference time (the first and last reference samples map to the
    first and last samples of demo h). These index maps are resampled at
    s_m = m / (M − 1) along the reference timeline and used to interpolate the demo.

    Args:
        demos: H ≥ 2 arrays of shape (M_h, D), same D.
        n_samples: M ≥ 2, samples per aligned demo.
        reference: index of the reference demo; default: the median-length demo.

    Returns:
        :class:`AlignedDemos`.
    """
    demos = _check_demos(demos)
    check_int("n_samples", n_samples, 2)
    lengths = np.array([x.shape[0] for x in demos])
    if reference is None:
        reference = int(np.argsort(lengths, kind="stable")[(len(demos) - 1) // 2])
    elif not 0 <= reference < len(demos):
        raise InvalidInputError(
            f"reference: expected an index in [0, {len(demos)}), got {reference!r}"
        )
    ref = demos[reference]
    s = np.linspace(0.0, 1.0, n_samples)
    u = s * (ref.shape[0] - 1)  # position on the reference timeline
    maps = np.empty((len(demos), n_samples))
    positions = np.empty((len(demos), n_samples, ref.shape[1]))
    for h, x in enumerate(demos):
        if h == reference:
            per_ref = np.arange(ref.shape[0], dtype=float)
        else:
            i, j = dtw_path(ref, x)
            lo = np.full(ref.shape[0], np.inf)
            hi = np.full(ref.shape[0], -np.inf)
            np.minimum.at(lo, i, j)
            np.maximum.at(hi, i, j)
            per_ref = 0.5 * (lo + hi)
            # The ends are pinned to the demo's ends (start pose, grasp pose), not to the middle
            # of the run of samples where the demo lingers there.
            per_ref[0], per_ref[-1] = 0.0, x.shape[0] - 1.0
        maps[h] = np.interp(u, np.arange(ref.shape[0]), per_ref)
        lo_i = np.floor(maps[h]).astype(int)
        hi_i = np.minimum(lo_i + 1, x.shape[0] - 1)
        t = (maps[h] - lo_i)[:, None]
        positions[h] = (1.0 - t) * x[lo_i] + t * x[hi_i]
    return AlignedDemos(s=s, positions=positions, index_maps=maps, reference=reference)
