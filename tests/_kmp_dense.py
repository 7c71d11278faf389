"""Dense reference formulas for the KMP tests, written independently of sct_sim.learning.

Everything here builds the full ND×ND matrices with np.kron / scipy.linalg.block_diag and uses
np.linalg.inv, exactly as the paper writes eqs (1)-(7).
"""

import numpy as np
from scipy.linalg import block_diag


def matern52(a, b, l):
    r = np.abs(np.subtract.outer(np.asarray(a, float), np.asarray(b, float)))
    return (1 + np.sqrt(5) * r / l + 5 * r**2 / (3 * l**2)) * np.exp(-np.sqrt(5) * r / l)


def random_spd(rng, n, d, scale=0.1, jitter=1e-3):
    a = rng.normal(size=(n, d, d))
    return scale * a @ a.transpose(0, 2, 1) + jitter * np.eye(d)


class DenseKMP:
    """Eqs (1), (2), (3) with explicit inverses of the full block matrices."""

    def __init__(self, s, mu, sigma, lam1=0.25, lam2=0.25, alpha=0.75, kern=None):
        self.kern = kern or (lambda a, b: matern52(a, b, 0.2))
        self.s, self.mu, self.sigma = np.asarray(s), np.asarray(mu), np.asarray(sigma)
        self.n, self.d = self.mu.shape
        self.I = np.eye(self.d)
        K = np.kron(self.kern(self.s, self.s), self.I)
        S = block_diag(*self.sigma)
        self.psi1 = np.linalg.inv(K + lam1 * S)
        self.psi2 = np.linalg.inv(K + lam2 * S)
        self.alpha = alpha

    def kstar(self, q):  # D × ND
        return np.kron(self.kern([q], self.s), self.I)

    def mean(self, q):
        return self.kstar(q) @ self.psi1 @ self.mu.ravel()

    def cov(self, q):
        ks = self.kstar(q)
        kss = np.kron(self.kern([q], [q]), self.I)
        return self.alpha * (kss - ks @ self.psi2 @ ks.T)

    def projector(self, q, s_hat):
        k_hat_star = np.kron(self.kern([q], [s_hat]), self.I)  # D × D
        K_hat = np.kron(self.kern(self.s, [s_hat]), self.I)  # ND × D
        return k_hat_star - self.kstar(q) @ self.psi1 @ K_hat

    def mean_plain(self, q, actions):
        """Eq (6): sum of independent projector actions."""
        return self.mean(q) + sum(self.projector(q, sh) @ xi for sh, xi in actions)

    def mean_decorrelated(self, q, actions):
        """Eq (7), with the selection matrices S_j written out."""
        out = self.mean(q)
        for sh, xi in actions:
            P = self.projector(q, sh)
            for j in range(self.d):
                S_j = np.zeros((self.d, self.d))
                S_j[j, j] = 1.0
                xi_j = np.zeros(self.d)
                xi_j[j] = xi[j]
                out = out + S_j @ P @ xi_j
        return out
