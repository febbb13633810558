"""Sensor changes placed relative to convergence (the paper's memory: does re-learning after a
change start from the current p?), and the learner's response. The analysis of the phases
such runs have is tests/test_phases.py."""

import numpy as np
import pytest

from mmb_lite import load, runlog
from mmb_lite.experiment import Experiment
from mmb_lite.learning.automata import LinearRewardPenalty, Pursuit, lrp_update
from mmb_lite.scenario import Fault, Sensor
from mmb_lite.world.fields import Constant, Gaussian
from mmb_lite.world.sensors import Detector, Senses

pytest.importorskip("pymunk")


def _senses(fault):
    return Senses([Detector("I1", Constant(value=2.0), Sensor("I1", 0.0, 0.0, (fault,)), np.random.default_rng(0))])


def test_invert_reads_background_minus_reading():
    g = Gaussian(center=(0.0, 0.0), peak=1.0, sigma=1.5)
    d = Detector("I1", g, Sensor("I1", 0.0, 0.0, (Fault("invert", 2, 0.0, 1.2),)), np.random.default_rng(0))
    assert d.read(0.0, 0.0, cycle=1) == pytest.approx(1.0)
    assert d.read(0.0, 0.0, cycle=2) == pytest.approx(0.2)            # the source now reads lowest
    assert d.read(3.0, 0.0, cycle=2) > d.read(1.0, 0.0, cycle=2)      # and rises away from it


def test_fault_begins_n_cycles_after_convergence_and_ends_after_reconvergence():
    s = _senses(Fault("bias", 1, 0.0, 1.0, after_convergence_cycles=2, end_after_reconvergence_cycles=1))
    # converged (state before each cycle): first converged in cycle 3; after the change
    # the learner leaves convergence (cycles 7-8) and converges again in cycle 9
    before = {1: False, 2: False, 3: False, 4: True, 5: True, 6: True, 7: False, 8: False,
              9: False, 10: True, 11: True, 12: True, 13: True}
    reads, changes = {}, {}
    for c, conv in before.items():
        changes[c] = s.begin_cycle(c, conv)
        reads[c] = s.read(0.0, 0.0, cycle=c)[0]
    active = [c for c, v in reads.items() if v == 3.0]
    assert active == [6, 7, 8, 9, 10]          # from c1 + N + 1 = 6 to c2 + M = 9 + 1
    assert changes[6] == ["I1 begin"] and changes[11] == ["I1 end"]
    assert s.changes == {6: ["I1 begin"], 11: ["I1 end"]}
    assert not s.settled(True)                 # the repair happened, but no re-convergence after it yet


def test_settled_needs_leaving_and_reentering_convergence_after_the_last_change():
    s = _senses(Fault("bias", 1, 0.0, 1.0, after_convergence_cycles=0))
    s.begin_cycle(1, False)
    s.begin_cycle(2, True)                     # first convergence in cycle 1 -> begins at 2
    assert s.changes == {2: ["I1 begin"]}
    assert not s.settled(True)                 # still the old convergence
    s.begin_cycle(3, False)
    assert not s.settled(False)
    assert s.settled(True)


def test_fixed_cycle_faults_are_unchanged():
    s = _senses(Fault("dead", 3, 0.0, 0.0))
    assert [s.read(0, 0, cycle=c)[0] for c in (1, 2, 3, 4)] == [2.0, 2.0, 0.0, 0.0]
    assert s.begin_cycle(3, True) == [] and not s.settled(True)


@pytest.mark.parametrize("cls", [LinearRewardPenalty, Pursuit])
def test_restart_forgets_every_trial(cls):
    a = cls(8, np.random.default_rng(0))
    for _ in range(5):
        a.update(1, True)
    a.update(3, False)
    a.restart()
    assert np.array_equal(a.p, np.full(8, 1 / 8))
    b = cls(8, np.random.default_rng(0))
    a.update(2, True)
    b.update(2, True)
    assert np.array_equal(a.p, b.p)


@pytest.mark.parametrize("after_change", ["continue", "restart"])
def test_memory_scenario_change_reaches_the_learner(after_change):
    sc = load("scenarios/memory_sink.toml", [f'protocol.after_change="{after_change}"', "protocol.epochs=1",
                                               "sensors[0].faults[0].after_convergence_cycles=2"])
    exp = Experiment(sc, seed=1)
    events = []
    for cycle in (1, 2, 3):
        exp.learner.p = np.array([0.01, 0.93, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])   # converged on k = 2
        exp.mode = "converged"
        events.append(runlog.event_record("test", exp.run_cycle(cycle)))
    # first converged "in cycle 0" -> the detector inverts two cycles later, at cycle 3
    assert [("sensor_change" in e) for e in events] == [False, False, True]
    assert events[2]["sensor_change"] == ["I1 begin"]
    if after_change == "continue":
        assert events[2]["mode"] == "converged" and events[2]["k"] == 2    # the winner meets the change
        if not events[2]["success"]:                                        # eq. (3) from the old p
            assert max(events[2]["probabilities"]) == pytest.approx(0.4 * 0.93)
    else:
        assert events[2]["mode"] == "learning"                              # one trial from uniform p
        expected = lrp_update(np.full(8, 1 / 8), events[2]["k"] - 1, events[2]["success"], 0.5, 0.6)
        assert np.allclose(events[2]["probabilities"], expected)


def test_a_fault_after_convergence_needs_the_run_to_go_on_after_it(tmp_path, capsys):
    from mmb_lite.cli import main

    code = main(["validate", "scenarios/memory_sink.toml", "--set", "protocol.continue_after_convergence=false"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "memory_sink.toml" in err[0] and "protocol.continue_after_convergence" in err[0]


def test_a_resumed_run_carries_the_change_schedule():
    """Checkpoint the senses between two cycles, restore into fresh ones: the same readings
    and changes from there on (what `run --resume` relies on)."""
    from mmb_lite import checkpoint

    def fault():
        return Fault("bias", 1, 0.0, 1.0, after_convergence_cycles=2, end_after_reconvergence_cycles=1)

    before = [False, False, False, True, True, True, False, False, False, True, True, True, True]
    a = _senses(fault())
    for c, conv in enumerate(before[:6], start=1):          # the fault began in cycle 6
        a.begin_cycle(c, conv)
        a.read(0.0, 0.0, cycle=c)
    saved = {"senses": checkpoint.capture(a), "detector": checkpoint.capture(a.detectors[0])}
    b = _senses(fault())
    checkpoint.restore(b, checkpoint.loads(checkpoint.dumps(saved))["senses"])
    checkpoint.restore(b.detectors[0], checkpoint.loads(checkpoint.dumps(saved))["detector"])
    for c, conv in enumerate(before[6:], start=7):
        assert a.begin_cycle(c, conv) == b.begin_cycle(c, conv)
        assert a.read(0.0, 0.0, cycle=c)[0] == b.read(0.0, 0.0, cycle=c)[0]
        assert a.settled(conv) == b.settled(conv)
    assert a.changes == b.changes == {6: ["I1 begin"], 11: ["I1 end"]}
