"""Exercise 2 — the linear reward-penalty update, eqs. (2)-(3) of the paper.

If instantiation k was chosen and the critic says success:
    p_k <- p_k + beta (1 - p_k),          p_l <- (1 - beta) p_l            (l != k)
and on failure:
    p_k <- (1 - gamma) p_k,               p_l <- gamma/(M-1) + (1 - gamma) p_l

Return a *new* array; do not change ``p``.
Check your work: python tutorials/exercises/check.py ex2 tutorials/exercises/ex2_lrp.py
(public test vectors and property checks; the teacher's grader adds hidden random cases).
"""

import numpy as np

from _gap import gap


def lrp_update(p, k, success, beta=0.5, gamma=0.6):
    p = np.asarray(p, dtype=float)
    M = len(p)
    new = p.copy()
    # >>> EXERCISE: fill new[] according to eqs. (2)-(3), then return it
    return gap("lrp_update")
