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


def rk4(f, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of x' = f(x)."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def simulate(x0, duration: float, h: float = 0.02, mu: float = 0.5, eps: float = 0.0,
             s: float = 1.0, i1: float = -0.3, i2: float = 0.3) -> np.ndarray:
    """States of one cell every ``h`` (cell time units) for ``duration``; shape (n + 1, 2).

    Classical RK4 (:func:`rk4`) on :func:`derivative`, written out on plain floats: a
    lone cell has two states, and numpy's cost per call would be most of the work.
    """
    (a11, a12), (a21, a22) = template_matrix(mu, eps, s).tolist()

    def f(x1: float, x2: float) -> tuple[float, float]:
        y1 = 0.5 * (abs(x1 + 1.0) - abs(x1 - 1.0))
        y2 = 0.5 * (abs(x2 + 1.0) - abs(x2 - 1.0))
        return -x1 + a11 * y1 + a12 * y2 + i1, -x2 + a21 * y1 + a22 * y2 + i2

    n = int(round(duration / h))
    x1, x2 = (float(v) for v in np.asarray(x0, dtype=float).reshape(2))
    out = [(x1, x2)]
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(n):
        k1 = f(x1, x2)
        k2 = f(x1 + half * k1[0], x2 + half * k1[1])
        k3 = f(x1 + half * k2[0], x2 + half * k2[1])
        k4 = f(x1 + h * k3[0], x2 + h * k3[1])
        x1 += sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        x2 += sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        out.append((x1, x2))
    return np.array(out)


@lru_cache(maxsize=256)
def has_limit_cycle(mu: float, eps: float, s: float, i1: float, i2: float,
                    duration: float = 200.0) -> bool:
    """True when a cell started near the origin ends on a sustained oscillation."""
    xs = simulate((0.05, 0.05), duration, h=0.05, mu=mu, eps=eps, s=s, i1=i1, i2=i2)
    tail = xs[len(xs) // 2:]
    crossings = np.count_nonzero((tail[:-1, 0] < 0) & (tail[1:, 0] >= 0))
    return crossings >= 3 and np.ptp(tail[:, 0]) > 0.5
