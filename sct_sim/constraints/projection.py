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
"""

from __future__ import annotations

import numpy as np

from sct_sim.constraints.ellipse import closest_on_ellipse, closest_on_ellipses
from sct_sim.constraints.sweep import Section, SweptPlanes

BATCH = 4096  # rows per block in batched queries: bounds the (K, N) temporaries
_REPROJECT = 8  # re-projections of a result whose own place judges it outside (project_one)
_PULL_STEPS = 40  # bisection steps of the last resort towards the directrix (2⁻⁴⁰ of the radius)
CONSISTENT_TOL = 1e-9  # the result must pass contains() at its default tolerance
_KEPT_R2 = (1.0 + CONSISTENT_TOL) ** 2


def _r2(yy: np.ndarray, qv: np.ndarray) -> np.ndarray:
    y0, y1 = yy[:, 0], yy[:, 1]
    return qv[:, 0] * y0 * y0 + 2.0 * qv[:, 1] * y0 * y1 + qv[:, 2] * y1 * y1


def contains_one(planes: SweptPlanes, length: float, p: np.ndarray, tol: float) -> bool:
    """Whether one point is between the end planes (within ``tol · length``) and inside its
    section (normalized radius within 1 + ``tol``)."""
    sec = planes.section_one(p)
    y0, y1 = sec.y0, sec.y1
    r2 = sec.qa * y0 * y0 + 2.0 * sec.qb * y0 * y1 + sec.qc * y1 * y1
    return abs(sec.shift) <= tol * length and r2 <= (1.0 + tol) ** 2


def contains_batch(planes: SweptPlanes, length: float, p: np.ndarray, tol: float) -> np.ndarray:
    """:func:`contains_one` for (K, 3) points."""
    out = []
    for start in range(0, len(p), BATCH):
        _, _, shift, _, _, _, _, yy, qv = planes.section_batch(p[start : start + BATCH])
        out.append((np.abs(shift) <= tol * length) & (_r2(yy, qv) <= (1.0 + tol) ** 2))
    return np.concatenate(out)


def _moved(sec: Section, r2: float) -> np.ndarray:
    """The point of ``sec`` moved into its section: its base (clamped onto the end plane) if
    that is inside, else base + B (y' − y) with y' the closest boundary point (only the
    in-plane offset moves, the component along n is kept)."""
    base = sec.base
    if r2 <= 1.0:
        return np.array(base)
    y0, y1 = sec.y0, sec.y1
    z0, z1 = closest_on_ellipse(sec.qa, sec.qb, sec.qc, y0, y1)
    e, f = sec.e1, sec.e2
    dy0, dy1 = z0 - y0, z1 - y1
    return np.array(
        [base[0] + dy0 * e[0] + dy1 * f[0], base[1] + dy0 * e[1] + dy1 * f[1],
         base[2] + dy0 * e[2] + dy1 * f[2]]
    )  # fmt: skip


def _project_step(planes: SweptPlanes, length: float, p: np.ndarray) -> np.ndarray | None:
    """One projection in the section plane at p's place; None if p is inside."""
    sec = planes.section_one(p)
    y0, y1 = sec.y0, sec.y1
    r2 = sec.qa * y0 * y0 + 2.0 * sec.qb * y0 * y1 + sec.qc * y1 * y1
    # What contains() accepts stays where it is: a boundary or end-plane point moved by
    # rounding (1e-17) can get another place, where a bend puts it millimetres outside.
    if r2 <= _KEPT_R2 and abs(sec.shift) <= CONSISTENT_TOL * length:
        return None
    return _moved(sec, r2)


def project_one(planes: SweptPlanes, length: float, p: np.ndarray) -> np.ndarray:
    """The admissible point for one target (module docstring)."""
    q = _project_step(planes, length, p)
    if q is None:
        return p.copy()
    # A point farther out than the local radius of curvature lies in several section
    # planes. Its boundary point in the plane of its own place can have a place with a
    # nearer centre, where it is outside the section (contains() judges it there): then
    # project again from that place. This settles within one or two steps (at most two
    # of 75 000 random points around the shipped tubes); should it not, the point is
    # pulled in along its section plane towards the directrix, which is always inside.
    # The first check usually passes, and it leaves q's section cached for the tick's next
    # questions about the target (its orientation and progress).
    for _ in range(_REPROJECT):
        stepped = _project_step(planes, length, q)  # None: q is inside (as contains() judges)
        if stepped is None:
            return q
        q = stepped
    if contains_one(planes, length, q, CONSISTENT_TOL):
        return q
    return _pull_in(planes, length, q)


def _pull_in(planes: SweptPlanes, length: float, p: np.ndarray) -> np.ndarray:
    """The admissible point nearest p on the segment from its directrix point c(u) to it
    (bisection; c(u) is inside), for a point projection did not settle."""
    sec = planes.section_one(p)
    base = np.array(sec.base)
    centre = base - np.array(sec.offset)
    lo, hi = 0.0, 1.0
    for _ in range(_PULL_STEPS):
        mid = 0.5 * (lo + hi)
        if contains_one(planes, length, centre + mid * (base - centre), CONSISTENT_TOL):
            lo = mid
        else:
            hi = mid
    return centre + lo * (base - centre)


def project_batch(planes: SweptPlanes, length: float, p: np.ndarray) -> np.ndarray:
    """:func:`project_one` for (K, 3) points, vectorized; the few results judged outside at
    their own place go through :func:`project_one`."""
    out, moved = [], []
    for start in range(0, len(p), BATCH):
        rows = p[start : start + BATCH]
        _, _, shift, base, e, e2, _, yy, qv = planes.section_batch(rows)
        r2 = _r2(yy, qv)
        outside = r2 > 1.0
        target = yy.copy()
        if outside.any():
            q2 = np.stack([qv[outside, :2], qv[outside, 1:]], axis=1)
            target[outside] = closest_on_ellipses(q2, yy[outside])
        dy = target - yy
        block = base + dy[:, :1] * e + dy[:, 1:] * e2
        kept = (r2 <= _KEPT_R2) & (
            np.abs(shift) <= CONSISTENT_TOL * length
        )  # as in _project_step: what contains() accepts stays
        block[kept] = rows[kept]
        out.append(block)
        moved.append(~kept)
    res, changed = np.concatenate(out), np.flatnonzero(np.concatenate(moved))
    if changed.size:  # a result judged outside at its own place: see project_one
        bad = changed[~contains_batch(planes, length, res[changed], CONSISTENT_TOL)]
        for k in bad.tolist():
            res[k] = project_one(planes, length, p[k])
    return res
