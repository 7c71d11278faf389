"""An independent search for a point's place along a cylinder (docs/design.md §3.10), for the
tests: numpy over every (point, segment) pair at once, its candidates ranked by one lexsort,
where ``sct_sim.constraints.sweep.place`` walks the planes of one point in compiled code.

Both evaluate F_i = (p − μ_i)·t_i and the segment roots with the same elementwise formulas, so
on the same geometry they agree bit for bit; the ranking is the specification of the tie
rules: the nearest centre, of equal ones the lowest segment, an end only when strictly nearer.
"""

import numpy as np


def _roots(a, b, c):
    """Root in [0, 1] of c + b u + a u² that changes sign on [0, 1] (the stable form)."""
    sq = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
    qq = -0.5 * (b + np.copysign(sq, b))
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = np.where(qq != 0.0, c / qq, 0.0)
        u2 = np.where(a != 0.0, qq / a, np.inf)
    d1 = np.maximum(np.maximum(-u1, u1 - 1.0), 0.0)
    d2 = np.maximum(np.maximum(-u2, u2 - 1.0), 0.0)
    return np.clip(np.where(d2 < d1, u2, u1), 0.0, 1.0)


def places(centers, tangents, p):
    """(j, u, shift) of each of the (K, 3) points ``p`` along the directrix ``centers`` with
    unit ``tangents``."""
    c, t = centers, tangents
    n_seg = len(c) - 1
    d, m = np.diff(c, axis=0), np.diff(t, axis=0)
    k = np.einsum("ij,ij->i", c, t)
    dt, dm = np.einsum("ij,ij->i", d, t[:-1]), np.einsum("ij,ij->i", d, m)
    x, y, z = p[:, :1], p[:, 1:2], p[:, 2:]
    f = x * t[:, 0] + y * t[:, 1] + z * t[:, 2] - k  # (K, N), term by term
    pos = f >= 0.0
    kk, jj = np.nonzero(pos[:, :-1] != pos[:, 1:])  # F changes sign across segment j
    q = p[kk] - c[jj]
    mj = m[jj]
    b = q[:, 0] * mj[:, 0] + q[:, 1] * mj[:, 1] + q[:, 2] * mj[:, 2] - dt[jj]
    uu = _roots(-dm[jj], b, f[kk, jj])
    dj = d[jj]
    v = np.stack([q[:, i] - uu * dj[:, i] for i in range(3)], axis=1)
    ks, ke = np.flatnonzero(~pos[:, 0]), np.flatnonzero(pos[:, -1])
    k_all = np.concatenate([kk, ks, ke])
    j_all = np.concatenate([jj, np.zeros(len(ks), int), np.full(len(ke), n_seg - 1)])
    u_all = np.concatenate([uu, np.zeros(len(ks)), np.ones(len(ke))])
    s_all = np.concatenate([np.zeros(len(kk)), f[ks, 0], f[ke, -1]])
    w = np.concatenate([v, p[ks] - c[0], p[ke] - c[-1]])
    d2 = w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2]
    # Segments come first in increasing j, then the first end, then the last: a stable sort on
    # (point, distance) keeps that order among equal distances.
    order = np.lexsort((d2, k_all))
    ranked = k_all[order]
    first = order[np.concatenate([[True], ranked[1:] != ranked[:-1]])]
    return j_all[first], u_all[first], s_all[first]
