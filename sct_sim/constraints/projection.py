"""Containment and projection onto a generalized cylinder (docs/design.md §3.10).

A point is inside when it lies between the end planes and its in-plane offset y at its place
(:mod:`sct_sim.constraints.sweep`) satisfies yᵀ Q y ≤ 1. Projection leaves inside points
unchanged. Outside ones keep their place along Γ (their component along the plane's normal n(u)
is untouched) and only their in-plane offset moves to the exact closest point of the section
ellipse (:mod:`sct_sim.constraints.ellipse`). Behind the first end plane or beyond the last the
point is first clamped onto that end plane, then into its end section, so the target can never
be driven past the ends of the constraint (e.g. through the object).

Far outside a bend the boundary point found in one plane can have its own place in another
plane, with a nearer centre, where it is outside the section; it is then projected again from
that place until its own place holds it (one or two steps), so every result passes
``contains`` and projecting it again changes nothing: the map is idempotent.

Everything here is compiled (:mod:`sct_sim.compiled`); a block of points is a loop
over the one-point functions.
"""

from __future__ import annotations

import numpy as np

from sct_sim.compiled import compiled
from sct_sim.constraints.ellipse import closest_on_ellipse
from sct_sim.constraints.sweep import section

_REPROJECT = 8  # re-projections of a result whose own place judges it outside
_PULL_STEPS = 40  # bisection steps of the last resort towards the directrix (2⁻⁴⁰ of the radius)
CONSISTENT_TOL = 1e-9  # the result must pass contains() at its default tolerance
_KEPT_R2 = (1.0 + CONSISTENT_TOL) ** 2


@compiled
def contains_one(
    planes: np.ndarray, segments: np.ndarray, length: float, x: float, y: float, z: float,
    tol: float,
) -> bool:  # fmt: skip
    """Whether one point is between the end planes (within ``tol · length``) and inside its
    section (normalized radius within 1 + ``tol``)."""
    sec = section(planes, segments, x, y, z)
    y0, y1, qa, qb, qc = sec[15], sec[16], sec[17], sec[18], sec[19]
    r2 = qa * y0 * y0 + 2.0 * qb * y0 * y1 + qc * y1 * y1
    return abs(sec[2]) <= tol * length and r2 <= (1.0 + tol) ** 2


@compiled
def _project_step(
    planes: np.ndarray, segments: np.ndarray, length: float, x: float, y: float, z: float
) -> tuple[bool, float, float, float]:
    """(moved, the point) of one projection in the section plane at p's place: what contains()
    accepts stays where it is (a boundary or end-plane point moved by rounding, 1e-17, can get
    another place, where a bend puts it millimetres outside). Otherwise the base (p clamped
    onto the end plane) if that is inside, else base + B (y' − y) with y' the closest boundary
    point (only the in-plane offset moves; the component along n is kept)."""
    sec = section(planes, segments, x, y, z)
    shift, bx, by, bz = sec[2], sec[3], sec[4], sec[5]
    y0, y1, qa, qb, qc = sec[15], sec[16], sec[17], sec[18], sec[19]
    r2 = qa * y0 * y0 + 2.0 * qb * y0 * y1 + qc * y1 * y1
    if r2 <= _KEPT_R2 and abs(shift) <= CONSISTENT_TOL * length:
        return False, x, y, z
    if r2 <= 1.0:
        return True, bx, by, bz
    z0, z1 = closest_on_ellipse(qa, qb, qc, y0, y1)
    dy0, dy1 = z0 - y0, z1 - y1
    return (
        True,
        bx + dy0 * sec[6] + dy1 * sec[9],
        by + dy0 * sec[7] + dy1 * sec[10],
        bz + dy0 * sec[8] + dy1 * sec[11],
    )


@compiled
def _pull_in(
    planes: np.ndarray, segments: np.ndarray, length: float, x: float, y: float, z: float
) -> tuple[float, float, float]:
    """The admissible point nearest p on the segment from its directrix point c(u) to its base
    (bisection; c(u) is inside), for a point projection did not settle."""
    sec = section(planes, segments, x, y, z)
    bx, by, bz = sec[3], sec[4], sec[5]
    cx, cy, cz = bx - sec[12], by - sec[13], bz - sec[14]
    lo, hi = 0.0, 1.0
    for _ in range(_PULL_STEPS):
        mid = 0.5 * (lo + hi)
        mx, my, mz = cx + mid * (bx - cx), cy + mid * (by - cy), cz + mid * (bz - cz)
        if contains_one(planes, segments, length, mx, my, mz, CONSISTENT_TOL):
            lo = mid
        else:
            hi = mid
    return cx + lo * (bx - cx), cy + lo * (by - cy), cz + lo * (bz - cz)


@compiled
def project_one(
    planes: np.ndarray, segments: np.ndarray, length: float, x: float, y: float, z: float
) -> tuple[float, float, float]:
    """The admissible point for one target (module docstring)."""
    moved, qx, qy, qz = _project_step(planes, segments, length, x, y, z)
    if not moved:
        return x, y, z
    # A point farther out than the local radius of curvature lies in several section
    # planes. Its boundary point in the plane of its own place can have a place with a
    # nearer centre, where it is outside the section (contains() judges it there): then
    # project again from that place. This settles within one or two steps (at most two
    # of 75 000 random points around the shipped tubes); should it not, the point is
    # pulled in along its section plane towards the directrix, which is always inside.
    for _ in range(_REPROJECT):
        moved, rx, ry, rz = _project_step(planes, segments, length, qx, qy, qz)
        if not moved:  # q is inside, as contains() judges it
            return qx, qy, qz
        qx, qy, qz = rx, ry, rz
    if contains_one(planes, segments, length, qx, qy, qz, CONSISTENT_TOL):
        return qx, qy, qz
    return _pull_in(planes, segments, length, qx, qy, qz)


@compiled
def project_batch(
    planes: np.ndarray, segments: np.ndarray, length: float, p: np.ndarray
) -> np.ndarray:
    """:func:`project_one` for (K, 3) points."""
    out = np.empty_like(p)
    for k in range(p.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = project_one(
            planes, segments, length, p[k, 0], p[k, 1], p[k, 2]
        )
    return out


@compiled
def contains_batch(
    planes: np.ndarray, segments: np.ndarray, length: float, p: np.ndarray, tol: float
) -> np.ndarray:
    """:func:`contains_one` for (K, 3) points."""
    out = np.empty(p.shape[0], dtype=np.bool_)
    for k in range(p.shape[0]):
        out[k] = contains_one(planes, segments, length, p[k, 0], p[k, 1], p[k, 2], tol)
    return out
