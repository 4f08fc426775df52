"""Linear-systems helpers: zero-order-hold discretisation and the discrete Riccati solution."""
from __future__ import annotations

import numpy as np
import scipy.linalg


def discretize(a: np.ndarray, b: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH: [Ad Bd; 0 I] = expm([A B; 0 0] ts)."""
    n, m = a.shape[0], b.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = scipy.linalg.expm(block * ts)
    return e[:n, :n], e[:n, n:]


def dlqr(ad: np.ndarray, bd: np.ndarray, q: np.ndarray, r: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """P = DARE(Ad, Bd, Q, R) and K with u = −K z minimising Σ zᵀQz + uᵀRu."""
    p = scipy.linalg.solve_discrete_are(ad, bd, q, r)
    k = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
    return p, k
