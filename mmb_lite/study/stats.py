"""Intervals for a study's numbers: Wilson for rates, percentile bootstrap for medians.

A rate of s successes in n trials gets the Wilson score interval (Wilson 1927),

    centre = (p + z^2 / 2n) / (1 + z^2 / n)
    half   = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n),      p = s / n,

which, unlike p +- z sqrt(p(1-p)/n), stays inside [0, 1] and is not empty at s = 0 or
s = n (20/20 seeds gives [0.84, 1.00], not [1, 1]). A median, or the difference of two
groups' medians, gets the percentile bootstrap: resample each group with replacement
``n_boot`` times and take the 2.5 % and 97.5 % quantiles of the resampled statistic.
The resampling uses its own seeded generator, so a report is reproducible.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

Z95 = 1.959963984540054     # the standard normal's 97.5 % quantile


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of the rate ``successes / n`` (nan, nan when n = 0)."""
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n], got {successes} of {n}")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # exact at the ends (s = 0, s = n), where rounding would put p a hair outside
    return (max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half)))


def _generator(seed: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))


def bootstrap_median(values: Sequence[float], n_boot: int = 10_000, level: float = 0.95,
                     seed: int = 0) -> tuple[float, float, float]:
    """(median, low, high): the median of ``values`` and its percentile-bootstrap interval."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    rng = _generator(seed)
    meds = np.median(x[rng.integers(0, x.size, size=(n_boot, x.size))], axis=1)
    a = (1 - level) / 2
    return (float(np.median(x)), float(np.quantile(meds, a)), float(np.quantile(meds, 1 - a)))


def bootstrap_median_difference(a: Sequence[float], b: Sequence[float], n_boot: int = 10_000,
                                level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(median(a) - median(b), low, high), each group resampled on its own."""
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if xa.size == 0 or xb.size == 0:
        return (math.nan, math.nan, math.nan)
    rng = _generator(seed)
    ma = np.median(xa[rng.integers(0, xa.size, size=(n_boot, xa.size))], axis=1)
    mb = np.median(xb[rng.integers(0, xb.size, size=(n_boot, xb.size))], axis=1)
    d = ma - mb
    q = (1 - level) / 2
    return (float(np.median(xa) - np.median(xb)), float(np.quantile(d, q)), float(np.quantile(d, 1 - q)))
