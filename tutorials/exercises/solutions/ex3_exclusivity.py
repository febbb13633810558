"""Exercise 3 — solution."""

import itertools


def chemical(unit):
    return unit[2:] if unit.startswith("1/") else unit


def instantiations(units):
    out = []
    for alpha in itertools.product((0, 1), repeat=len(units)):
        used = [chemical(u) for u, a in zip(units, alpha) if a]
        if used and len(used) == len(set(used)):
            out.append(alpha)
    return out
