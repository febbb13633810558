"""The memory study's main scenario, scenarios/memory_dead.toml: its suitable sets follow from
eq. (1) and its numbers, and its runs are observed for a fixed window after the fault
(protocol.stop_after_change_cycles)."""

import numpy as np
import pytest

from mmb_lite import assembly, load
from mmb_lite.learning.reward import RewardSet
from mmb_lite.scenario import Fault, Sensor
from mmb_lite.world.fields import Constant
from mmb_lite.world.sensors import Detector, Senses

SCENARIO = "scenarios/memory_dead.toml"


def _leads_to_target(rs: RewardSet, alpha: np.ndarray, read) -> bool:
    """R = sum_j -alpha_j r_j^2 (eq. 1) rises all the way along the line from the farthest
    start (2.8 m from the target: 2.5 m, +0.3 m of jitter) to the target."""
    d = np.linspace(2.8, 0.05, 300)
    r = np.array([-np.dot(alpha, rs.basic_units(read(2.5 - x)) ** 2) for x in d])
    return bool(np.all(np.diff(r) > 0))


def test_the_suitable_sets_follow_from_eq_1_before_and_after_the_detector_dies():
    sc = load(SCENARIO)
    fields = assembly.fields(sc)
    rs = assembly.reward_set(sc)
    floor = sc.reward.intensity_floor
    exact = lambda x: np.array([fields["I1"](x, 0.0), fields["I2"](x, 0.0)])          # noqa: E731
    dead = lambda x: np.array([0.0, fields["I2"](x, 0.0)])                             # noqa: E731
    before = [k for k, a in enumerate(rs.instantiations, start=1) if _leads_to_target(rs, a, exact)]
    after = [k for k, a in enumerate(rs.instantiations, start=1) if _leads_to_target(rs, a, dead)]
    assert before == [2, 4, 5] and after == [4, 5, 7]
    # k = 6 and 7 peak on the ring I = 1, sigma sqrt(2 ln P) from the target: 2.50 m, the start's distance
    peak, sigma = sc.world.chemicals[0].params["peak"], sc.world.chemicals[0].params["sigma"]
    assert sigma * np.sqrt(2 * np.log(peak)) == pytest.approx(2.497, abs=1e-3)
    assert dead(1.0)[0] < floor                        # the dead reading is floored: every I1 unit a constant


def _senses():
    fault = Fault("dead", 1, 0.0, 0.0, after_convergence_cycles=0)
    return Senses([Detector("I1", Constant(value=2.0), Sensor("I1", 0.0, 0.0, (fault,)), np.random.default_rng(0))])


@pytest.mark.parametrize("converged_after", [True, False])
def test_a_window_after_the_change_stops_the_run_whatever_the_learner_did(converged_after):
    s = _senses()
    s.begin_cycle(1, False)
    s.begin_cycle(2, True)                          # first converged in cycle 1: the detector dies at 2
    assert s.changes == {2: ["I1 begin"]}
    settled = []
    for c in range(2, 8):
        if c > 2:
            s.begin_cycle(c, converged_after)
        settled.append(s.settled(converged_after, window=3))
    assert settled == [False, False, True, True, True, True]      # cycles 2, 3, 4: the third stops it
    assert not _senses().settled(True, window=3)                  # no change yet: no stop


def test_a_window_needs_a_fault_placed_after_convergence(capsys):
    from mmb_lite.cli import main

    code = main(["validate", "scenarios/paper_exp1.toml", "--set", "protocol.stop_after_change_cycles=5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "protocol.stop_after_change_cycles" in err[0]


@pytest.mark.parametrize("after_change", ["continue", "restart"])
def test_a_run_stops_after_the_window(after_change):
    """Tiny cycles: converged by hand before cycle 2, the detector dies at 2, and the run stops
    after cycle 2 + 3 - 1 = 4 in both arms (a restart leaves the learner unconverged)."""
    pytest.importorskip("pymunk")
    from mmb_lite.experiment import Experiment

    sc = load(SCENARIO, ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1", "protocol.t_max_s=2",
                         "protocol.stop_after_change_cycles=3", f'protocol.after_change="{after_change}"'])
    exp = Experiment(sc, seed=21)
    out = [exp.run_cycle(1)]
    exp.learner.p = np.array([0.01, 0.93, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])    # converged on k = 2
    exp.mode = "converged"
    while not exp.done:
        out.append(exp.run_cycle(len(out) + 1))
    assert [c.cycle for c in out] == [1, 2, 3, 4]
    assert [c.sensor_change for c in out] == [(), ("I1 begin",), (), ()]
    if after_change == "restart":
        assert out[1].mode == "learning"


@pytest.mark.slow
def test_forced_instantiations_pass_as_the_suitable_sets_say():
    """Four full cycles of each k forced (seed 100 + k), with exact detectors and with the I1
    detector dead from the first reading: the suitable instantiations ({2, 4, 5}, then
    {4, 5, 7}) pass at least 2 of their 4 evaluations, every other k none."""
    pytest.importorskip("pymunk")
    from mmb_lite.experiment import Experiment

    for faults, suitable in (("[]", {2, 4, 5}), ('[{kind="dead"}]', {4, 5, 7})):
        sc = load(SCENARIO, [f"sensors[0].faults={faults}", "protocol.stop_after_change_cycles=0"])
        for k in range(1, 9):
            exp = Experiment(sc, seed=100 + k, force_k=k)
            passed = sum(exp.run_cycle(c).success for c in range(1, 5))
            assert passed >= 2 if k in suitable else passed == 0, (faults, k, passed)
