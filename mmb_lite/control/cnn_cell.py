"""The CNN cell: the two-state oscillator of the Arena-Fortuna-Frasca CPG.

This module is *the* definition of the cell: every CPG path is built from
:func:`output` and :func:`derivative` (the CNN CPG calls the output at every RK4 step,
reads the cell's template off the derivative and the exact integrator's pieces off the
output; :mod:`mmb_lite.control.cell_template`). Each cell has two states x = (x1, x2) and
the piece-wise linear output

    y = 0.5 (|x + 1| - |x - 1|)          (saturates at -1 and +1: the kinks, :data:`KINKS`)

and obeys

    x1' = -x1 + (1 + mu + eps) y1 - s y2 + i1
    x2' = -x2 + s y1 + (1 + mu - eps) y2 + i2

In the linear region the Jacobian is [[mu, -s], [s, mu]]: for mu > 0 an unstable focus
whose trajectories the saturation bounds into a limit cycle, turning counter-clockwise
in the (x1, x2) plane. The checked set mu = 0.5, eps = 0, s = 1, i1 = -0.3, i2 = 0.3
oscillates with x1 > 0 for about 28% of the period. Not every set does: mu = 0.7 with the
same biases settles to an equilibrium — :func:`has_limit_cycle` tells.

Another cell — your exercise-1 file, say — is any module or object with ``output(x)`` and
``derivative(x, mu, eps, s, i1, i2)`` (and ``KINKS`` if its output bends elsewhere than
at -1 and +1). Run it with ``simulate(..., cell=it)`` or put it in a CPG with
``CNNCPG(..., cell=it)`` (:mod:`mmb_lite.control.cnn_cpg`).

The functions here are pure and vectorised over any leading shape ``(..., 2)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .integrate import rk4_trajectory

KINKS = (-1.0, 1.0)
"""Where the output bends: it is affine between these points (the exact integrator's regions)."""


def output(x: np.ndarray) -> np.ndarray:
    """The piece-wise linear output y = 0.5(|x+1| - |x-1|), elementwise.

    It is x clipped to [-1, 1], and computed so: the same function, exact in floats
    (y = x bit for bit where |x| <= 1, where the sum of absolute values rounds, e.g. to 0
    for |x| < 1e-17).
    """
    return np.minimum(np.maximum(x, -1.0), 1.0)


def template_matrix(mu: float, eps: float, s: float) -> np.ndarray:
    """The cell's feedback template A, so that x' = -x + A y + i; shape (2, 2)."""
    return np.array([[1.0 + mu + eps, -s], [s, 1.0 + mu - eps]])


def derivative(x: np.ndarray, mu: float = 0.5, eps: float = 0.0, s: float = 1.0,
               i1: float = -0.3, i2: float = 0.3) -> np.ndarray:
    """(x1', x2') of a cell at state x = (x1, x2); shape ``(..., 2)`` in and out.

    The two equations above as one: ``x' = -x + A y(x) + i`` with A the
    :func:`template_matrix` and i = (i1, i2).
    """
    A_T, i = _template(mu, eps, s, i1, i2)
    x = np.asarray(x, dtype=float)
    return -x + output(x) @ A_T + i


@lru_cache(maxsize=1024)
def _template(mu: float, eps: float, s: float, i1: float, i2: float) -> tuple[np.ndarray, np.ndarray]:
    """A transposed and i of :func:`derivative`, built once per parameter set (read-only)."""
    A_T, i = template_matrix(mu, eps, s).T, np.array([i1, i2])
    for a in (A_T, i):
        a.flags.writeable = False
    return A_T, i


def simulate(x0, duration: float, h: float = 0.02, mu: float = 0.5, eps: float = 0.0,
             s: float = 1.0, i1: float = -0.3, i2: float = 0.3, cell=None) -> np.ndarray:
    """States of cells every ``h`` (cell time units) for ``duration``.

    ``x0`` is one start, shape (2,), or m starts, shape (m, 2), integrated together; the
    result has shape (n + 1, 2) or (n + 1, m, 2), ``n = round(duration / h)``. Classical RK4
    (:func:`~mmb_lite.control.integrate.rk4_trajectory`) on :func:`derivative`, or on
    ``cell.derivative`` when another ``cell`` is given (m starts need a derivative that
    is vectorised over them).
    """
    f = derivative if cell is None else cell.derivative
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim not in (1, 2) or x0.shape[-1] != 2:
        raise ValueError(f"x0 must have shape (2,) or (m, 2), not {x0.shape}")
    return rk4_trajectory(lambda x: f(x, mu, eps, s, i1, i2), x0, h, int(round(duration / h)))


def oscillates(x1: np.ndarray) -> bool:
    """True when the samples ``x1`` of a cell's first state end on a sustained oscillation:
    over their second half, at least three upward zero crossings and a swing over 0.5."""
    tail = np.asarray(x1)[len(x1) // 2:]
    crossings = np.count_nonzero((tail[:-1] < 0) & (tail[1:] >= 0))
    return bool(crossings >= 3 and np.ptp(tail) > 0.5)


def has_limit_cycle(mu: float, eps: float, s: float, i1: float, i2: float,
                    duration: float = 200.0, cell=None) -> bool:
    """True when a cell (this one, or another ``cell``) started at (0.05, 0.05) ends on a
    sustained oscillation (:func:`oscillates`) after ``duration``, in steps of 0.05.

    Stepped exactly when the cell's output is piece-wise linear, which is several times
    cheaper than :func:`simulate`'s RK4 and what every CPG checks
    (:func:`~mmb_lite.control.cell_template.lone_cell_oscillates`); by :func:`simulate`
    otherwise.
    """
    from .cell_template import lone_cell_oscillates     # it reads cells such as this module

    return lone_cell_oscillates(cell, mu, eps, s, i1, i2, duration)
