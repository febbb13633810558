"""Counts per run compared between two arms (the failures in a window of cycles after a sensor
change, mmb_lite.study.phase_report): the permutation test against exact enumeration and
scipy, the bootstrap intervals, the detectable difference, and the verdict they give."""

import math
from itertools import combinations

import numpy as np
import pytest

from mmb_lite.study.stats import (Z80, Z95, bootstrap_mean, bootstrap_mean_difference, detectable_mean_difference,
                                  permutation_mean_difference)
from mmb_lite.study.verdicts import FAILS, HOLDS, UNDECIDED, compare_means

CROSS_CHECK = pytest.mark.xdist_group("scipy")   # with tests/test_stats.py's: one test process imports scipy


def _abs_mean_difference(x, y, axis):
    """|mean(x) - mean(y)| along ``axis``: scipy's permutation_test with vectorized=True."""
    return np.abs(np.mean(x, axis=axis) - np.mean(y, axis=axis))


@CROSS_CHECK
def test_the_permutation_test_is_exact_for_small_groups():
    a, b = [3, 4, 5, 6, 7], [1, 2, 3, 4]
    pooled = a + b
    obs = abs(np.mean(a) - np.mean(b))
    by_hand = [abs(np.mean([pooled[i] for i in idx]) - np.mean([pooled[i] for i in range(9) if i not in idx])) >= obs - 1e-12
               for idx in combinations(range(9), 5)]
    assert permutation_mean_difference(a, b) == pytest.approx(sum(by_hand) / len(by_hand))
    scipy = pytest.importorskip("scipy.stats")
    # two-sided as |difference| at least the observed one: scipy's "greater" on the absolute difference
    ref = scipy.permutation_test((a, b), _abs_mean_difference, vectorized=True, permutation_type="independent",
                                 n_resamples=np.inf, alternative="greater")
    assert permutation_mean_difference(a, b) == pytest.approx(ref.pvalue)


@CROSS_CHECK
def test_the_sampled_permutation_test_agrees_with_scipy_on_larger_groups():
    rng = np.random.default_rng(1)
    a, b = rng.poisson(6, 40).tolist(), rng.poisson(8, 40).tolist()
    p = permutation_mean_difference(a, b, n_perm=20_000)
    scipy = pytest.importorskip("scipy.stats")
    ref = scipy.permutation_test((a, b), _abs_mean_difference, vectorized=True, permutation_type="independent",
                                 n_resamples=20_000, alternative="greater", random_state=0)
    assert abs(p - ref.pvalue) < 0.01 and p < 0.05
    assert permutation_mean_difference(a, b) == permutation_mean_difference(a, b)        # seeded: reproducible
    assert math.isnan(permutation_mean_difference([], b))


def test_bootstrap_intervals_cover_the_estimate_and_narrow_with_n():
    m, lo, hi = bootstrap_mean([2, 4, 4, 6, 9])
    assert m == 5 and lo < 5 < hi
    d, lo, hi = bootstrap_mean_difference([5, 6, 7] * 10, [1, 2, 3] * 10)
    assert d == 4 and 3 < lo < 4 < hi < 5
    _, lo_small, hi_small = bootstrap_mean_difference([5, 6, 7], [1, 2, 3])
    assert hi_small - lo_small > hi - lo


def test_the_detectable_difference_is_the_normal_approximation():
    a, b = [1, 2, 3, 4, 5, 6], [2, 2, 3, 3, 9, 9]
    expected = (Z95 + Z80) * math.sqrt(np.var(a, ddof=1) / 6 + np.var(b, ddof=1) / 6)
    assert detectable_mean_difference(a, b) == pytest.approx(expected)
    assert math.isnan(detectable_mean_difference([1], b))
    # power of a z-test at that difference is 0.8, recomputed
    se = math.sqrt(np.var(a, ddof=1) / 6 + np.var(b, ddof=1) / 6)
    power = 0.5 * math.erfc(-(expected / se - Z95) / math.sqrt(2))
    assert power == pytest.approx(0.8, abs=1e-6)


def test_the_verdict_of_a_failures_claim():
    claim = {"kind": "failures", "phase": 1, "equivalence_margin": 2.0}
    low, high = [2, 3, 2, 4, 3] * 8, [9, 8, 10, 7, 9] * 8
    v = compare_means(claim, low, high).verdict(0.001, 1)
    assert v.state == HOLDS and "permutation test" in v.measured and "difference -5.80" in v.measured
    same = [3, 4, 5, 3, 4] * 8
    v = compare_means(claim, same, list(reversed(same))).verdict(1.0, 1)
    assert v.state == FAILS and "inside ±2" in v.note              # the interval lies inside the margin
    v = compare_means({"kind": "failures", "phase": 1}, [1, 9], [5, 4]).verdict(0.9, 1)
    assert v.state == UNDECIDED and "80 % power only for a difference of ±" in v.note
