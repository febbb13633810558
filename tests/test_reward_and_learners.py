"""Reward set (eq. 1), the exclusivity rule, learning automata (eqs. 2-3), the critic."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmb_lite.learning.automata import (LinearRewardEpsilonPenalty, LinearRewardInaction,
                                        LinearRewardPenalty, Pursuit, lrp_update)
from mmb_lite.learning.critic import DistanceCritic
from mmb_lite.learning.reward import RewardSet, enumerate_instantiations, exclusivity_violation, parse_unit

PAPER_ORDER = [(1, 0, 0, 0), (0, 0, 1, 0), (0, 1, 0, 0), (0, 0, 0, 1),
               (0, 0, 1, 1), (0, 1, 1, 0), (1, 0, 0, 1), (1, 1, 0, 0)]


def test_two_chemicals_give_the_papers_eight_instantiations():
    units = ["I1", "I2", "1/I1", "1/I2"]
    got = enumerate_instantiations(units)
    assert len(got) == 8 and set(got) == set(PAPER_ORDER)
    assert got[:4] == [(1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)]   # documented order


def test_three_chemicals_give_26_and_none_breaks_the_rule():
    units = ["I1", "I2", "I3", "1/I1", "1/I2", "1/I3"]
    got = enumerate_instantiations(units)
    assert len(got) == 26 == 3 ** 3 - 1
    assert len(set(got)) == 26
    for a in got:
        assert any(a)
        for j in range(3):
            assert not (a[j] and a[j + 3])
    assert enumerate_instantiations(units) == got          # deterministic


def test_units_without_inverse_and_parsing():
    assert parse_unit("1/I2") == ("I2", True) and parse_unit("I2") == ("I2", False)
    assert len(enumerate_instantiations(["I1", "1/I1", "T"])) == 5       # (3 x 2) - 1
    assert exclusivity_violation(["I1", "1/I1"], (1, 1)) == ("I1", "1/I1")
    with pytest.raises(ValueError):
        parse_unit("1/")


def test_reward_matches_eq_1_by_hand():
    rs = RewardSet(["I1", "I2", "1/I1", "1/I2"], PAPER_ORDER)
    I = {"I1": 0.5, "I2": 2.0}
    by_hand = {1: -0.25, 2: -4.0, 3: -4.0, 4: -0.25, 5: -4.0 - 0.25, 6: -4.0 - 4.0, 7: -0.25 - 0.25, 8: -0.25 - 4.0}
    for k, want in by_hand.items():
        assert rs.reward(k, I) == pytest.approx(want)          # k 1-based, the paper's numbering
    assert rs.formula(6) == "-I2^2 - (1/I1)^2" and rs.label(6) == "(0,1,1,0)" and rs.index((0, 1, 1, 0)) == 6


def test_reward_is_finite_at_zero_and_negative_readings():
    rs = RewardSet(["I1", "1/I1"], intensity_floor=1e-3)
    for v in (0.0, -0.5, 1e-300):
        r = rs.reward(rs.index((0, 1)), {"I1": v})
        assert np.isfinite(r) and r == pytest.approx(-1e6)


def test_lrp_matches_eqs_2_and_3_by_hand():
    p = np.full(8, 1 / 8)
    p = lrp_update(p, 1, True, 0.5, 0.6)       # success of k = 2
    assert p[1] == pytest.approx(0.125 + 0.5 * 0.875) and p[0] == pytest.approx(0.0625)
    p2 = lrp_update(p, 1, False, 0.5, 0.6)     # then a failure of k = 2
    assert p2[1] == pytest.approx(0.4 * 0.5625)
    assert p2[0] == pytest.approx(0.6 / 7 + 0.4 * 0.0625)
    assert p2.sum() == pytest.approx(1.0)


def test_lrp_sequence_through_the_automaton():
    lrp = LinearRewardPenalty(3, np.random.default_rng(0), beta=0.2, gamma=0.3)
    seq = [(0, True), (2, False), (0, False), (1, True)]
    p = np.full(3, 1 / 3)
    for k, ok in seq:
        lrp.update(k, ok)
        others = np.arange(3) != k
        new = p.copy()
        if ok:
            new[k] = p[k] + 0.2 * (1 - p[k])
            new[others] = 0.8 * p[others]
        else:
            new[k] = 0.7 * p[k]
            new[others] = 0.3 / 2 + 0.7 * p[others]
        p = new
        assert np.allclose(lrp.p, p, atol=1e-15)


def test_four_successes_from_uniform_pass_0_9():
    lrp = LinearRewardPenalty(8, np.random.default_rng(0))
    for i in range(4):
        assert not lrp.converged
        lrp.update(5, True)
    assert lrp.converged and lrp.winner == 5 and lrp.p[5] > 0.9
    lrp3 = LinearRewardPenalty(8, np.random.default_rng(0))
    for _ in range(3):
        lrp3.update(5, True)
    assert not lrp3.converged


@settings(max_examples=200, deadline=None)
@given(M=st.integers(2, 30), beta=st.floats(1e-6, 1 - 1e-6), gamma=st.floats(0, 1 - 1e-6),
       seq=st.lists(st.tuples(st.integers(0, 10 ** 6), st.booleans()), max_size=200))
def test_probabilities_stay_a_distribution(M, beta, gamma, seq):
    for cls, kw in ((LinearRewardPenalty, dict(beta=beta, gamma=gamma)), (LinearRewardInaction, dict(beta=beta)),
                    (LinearRewardEpsilonPenalty, dict(beta=beta, epsilon=gamma)), (Pursuit, dict(beta=beta))):
        la = cls(M, np.random.default_rng(0), **kw)
        for k, ok in seq:
            la.update(k % M, ok)
            assert np.all(la.p >= 0) and la.p.sum() == pytest.approx(1.0, abs=1e-9)
        assert 0 <= la.select() < M


def test_lri_ignores_failures_and_selection_is_seeded():
    lri = LinearRewardInaction(8, np.random.default_rng(0))
    lri.update(2, False)
    assert np.allclose(lri.p, 1 / 8)
    a = [LinearRewardPenalty(8, np.random.default_rng(42)).select() for _ in range(5)]
    b = [LinearRewardPenalty(8, np.random.default_rng(42)).select() for _ in range(5)]
    assert a == b
    draws = np.bincount([LinearRewardPenalty(4, np.random.default_rng(s)).select() for s in range(4000)], minlength=4)
    assert np.all(np.abs(draws / 4000 - 0.25) < 0.03)


def test_pursuit_moves_toward_the_best_estimate():
    pu = Pursuit(4, np.random.default_rng(0), beta=0.5, optimism=0.0)
    pu.update(2, True)
    assert np.argmax(pu.p) == 2 and pu.p[2] == pytest.approx(0.25 + 0.5 * 0.75)
    pu.update(2, False)
    pu.update(1, True)
    assert np.argmax(pu.estimates) == 1


def test_distance_critic_rules():
    t = np.linspace(0, 30, 31)
    d = np.abs(t - 12.0) + 0.5          # passes the target at t = 12 s, then walks away
    assert DistanceCritic(1.0, 25.0)(t, d)
    assert not DistanceCritic(1.0, 25.0, rule="at_end")(t, d)
    assert not DistanceCritic(1.0, 10.0)(t, d)          # too late for a 10 s evaluation
    assert not DistanceCritic(0.4, 25.0)(t, d)
    c = DistanceCritic(1.0, 25.0)
    assert c.settled(0.9) and not c.settled(1.1)
    assert not DistanceCritic(1.0, 25.0, rule="at_end").settled(0.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=12).filter(lambda w: sum(w) > 1e-6),
       st.integers(0, 2**32 - 1))
def test_selection_draws_what_rng_choice_draws(weights, seed):
    """select() is rng.choice(M, p=p) without its checks: the same draws from the same generator."""
    la = LinearRewardPenalty(len(weights), np.random.default_rng(seed))
    la.p = np.asarray(weights) / np.sum(weights)
    reference = np.random.default_rng(seed)
    assert [la.select() for _ in range(20)] == [int(reference.choice(la.M, p=la.p)) for _ in range(20)]
