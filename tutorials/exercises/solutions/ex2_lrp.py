"""Exercise 2 — solution."""

import numpy as np


def lrp_update(p, i, success, beta=0.5, gamma=0.6):
    """Eqs. (2)-(3) after the instantiation at index i of p (k = i + 1) was chosen."""
    p = np.asarray(p, dtype=float)
    M = len(p)
    others = np.arange(M) != i
    new = p.copy()
    if success:
        new[i] = p[i] + beta * (1 - p[i])
        new[others] = (1 - beta) * p[others]
    else:
        new[i] = (1 - gamma) * p[i]
        new[others] = gamma / (M - 1) + (1 - gamma) * p[others]
    return new
