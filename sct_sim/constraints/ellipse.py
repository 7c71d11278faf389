"""Exact closest point on the boundary of a 2-D ellipse given by a quadratic form.

A cross-section of the generalized cylinder (docs/design.md §3.9) is the ellipse {y : yᵀ Q y ≤ 1}
with Q = Bᵀ Σ⁻¹ B / c² (2×2, symmetric positive definite). A point outside it is moved to the exact
closest boundary point, not scaled radially: radial scaling moves a point by more than needed
and, on an elongated ellipse, in a direction far from the boundary normal, so a target pushed
sideways would also slide along the section.

In principal axes (semi-axes a ≥ b, point z), the closest boundary point is
x = (a² z₀ / (t + a²), b² z₁ / (t + b²)), where t > 0 is the unique root of the secular equation

    G(t) = (a z₀ / (t + a²))² + (b z₁ / (t + b²))² − 1 = 0.

G is convex and decreasing on t > −b², so Newton's method started at a lower bound of the root
climbs to it monotonically (no overshoot, no bracketing needed). The bound comes from each term
alone: G(t*) = 0 forces a|z₀| ≤ t* + a² and b|z₁| ≤ t* + b².

Both the one-point function and the batch loop are compiled (:mod:`sct_sim.compiled`).
"""

from __future__ import annotations

import math

import numpy as np

from sct_sim.compiled import as_float_array, compiled

_MAX_ITER = 100
_STEP_RTOL = 1e-15


@compiled
def principal_axes(qa: float, qb: float, qc: float) -> tuple[float, float, float, float]:
    """Semi-axes and major-axis direction of the ellipse yᵀ Q y = 1, Q = [[qa, qb], [qb, qc]].

    Returns:
        (a, b, cos θ, sin θ): semi-axes a ≥ b and the unit major-axis direction (cos θ, sin θ);
        the minor axis is (−sin θ, cos θ).
    """
    half = 0.5 * (qa - qc)
    h = math.hypot(half, qb)
    lmax = 0.5 * (qa + qc) + h
    lmin = (qa * qc - qb * qb) / lmax  # det / λmax: no cancellation for elongated ellipses
    # The major axis is the λmin eigenvector, (qb, λmin − qa) or (λmin − qc, qb): the one in
    # which λmin − q = −(|half| + h) has no cancellation (and no trigonometry on the hot path).
    vx, vy = (qb, -(half + h)) if half >= 0.0 else (half - h, qb)
    norm = math.hypot(vx, vy)
    if norm == 0.0:  # a circle: any axis
        return 1.0 / math.sqrt(lmin), 1.0 / math.sqrt(lmax), 1.0, 0.0
    return 1.0 / math.sqrt(lmin), 1.0 / math.sqrt(lmax), vx / norm, vy / norm


@compiled
def closest_on_ellipse(
    qa: float, qb: float, qc: float, y0: float, y1: float
) -> tuple[float, float]:
    """Closest point of the boundary yᵀ Q y = 1 to an outside point (y0, y1); one point, floats."""
    a, b, ca, sa = principal_axes(qa, qb, qc)
    z0 = ca * y0 + sa * y1
    z1 = -sa * y0 + ca * y1
    a2, b2 = a * a, b * b
    w0, w1 = a * abs(z0), b * abs(z1)
    t = max(0.0, w0 - a2, w1 - b2)
    for _ in range(_MAX_ITER):
        g0 = w0 / (t + a2)
        g1 = w1 / (t + b2)
        g = g0 * g0 + g1 * g1 - 1.0
        if g <= 0.0:
            break
        step = 0.5 * g / (g0 * g0 / (t + a2) + g1 * g1 / (t + b2))
        t += step
        if step <= _STEP_RTOL * (t + b2):
            break
    x0 = a2 * z0 / (t + a2)
    x1 = b2 * z1 / (t + b2)
    # Newton stops within rounding of the root; this last rescale (a relative change of order
    # 1e-16) puts the point on the boundary to machine precision.
    k = 1.0 / math.sqrt(x0 * x0 / a2 + x1 * x1 / b2)
    x0 *= k
    x1 *= k
    return ca * x0 - sa * x1, sa * x0 + ca * x1


@compiled
def _closest_on_ellipses(q: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        qa, qb, qc = q[k, 0, 0], q[k, 0, 1], q[k, 1, 1]
        out[k, 0], out[k, 1] = closest_on_ellipse(qa, qb, qc, y[k, 0], y[k, 1])
    return out


def closest_on_ellipses(q: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:func:`closest_on_ellipse` for many points.

    Args:
        q: quadratic forms Q, shape (K, 2, 2), symmetric positive definite.
        y: points outside their ellipse, shape (K, 2).

    Returns:
        Closest boundary points, shape (K, 2).
    """
    return _closest_on_ellipses(as_float_array(q), as_float_array(y))
