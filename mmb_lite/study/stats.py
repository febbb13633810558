"""Intervals and tests for a study's fractions: Wilson, Newcombe, Fisher, Holm, power, bootstrap.

A rate of s successes in n trials gets the Wilson score interval (Wilson 1927),

    centre = (p + z^2 / 2n) / (1 + z^2 / n)
    half   = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n),      p = s / n,

which, unlike p +- z sqrt(p(1-p)/n), stays inside [0, 1] and is not empty at s = 0 or
s = n (20/20 seeds gives [0.84, 1.00], not [1, 1]). It is the set of rates b that the
score test does not reject, |p - b| <= z sqrt(b (1 - b) / n); so a bound b lies outside the
interval of an observed rate p once

    n > z^2 b (1 - b) / (p - b)^2                                   (:func:`runs_to_decide`)

— the number of runs that would decide a claim "rate >= b" if the rate stayed what it is.

Two groups' rates p1 - p0 get Newcombe's hybrid score interval (Newcombe 1998, method 10),
built from the two Wilson intervals [l1, u1], [l0, u0]:

    p1 - p0 - sqrt((p1 - l1)^2 + (u0 - p0)^2)  ..  p1 - p0 + sqrt((u1 - p1)^2 + (p0 - l0)^2),

and Fisher's exact test (:func:`fisher_exact`, two-sided as R's ``fisher.test``: the
probability of every table with the observed margins that is no more likely than the
observed one). :func:`detectable_difference` is the smallest difference that test would
detect with 80 % power at the study's n, found from the test's exact power (every pair of
outcomes enumerated, the reference group's rate taken as true), not a normal approximation,
which fails at rates of 0 or 1. Several comparisons in one report get Holm's step-down
adjustment (Holm 1979, :func:`holm`).

A median, or the difference of two groups' medians or means, gets the percentile bootstrap:
resample each group with replacement ``n_boot`` times and take the 2.5 % and 97.5 % quantiles
of the resampled statistic. The resampling uses its own seeded generator, so a report is
reproducible. (Times to convergence are censored: :mod:`.survival` gives their medians.)

Two groups' means (counts per run, such as the failures in a fixed window of cycles) are
compared by the two-sided permutation test of the difference of means
(:func:`permutation_mean_difference`: every split of the pooled values into groups of the
two sizes when there are at most ``n_perm`` of them, else ``n_perm`` seeded random splits,
p = (1 + splits at least as extreme) / (1 + splits)); the smallest difference such a
comparison detects with 80 % power at alpha 0.05 is taken from the normal approximation,

    d = (z_{1-alpha/2} + z_{0.8}) sqrt(s_1^2 / n_1 + s_0^2 / n_0)       (:func:`detectable_mean_difference`)

with the groups' sample standard deviations s.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import Sequence

import numpy as np

Z95 = 1.959963984540054     # the standard normal's 97.5 % quantile
Z80 = 0.8416212335729143    # the standard normal's 80 % quantile (power 0.8)

#: Fisher's two-sided test counts a table as extreme as the observed one when its probability
#: is at most the observed's times 1 + 10^-7 (R's fisher.test), so that equal probabilities
#: computed in different orders stay equal
_TIE = 10**7


def wilson(successes: float, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of the rate ``successes / n`` (nan, nan when n = 0).

    ``successes`` may be fractional (a rate times n), for "what if the rate stayed p at n"."""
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


def claim_side(low: float, high: float, bound: float, at_least: bool = True) -> int:
    """Where the interval [low, high] lies against a claim "rate >= bound" (``at_least``) or
    "rate <= bound": +1 on the claim's side (the bound itself included), -1 strictly on the
    other side, 0 with the bound strictly inside (or nan: nothing measured)."""
    if at_least:
        return 1 if low >= bound else -1 if high < bound else 0
    return 1 if high <= bound else -1 if low > bound else 0


def runs_to_decide(rate: float, bound: float, at_least: bool = True, z: float = Z95) -> int | None:
    """The smallest n at which the Wilson interval of ``rate`` (held fixed) would decide the
    claim "rate >= bound" (or "<= bound"): the first integer n >= z^2 b (1 - b) / (rate - b)^2,
    checked against :func:`wilson` and :func:`claim_side` themselves. None when
    ``rate == bound``: no n decides it."""
    if not (0 <= rate <= 1 and 0 <= bound <= 1) or rate == bound:
        return None
    n = max(1, math.ceil(z * z * bound * (1 - bound) / (rate - bound) ** 2))

    def decided(m: int) -> bool:
        return claim_side(*wilson(rate * m, m, z), bound, at_least) != 0

    for _ in range(64):                       # the closed form, rounded, may be off by one
        if n > 1 and decided(n - 1):
            n -= 1
        elif not decided(n):
            n += 1
        else:
            break
    return n


