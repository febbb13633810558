"""The CNN cell: the two-state oscillator of the Arena-Fortuna-Frasca CPG.

Each cell has two states x = (x1, x2) and the piece-wise linear output

    y = 0.5 (|x + 1| - |x - 1|)          (saturates at -1 and +1)

and obeys

    x1' = -x1 + (1 + mu + eps) y1 - s y2 + i1
    x2' = -x2 + s y1 + (1 + mu - eps) y2 + i2

In the linear region the Jacobian is [[mu, -s], [s, mu]]: for mu > 0 an unstable focus
whose trajectories the saturation bounds into a limit cycle, turning counter-clockwise
in the (x1, x2) plane. The checked set mu = 0.5, eps = 0, s = 1, i1 = -0.3, i2 = 0.3
oscillates with x1 > 0 for about 28% of the period. Not every set does: mu = 0.7 with the
same biases settles to an equilibrium — :func:`has_limit_cycle` tells.

The functions here are pure and vectorised over any leading shape ``(..., 2)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .integrate import PiecewiseAffine, rk4_step


def output(x: np.ndarray) -> np.ndarray:
    """Piece-wise linear output y = 0.5(|x+1| - |x-1|), elementwise."""
    x = np.asarray(x, dtype=float)
    return 0.5 * (np.abs(x + 1.0) - np.abs(x - 1.0))


def template_matrix(mu: float, eps: float, s: float) -> np.ndarray:
    """The cell's feedback template A, so that x' = -x + A y + i; shape (2, 2)."""
    return np.array([[1.0 + mu + eps, -s], [s, 1.0 + mu - eps]])


def derivative(x: np.ndarray, mu: float = 0.5, eps: float = 0.0, s: float = 1.0,
               i1: float = -0.3, i2: float = 0.3) -> np.ndarray:
    """Time derivative of a cell's state, shape ``(..., 2)`` in and out."""
    y = output(x)
    return -np.asarray(x, dtype=float) + y @ template_matrix(mu, eps, s).T + np.array([i1, i2])


def simulate(x0, duration: float, h: float = 0.02, mu: float = 0.5, eps: float = 0.0,
             s: float = 1.0, i1: float = -0.3, i2: float = 0.3) -> np.ndarray:
    """States of one cell every ``h`` (cell time units) for ``duration``; shape (n + 1, 2).

    Classical RK4 (:func:`~mmb_lite.control.integrate.rk4_step`) on :func:`derivative`.
    """
    A_T, bias = template_matrix(mu, eps, s).T, np.array([i1, i2])

    def f(x: np.ndarray) -> np.ndarray:      # derivative(), with A and i built once
        return -x + np.minimum(np.maximum(x, -1.0), 1.0) @ A_T + bias

    n = int(round(duration / h))
    out = np.empty((n + 1, 2))
    out[0] = x = np.asarray(x0, dtype=float).reshape(2)
    for k in range(1, n + 1):
        out[k] = x = rk4_step(f, x, h)
    return out


@lru_cache(maxsize=256)
def has_limit_cycle(mu: float, eps: float, s: float, i1: float, i2: float,
                    duration: float = 200.0) -> bool:
    """True when a cell started near the origin ends on a sustained oscillation.

    Integrated exactly (:class:`~mmb_lite.control.integrate.PiecewiseAffine`: the cell is
    ``x' = A y(x) + i - x``, affine between the kinks of y) in steps of 0.05: a check
    every scenario load makes, ten times cheaper than :func:`simulate`'s RK4 on numpy.
    """
    cell = PiecewiseAffine(template_matrix(mu, eps, s), np.array([i1, i2]), tau=1.0)
    h = 0.05
    x = np.array([0.05, 0.05])
    n = int(round(duration / h))
    x1 = np.empty(n)
    for k in range(n):
        x = cell.step(x, h)
        x1[k] = x[0]
    tail = x1[n // 2:]
    crossings = np.count_nonzero((tail[:-1] < 0) & (tail[1:] >= 0))
    return crossings >= 3 and np.ptp(tail) > 0.5
