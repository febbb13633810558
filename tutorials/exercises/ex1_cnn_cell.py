"""Exercise 1 — the CNN cell.

Write the cell's output function and its time derivative (lesson 1):

    y = 0.5 (|x + 1| - |x - 1|)
    x1' = -x1 + (1 + mu + eps) y1 - s y2 + i1
    x2' = -x2 + s y1 + (1 + mu - eps) y2 + i2

Both must work on numpy arrays; ``derivative`` takes x of shape (2,) and returns shape (2,).
Check your work: python tutorials/exercises/check.py ex1 tutorials/exercises/ex1_cnn_cell.py
(public test vectors and property checks; the teacher's grader adds hidden random cases).
"""

import numpy as np

from _gap import gap


def output(x):
    """The piece-wise linear output, elementwise."""
    # >>> EXERCISE: replace the line below
    return gap("output(x)")


def derivative(x, mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3):
    """(x1', x2') of one cell at state x = (x1, x2)."""
    x = np.asarray(x, dtype=float)
    y = output(x)
    # >>> EXERCISE: replace the line below (use y[0], y[1], x[0], x[1])
    return gap("derivative(x, ...)")