def newcombe(s1: int, n1: int, s0: int, n0: int, z: float = Z95) -> tuple[float, float, float]:
    """(p1 - p0, low, high): Newcombe's hybrid score interval of a difference of two rates."""
    if n1 <= 0 or n0 <= 0:
        return (math.nan, math.nan, math.nan)
    p1, p0 = s1 / n1, s0 / n0
    l1, u1 = wilson(s1, n1, z)
    l0, u0 = wilson(s0, n0, z)
    d = p1 - p0
    return (d, d - math.hypot(p1 - l1, u0 - p0), d + math.hypot(u1 - p1, p0 - l0))


def _table_weights(n1: int, n0: int, k: int) -> tuple[int, list[int]]:
    """For margins n1, n0 and k successes in all: the first possible count of the first
    group and the integer weights C(n1, x) C(n0, k - x) of every possible count x."""
    lo, hi = max(0, k - n0), min(k, n1)
    return lo, [math.comb(n1, x) * math.comb(n0, k - x) for x in range(lo, hi + 1)]


def fisher_exact(s1: int, n1: int, s0: int, n0: int) -> float:
    """Fisher's exact two-sided p-value of s1/n1 against s0/n0 (the 2 x 2 table
    [[s1, n1 - s1], [s0, n0 - s0]]), computed with exact integers."""
    if not (0 <= s1 <= n1 and 0 <= s0 <= n0):
        raise ValueError(f"expected 0 <= s <= n, got {s1}/{n1} and {s0}/{n0}")
    lo, w = _table_weights(n1, n0, s1 + s0)
    cut = w[s1 - lo] * (_TIE + 1) // _TIE
    return min(1.0, sum(v for v in w if v <= cut) / math.comb(n1 + n0, s1 + s0))


