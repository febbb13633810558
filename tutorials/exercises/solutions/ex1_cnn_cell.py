"""Exercise 1 — solution."""

import numpy as np


def output(x):
    x = np.asarray(x, dtype=float)
    return 0.5 * (np.abs(x + 1.0) - np.abs(x - 1.0))


def derivative(x, mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3):
    x = np.asarray(x, dtype=float)
    y = output(x)
    return np.array([-x[0] + (1 + mu + eps) * y[0] - s * y[1] + i1,
                     -x[1] + s * y[0] + (1 + mu - eps) * y[1] + i2])
