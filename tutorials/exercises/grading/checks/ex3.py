"""Exercise 3, the reward set under the exclusivity rule."""

import itertools

import check as self_check
from check import compare_sets


def instantiations(units):
    chem = [u[2:] if u.startswith("1/") else u for u in units]
    out = []
    for a in itertools.product((0, 1), repeat=len(units)):
        used = [c for c, v in zip(chem, a) if v]
        if used and len(used) == len(set(used)):
            out.append(a)
    return out


def public_cases(rng) -> dict:
    return {"instantiations": [{"args": [u], "result": instantiations(u)}
                               for u in (["I1", "I2", "1/I1", "1/I2"], ["T", "1/I1", "I1"])]}


def _random_units(rng) -> list:
    names = ["I1", "I2", "I3", "T", "L"]
    units = []
    for n in rng.permutation(names)[: int(rng.integers(1, 5))]:
        units += {0: [n], 1: [f"1/{n}"], 2: [n, f"1/{n}"]}[int(rng.integers(3))]
    return [str(u) for u in rng.permutation(units)]


def random_sets(student, rng):
    cases = [[_random_units(rng)] for _ in range(30)]
    for (units,), (got, _) in zip(cases, student.map("instantiations", cases)):
        compare_sets(units, instantiations(units), got)


def same_set(units):
    def check(student, rng):
        compare_sets(units, instantiations(units), student.call("instantiations", list(units))[0])
    return check


CHECKS = [(self_check.PUBLIC, self_check.public_vectors("ex3")),
          ("the paper's 8 instantiations", self_check.ex3_rules(["I1", "I2", "1/I1", "1/I2"], 8)),
          ("three chemicals give 26", self_check.ex3_rules(["I1", "I2", "I3", "1/I1", "1/I2", "1/I3"], 26)),
          ("a unit without inverse, any order of units", same_set(["T", "1/I1", "I1"])),
          ("30 random unit lists", random_sets)]
