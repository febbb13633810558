"""Reduced reproductions of the paper's claims: the full protocol, a few seeds (the
20-seed tables are the study studies/reproduction.toml: `mmb-lite sweep` then
`mmb-lite report ... --out docs/reproduction.md`).

* Experiment 1: runs converge into {2, 5, 6} (at least 5 of 6 within the 100-cycle cap,
  every converged one suitable); the other instantiations succeed in at most
  15% of their evaluations (pooled); with the Motor Map's learning switched off the critic
  says success in well under a quarter of evaluations.
* Experiment 2: runs converge to k = 2.

The seeds are the first ones (1, 2, ...), never chosen by outcome. Runs go in parallel on
two processes. The full-protocol sets are ``slow`` (``pytest -m slow``, minutes); the
learning-switched-off set (4 seeds x 5 cycles, one epoch each) runs by default.
"""

from concurrent.futures import ProcessPoolExecutor

import pytest

from helpers import SCENARIOS


def _run(args):
    name, seed, overrides = args
    from mmb_lite import Experiment, load

    exp = Experiment(load(SCENARIOS / name, overrides=overrides), seed=seed)
    summary = exp.run(quiet=True)
    return summary, [(r.k, r.success) for r in exp.results]


def _runs(name, seeds, overrides=()):
    with ProcessPoolExecutor(max_workers=2) as pool:
        return list(pool.map(_run, [(name, s, list(overrides)) for s in seeds]))


@pytest.fixture(scope="module")
def exp1_runs():
    return _runs("paper_exp1.toml", [1, 2, 3, 4, 5, 6])


@pytest.mark.slow
def test_exp1_converges_to_an_instantiation_that_maximises_I1(exp1_runs):
    # 20 seeds: all converged into {2, 5, 6} (docs/reproduction.md), the slowest in 53
    # cycles. Another CPU's floats can change a trajectory, so one of six may stay
    # unconverged (the issue asks for 90% of seeds); every converged one must be suitable.
    winners = [s["winner"] for s, _ in exp1_runs]
    assert sum(w is not None for w in winners) >= 5, winners
    assert all(w in (2, 5, 6) for w in winners if w is not None), winners


@pytest.mark.slow
def test_exp1_unsuitable_instantiations_rarely_succeed(exp1_runs):
    trials = [(k, ok) for _, cycles in exp1_runs for k, ok in cycles if k not in (2, 5, 6)]
    assert len(trials) >= 8
    assert sum(ok for _, ok in trials) / len(trials) <= 0.15


def test_exp1_with_learning_switched_off_luck_rarely_passes_the_critic():
    # with learning off the training epochs teach the map nothing, so one epoch per cycle
    # tests the same claim at a fraction of the cost (the default suite's reduced set); in
    # this test process, one run after another: the suite's workers already fill the cores
    overrides = ["behavior.learning_rate=0.0", "protocol.max_cycles=5", "protocol.epochs=1"]
    runs = [_run(("paper_exp1.toml", seed, overrides)) for seed in (1, 2, 3, 4)]
    evaluations = [ok for _, cycles in runs for _, ok in cycles]
    assert len(evaluations) == 20
    assert sum(evaluations) / len(evaluations) <= 0.15          # "well under a quarter"


@pytest.mark.slow
def test_exp2_learns_to_disregard_the_noisy_detector():
    runs = _runs("paper_exp2.toml", [1, 2, 3, 4, 5])
    winners = [s["winner"] for s, _ in runs]
    assert winners.count(2) >= 5 * 0.8, winners
