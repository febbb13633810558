"""Exercise 2, the L_R-P update, eqs. (2)-(3) of the paper."""

import numpy as np

import check as self_check
from check import CheckFailed, first_difference, show


def lrp_update(p, i, success, beta=0.5, gamma=0.6):
    p = np.asarray(p, dtype=float)
    others = np.arange(len(p)) != i
    new = p.copy()
    if success:
        new[i] = p[i] + beta * (1 - p[i])
        new[others] = (1 - beta) * p[others]
    else:
        new[i] = (1 - gamma) * p[i]
        new[others] = gamma / (len(p) - 1) + (1 - gamma) * p[others]
    return new


def _case(rng, success: bool) -> list:
    M = int(rng.integers(2, 12))
    return [rng.dirichlet(np.ones(M)), int(rng.integers(M)), success, float(rng.uniform(0.01, 0.99)),
            float(rng.uniform(0.0, 0.99))]


def public_cases(rng) -> dict:
    cases = [_case(rng, ok) for ok in (True, False) * 4] + [[np.full(8, 1 / 8), 5, True, 0.5, 0.6]]
    return {"lrp_update": [{"args": a, "result": lrp_update(*a)} for a in cases]}


def random_cases(success: bool):
    def check(student, rng):
        cases = [_case(rng, success) for _ in range(300)]
        for args, (got, _) in zip(cases, student.map("lrp_update", cases)):
            p, i = args[0], args[1]
            diff = first_difference(lrp_update(*args), got)
            if diff:
                part = "p[i]" if diff[0] == (i,) else "the shape" if diff[0] == () else f"p[l] (l = {diff[0][0]} != i)"
                raise CheckFailed(f"eq. ({'2' if success else '3'}) is wrong for {part}",
                                  f"p = {show(p)}, i = {i} (k = {i + 1}), success = {success}, beta = {args[3]:.4g}, "
                                  f"gamma = {args[4]:.4g}", diff[1], diff[2])
    return check


CHECKS = [(self_check.PUBLIC, self_check.public_vectors("ex2")),
          ("eq. (2), success, on 300 random cases", random_cases(True)),
          ("eq. (3), failure, on 300 random cases", random_cases(False)),
          ("p stays a distribution", self_check.ex2_distribution),
          ("four successes pass 0.9", self_check.ex2_four_successes),
          ("the input is not modified", self_check.ex2_no_mutation)]
