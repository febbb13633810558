"""A cell as the CNN CPG network reads it: its template, read off its own definition.

A cell is any module or object with the two functions of :mod:`~mmb_lite.control.cnn_cell`
(the built-in one), e.g. a student's exercise-1 file::

    output(x)                              the output y, elementwise
    derivative(x, mu, eps, s, i1, i2)      (x1', x2') at x = (x1, x2)
    KINKS                                  optional: where y bends (default -1 and +1)

The network couples cells through their outputs, so it needs each cell in the CNN form

    x' = -x + A y(x) + i          A: the cell's feedback template (2, 2); i: its bias (2,)

Nothing here restates the paper's equations: :func:`read_template` *evaluates* the cell's
``derivative`` (at x = 0 for i, and with the biases at 0 at the unit vectors of y for the
columns of A), then checks that ``-x + A y(x) + i`` reproduces the derivative at 32
points across every region. :func:`output_pieces` reads the affine pieces of ``y``
between the kinks off the output function (what the exact integrator steps, here for a
lone cell in :func:`lone_cell_oscillates`). For the built-in cell both readings are
exact: A = [[1 + mu + eps, -s], [s, 1 + mu - eps]] and the pieces -1, x, 1 come out bit
for bit (when 1 + mu +- eps >= 0.5; below that the diagonal of A may differ from the
formula in its last bit, as the derivative's own sum -x1 + (1 + mu + eps) y1 rounds).

Usage::

    cell = load_cell("tutorials/exercises/solutions/ex1_cnn_cell.py")
    A, i = read_template(cell, mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3)
    CNNCPG(gait="tripod", cycle_s=0.6667, cell=cell)        # mmb_lite.control.cnn_cpg
"""

from __future__ import annotations

import importlib.util
import sys
from functools import lru_cache
from pathlib import Path
from types import ModuleType

import numpy as np

from . import cnn_cell
from .integrate import AffinePieces, PiecewiseAffine, affine_pieces

_PROBES = np.random.default_rng(20).uniform(-3.0, 3.0, (32, 2))   # fixed points for the check


def describe(cell) -> str:
    """How to name ``cell`` in a message: its file, module or type."""
    where = getattr(cell, "__file__", None)
    return where or getattr(cell, "__name__", None) or type(cell).__name__


def load_cell(path) -> ModuleType:
    """Import the cell module in the file ``path`` (its folder is on ``sys.path`` while it
    loads, so it may import the helpers beside it)."""
    path = Path(path).resolve()
    spec = importlib.util.spec_from_file_location(f"cell_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ValueError(f"{path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(path.parent))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(path.parent))
    for name in ("output", "derivative"):
        if not callable(getattr(module, name, None)):
            raise ValueError(f"{path}: a cell defines output(x) and derivative(x, mu, eps, s, i1, i2); "
                             f"{name} is missing")
    return module


@lru_cache(maxsize=256)
def read_template(cell, mu: float, eps: float, s: float, i1: float, i2: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, i)`` with ``cell.derivative(x) = -x + A cell.output(x) + i``; read-only arrays.

    Raises ValueError when the derivative is not of that form (the CPG could not couple
    such cells through their outputs).
    """
    def f(x, b1=i1, b2=i2):
        return np.asarray(cell.derivative(np.asarray(x, dtype=float), mu=mu, eps=eps, s=s, i1=b1, i2=b2),
                          dtype=float)

    y = cell.output
    zero, units = np.zeros(2), np.eye(2)
    y0 = np.asarray(y(zero), dtype=float)
    g0 = f(zero, 0.0, 0.0) + zero                      # A y(0) with the biases at 0
    A = np.empty((2, 2))
    for j in range(2):
        dy = float(np.asarray(y(units[j]), dtype=float)[j] - y0[j])
        if dy == 0.0:
            raise ValueError(f"cell {describe(cell)}: its output is flat between 0 and 1, "
                             "so its template cannot be read")
        A[:, j] = (f(units[j], 0.0, 0.0) + units[j] - g0) / dy
    i = f(zero) + zero - A @ y0
    for x in _PROBES:
        got, want = f(x), -x + A @ np.asarray(y(x), dtype=float) + i
        if got.shape != (2,) or not np.allclose(got, want, rtol=1e-9, atol=1e-9):
            raise ValueError(f"cell {describe(cell)}: its derivative is not -x + A y(x) + i (at x = {x}: "
                             f"{got} against {want}); the CNN CPG couples cells through their outputs")
    for a in (A, i):
        a.flags.writeable = False
    return A, i


@lru_cache(maxsize=64)
def output_pieces(cell) -> AffinePieces | None:
    """The affine pieces of ``cell.output`` between its ``KINKS`` (default those of
    :mod:`~mmb_lite.control.cnn_cell`), read off the function; None when it is not
    piece-wise affine there (then only RK4 can integrate a network of such cells)."""
    return affine_pieces(cell.output, getattr(cell, "KINKS", cnn_cell.KINKS))


@lru_cache(maxsize=256)
def lone_cell_oscillates(cell, mu: float, eps: float, s: float, i1: float, i2: float,
                         duration: float = 200.0) -> bool:
    """Whether a lone ``cell`` (None: :mod:`~mmb_lite.control.cnn_cell`) started at
    (0.05, 0.05) ends on a sustained oscillation (:func:`cnn_cell.oscillates
    <mmb_lite.control.cnn_cell.oscillates>`) after ``duration``, in steps of 0.05.

    The check every CPG makes on its cell. The cell is stepped exactly when its output is
    piece-wise linear (:class:`~mmb_lite.control.integrate.PiecewiseAffine` on its
    template and output pieces, ``x' = A y(x) + i - x``), by RK4
    (:func:`cnn_cell.simulate <mmb_lite.control.cnn_cell.simulate>`) otherwise;
    ``tests/test_cpg.py`` checks both give the same answer.
    """
    cell = cnn_cell if cell is None else cell
    n, h = int(round(duration / 0.05)), 0.05
    pieces = output_pieces(cell)
    if pieces is None:
        return cnn_cell.oscillates(cnn_cell.simulate((0.05, 0.05), duration, h, mu, eps, s, i1, i2, cell=cell)[1:, 0])
    A, i = read_template(cell, mu, eps, s, i1, i2)
    exact = PiecewiseAffine(A, i, 1.0, pieces)
    x = np.array([0.05, 0.05])
    x1 = np.empty(n)
    for k in range(n):
        x = exact.step(x, h)
        x1[k] = x[0]
    return cnn_cell.oscillates(x1)
