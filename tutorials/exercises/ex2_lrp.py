"""Exercise 2 — the linear reward-penalty update, eqs. (2)-(3) of the paper.

``p`` holds one probability per instantiation, in the paper's order: ``p[i]`` is p_k of
instantiation k = i + 1. If the instantiation at index i was chosen and the critic says
success:
    p[i] <- p[i] + beta (1 - p[i]),       p[l] <- (1 - beta) p[l]            (l != i)
and on failure:
    p[i] <- (1 - gamma) p[i],             p[l] <- gamma/(M-1) + (1 - gamma) p[l]

Return a *new* array; do not change ``p``.
Check your work: python tutorials/exercises/check.py ex2 tutorials/exercises/ex2_lrp.py
(public test vectors and property checks; the teacher's grader adds hidden random cases).
"""

import numpy as np

from _gap import gap


def lrp_update(p, i, success, beta=0.5, gamma=0.6):
    p = np.asarray(p, dtype=float)
    M = len(p)
    new = p.copy()
    # >>> EXERCISE: fill new[] according to eqs. (2)-(3), then return it
    return gap("lrp_update")