def fisher_table(n1: int, n0: int) -> np.ndarray:
    """Fisher's two-sided p-value of every outcome: ``p[x1, x0]`` for x1 of n1 against x0 of n0
    (each margin's weights sorted once, so the whole table costs about (n1 + n0)^2 log n)."""
    out = np.ones((n1 + 1, n0 + 1))
    for k in range(n1 + n0 + 1):
        lo, w = _table_weights(n1, n0, k)
        total = math.comb(n1 + n0, k)
        ordered = sorted(w)
        cum = np.cumsum([0, *ordered], dtype=object)
        for i, v in enumerate(w):
            out[lo + i, k - lo - i] = min(1.0, cum[bisect_right(ordered, v * (_TIE + 1) // _TIE)] / total)
    return out


def binomial_pmf(n: int, p: np.ndarray | float) -> np.ndarray:
    """P(X = 0..n) for X ~ Binomial(n, p); ``p`` may be an array (then one row per p)."""
    p = np.asarray(p, dtype=float)[..., None]
    k = np.arange(n + 1)
    coef = np.array([math.comb(n, int(i)) for i in k], dtype=float)
    with np.errstate(invalid="ignore"):
        return coef * p ** k * (1 - p) ** (n - k)          # 0.0 ** 0 == 1: exact at p = 0, 1


def fisher_power(n1: int, n0: int, p1: float, p0: float, alpha: float = 0.05) -> float:
    """The probability that :func:`fisher_exact` gives p <= ``alpha`` when the true rates are
    p1 (n1 trials) and p0 (n0 trials): a sum over every pair of outcomes."""
    reject = fisher_table(n1, n0) <= alpha
    return float(binomial_pmf(n1, p1) @ reject @ binomial_pmf(n0, p0))


def detectable_difference(n1: int, n0: int, p0: float, power: float = 0.8, alpha: float = 0.05,
                          step: float = 0.001) -> tuple[float | None, float | None]:
    """The smallest decrease and the smallest increase of a rate from the reference group's
    ``p0`` (n0 trials) that :func:`fisher_exact` would detect at ``alpha`` with probability
    ``power`` in a group of n1 trials; each None if no rate in [0, 1] that way is detected
    that often. Searched on a grid of ``step`` in the other group's true rate."""
    reject = fisher_table(n1, n0) <= alpha
    given_x1 = reject @ binomial_pmf(n0, p0)               # P(reject | x1), averaged over the reference
    out: list[float | None] = []
    for sign in (-1, 1):
        room = p0 if sign < 0 else 1 - p0
        d = np.arange(1, int(math.floor(room / step + 1e-9)) + 1) * step
        if room > 0 and (d.size == 0 or d[-1] < room - 1e-12):
            d = np.append(d, room)
        hit = np.nonzero(binomial_pmf(n1, p0 + sign * d) @ given_x1 >= power)[0]
        out.append(float(d[hit[0]]) if hit.size else None)
    return out[0], out[1]


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given: the i-th smallest of m is
    multiplied by m - i + 1 (i from 1), capped at 1 and never below the one before it.
    A nan (no test made) stays nan and is not counted in m."""
    idx = [i for i, p in enumerate(pvalues) if not math.isnan(p)]
    m = len(idx)
    out = [math.nan] * len(pvalues)
    running = 0.0
    for rank, i in enumerate(sorted(idx, key=lambda j: pvalues[j])):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out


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


def bootstrap_mean(values: Sequence[float], n_boot: int = 10_000, level: float = 0.95,
                   seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``values`` and its percentile-bootstrap interval."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return (math.nan, math.nan, math.nan)
    means = x[_generator(seed).integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    a = (1 - level) / 2
    return (float(x.mean()), float(np.quantile(means, a)), float(np.quantile(means, 1 - a)))


def bootstrap_mean_difference(a: Sequence[float], b: Sequence[float], n_boot: int = 10_000,
                              level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(mean(a) - mean(b), low, high), each group resampled on its own (percentile bootstrap)."""
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if xa.size == 0 or xb.size == 0:
        return (math.nan, math.nan, math.nan)
    rng = _generator(seed)
    d = (xa[rng.integers(0, xa.size, size=(n_boot, xa.size))].mean(axis=1)
         - xb[rng.integers(0, xb.size, size=(n_boot, xb.size))].mean(axis=1))
    q = (1 - level) / 2
    return (float(xa.mean() - xb.mean()), float(np.quantile(d, q)), float(np.quantile(d, 1 - q)))


def permutation_mean_difference(a: Sequence[float], b: Sequence[float], n_perm: int = 10_000,
                                seed: int = 0) -> float:
    """The two-sided permutation p-value of mean(a) - mean(b): exact (every split of the
    pooled values into groups of len(a) and len(b)) when there are at most ``n_perm`` splits,
    otherwise from ``n_perm`` seeded random splits, p = (1 + extreme) / (1 + n_perm). nan if
    a group is empty."""
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if xa.size == 0 or xb.size == 0:
        return math.nan
    pooled = np.concatenate([xa, xb])
    n, na = pooled.size, xa.size
    observed = abs(xa.mean() - xb.mean())
    tol = 1e-9 * max(1.0, observed)
    total = pooled.sum()

    def extreme(sums: np.ndarray) -> np.ndarray:           # sums of the first group
        return np.abs(sums / na - (total - sums) / (n - na)) >= observed - tol

    if math.comb(n, na) <= n_perm:
        from itertools import combinations

        sums = np.array([pooled[list(idx)].sum() for idx in combinations(range(n), na)])
        return float(extreme(sums).mean())
    rng = _generator(seed)
    sums = np.array([pooled[rng.permutation(n)[:na]].sum() for _ in range(n_perm)])
    return float((1 + extreme(sums).sum()) / (1 + n_perm))


def detectable_mean_difference(a: Sequence[float], b: Sequence[float], alpha: float = 0.05,
                               power: float = 0.8) -> float:
    """The smallest difference of two means a comparison of groups like ``a`` and ``b`` (their
    sizes and sample standard deviations) detects with ``power`` at two-sided ``alpha``, by the
    normal approximation (the module docstring); nan for a group of fewer than 2."""
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if xa.size < 2 or xb.size < 2:
        return math.nan
    z_a = Z95 if alpha == 0.05 else _normal_quantile(1 - alpha / 2)
    z_p = Z80 if power == 0.8 else _normal_quantile(power)
    return float((z_a + z_p) * math.sqrt(xa.var(ddof=1) / xa.size + xb.var(ddof=1) / xb.size))


def _normal_quantile(q: float) -> float:
    """The standard normal's q-quantile (bisection on erf; for alpha and power other than the defaults)."""
    lo, hi = -10.0, 10.0
    for _ in range(200):
        mid = (lo + hi) / 2
        if 0.5 * math.erfc(-mid / math.sqrt(2)) < q:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2
