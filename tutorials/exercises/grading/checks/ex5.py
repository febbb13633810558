"""Exercise 5, a reward-unit set for a light sensor: the checks are all properties."""

import check as self_check


def public_cases(rng) -> dict:
    return {}


CHECKS = list(self_check.SELF_CHECKS["ex5"])
