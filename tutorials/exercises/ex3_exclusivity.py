"""Exercise 3 — the reward set under the exclusivity rule.

Given basic reward units such as ["I1", "I2", "1/I1", "1/I2"], list every instantiation
(a tuple of 0/1, one per unit) that

* is not all zeros (it would carry no reward signal), and
* never contains a unit together with its inverse ("I1" with "1/I1").

Any order. For the paper's four units there are 8; for three chemicals with both units 26.
Check your work: python tutorials/exercises/check.py ex3 tutorials/exercises/ex3_exclusivity.py
(public test vectors and property checks; the teacher's grader adds hidden random cases).
"""

import itertools

from _gap import gap


def chemical(unit):
    """"1/I1" -> "I1", "I1" -> "I1"."""
    return unit[2:] if unit.startswith("1/") else unit


def instantiations(units):
    candidates = itertools.product((0, 1), repeat=len(units))
    # >>> EXERCISE: keep only the valid candidates and return them as a list of tuples
    return gap("instantiations(units)")
