"""Exercise 2 — solution."""

import numpy as np


def lrp_update(p, k, success, beta=0.5, gamma=0.6):
    p = np.asarray(p, dtype=float)
    M = len(p)
    others = np.arange(M) != k
    new = p.copy()
    if success:
        new[k] = p[k] + beta * (1 - p[k])
        new[others] = (1 - beta) * p[others]
    else:
        new[k] = (1 - gamma) * p[k]
        new[others] = gamma / (M - 1) + (1 - gamma) * p[others]
    return new
