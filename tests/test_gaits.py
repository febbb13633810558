"""Lags measured cycle by cycle, and the count of cycles a CPG takes to lock to a new gait."""

import numpy as np
import pytest

from mmb_lite.control.cnn_cpg import CNNCPG
from mmb_lite.control.gaits import lag_history, relative_lags, relock_cycles, template


def _synthetic(lags_per_cycle, period=1.0, swing_fraction=0.3, per_cycle=200):
    """A swing record whose leg j lifts at (i + 0.5 + lags[i][j]) * period in cycle i."""
    n = len(lags_per_cycle)
    t = np.arange(n * per_cycle + per_cycle) * (period / per_cycle)
    swing = np.zeros((len(t), 6), dtype=bool)
    for i, lags in enumerate(lags_per_cycle):
        for leg, lag in enumerate(lags):
            on = (i + 0.5 + lag) * period
            swing[:, leg] |= (t >= on) & (t < on + swing_fraction * period)
    return t, swing


def test_lag_history_reads_back_the_lags_of_every_cycle():
    tripod, wave = template("tripod"), template("wave")
    cycles = [tripod] * 3 + [relative_lags(wave)] * 3
    t, sw = _synthetic(cycles)
    starts, lags = lag_history(t, sw)
    assert starts[:5] == pytest.approx(np.arange(5) + 0.5, abs=0.01)
    for i in range(5):
        assert lags[i] == pytest.approx(relative_lags(cycles[i]), abs=0.01)


@pytest.mark.parametrize("transient", [0, 1, 3])
def test_relock_counts_the_cycles_before_the_template_is_kept(transient):
    wrong = np.array([0.0, 0.3, 0.9, 0.2, 0.7, 0.4])
    cycles = [template("tripod")] * 3 + [wrong] * transient + [relative_lags(template("wave"))] * 5
    t, sw = _synthetic(cycles)
    assert relock_cycles(t, sw, "wave", since=3.0, until=t[-1]) == transient + 1


def test_relock_is_infinite_when_the_last_cycle_misses_the_template():
    cycles = [template("tripod")] * 3 + [relative_lags(template("wave"))] * 3 + [template("tripod")] * 2
    t, sw = _synthetic(cycles)
    assert relock_cycles(t, sw, "wave", since=3.0, until=t[-1]) == float("inf")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_cnn_cpg_locks_to_a_new_gait_within_five_cycles(seed):
    cpg = CNNCPG(gait="tripod", cycle_s=1.0)
    cpg.reset(np.random.default_rng(seed))
    h, t, sw, now = cpg.dt / 4, [], [], 0.0
    for at, gait in ((0.0, "tripod"), (6.0, "wave"), (15.0, "ripple")):
        cpg.set_gait(gait)
        while now < at + (6.0 if gait == "tripod" else 9.0):
            cpg.advance(h)
            now += h
            t.append(now)
            sw.append(cpg.swing())
    t, sw = np.array(t), np.array(sw)
    assert relock_cycles(t, sw, "wave", 6.0, 15.0) <= 5
    assert relock_cycles(t, sw, "ripple", 15.0, 24.0) <= 5
