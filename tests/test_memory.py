"""Sensor changes placed relative to convergence, and the learner's response (issue 14)."""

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


def test_phases_count_cycles_from_each_change_to_reconvergence():
    from mmb_lite.memory import phases

    def ev(c, top, k=1, change=None, success=False):
        p = [(1 - top) / 7] * 8
        p[k - 1] = top
        return {"cycle": c, "k": k, "success": success, "probabilities": p} | ({"sensor_change": change} if change else {})

    events = [ev(1, 0.3), ev(2, 0.95, 2, success=True), ev(3, 0.95, 2, success=True),   # converged on k = 2
              ev(4, 0.95, 2, ["I1 begin"], success=True),            # the winner survived the change once
              ev(5, 0.38, 2), ev(6, 0.6, 7), ev(7, 0.92, 7),         # ... then left and re-converged on 7
              ev(8, 0.92, 7, ["I1 end"]), ev(9, 0.5, 7)]             # undone; the run ended unconverged
    ph = phases(events, 0.9, suitable=[[2, 5, 6], [1, 7, 8], [2, 5, 6]])
    assert [(p["start"], p["converged_cycle"], p["winner"], p["cycles"], p["suitable"]) for p in ph] == [
        (1, 2, 2, 2, True), (4, 7, 7, 4, True), (8, None, None, None, None)]
    assert (ph[1]["previous_winner"], ph[1]["previous_winner_trials"], ph[1]["previous_winner_successes"]) == (2, 2, 1)
    assert (ph[2]["previous_winner"], ph[2]["previous_winner_trials"], ph[2]["previous_winner_successes"]) == (7, 2, 0)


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


def _run(seed, seed_cycles, *phases):
    return {"seed": seed, "seed_cycles": seed_cycles, "phases": [dict(p) for p in phases]}


def test_the_study_summary_counts_censored_phases_as_lower_bounds():
    """A phase that never re-converged counts at (cycles it had + 1) and its median is
    marked as a bound when such runs could have lowered it; the difference table compares
    the two after_change arms."""
    from mmb_lite.memory import Arm, summary_markdown

    first = {"start": 1, "cycles": 10, "winner": 2, "suitable": True}
    fast = {"start": 11, "cycles": 4, "winner": 8, "suitable": True, "previous_winner": 2,
            "previous_winner_trials": 2, "previous_winner_successes": 0}
    undo = {"start": 15, "cycles": 6, "winner": 2, "suitable": True}
    never = {"start": 11, "cycles": None, "winner": None, "suitable": None, "previous_winner": 2,
             "previous_winner_trials": 3, "previous_winner_successes": 1}
    cont = Arm("lrp", "continue", "lrp", [_run(s, 20, first, fast, undo) for s in (1, 2, 3)])
    rest = Arm("lrp", "restart", "lrp", [_run(1, 30, first, never), _run(2, 30, first, never), _run(3, 30, first, fast, undo)])
    assert cont.cycles(1) == ([4.0] * 3, [False] * 3)
    assert rest.cycles(1) == ([21.0, 21.0, 4.0], [True, True, False])      # 30 - 11 + 2
    md = summary_markdown([cont, rest])
    row_c = next(line for line in md.splitlines() if line.startswith("| lrp | continue"))
    row_r = next(line for line in md.splitlines() if line.startswith("| lrp | restart"))
    assert "| 3/3 = 1.00" in row_c and "| 4 [4, 4] |" in row_c and "0/6 = 0.00" in row_c
    assert "1/3 = 0.33" in row_r and ">= 21" in row_r and "2/8 = 0.25" in row_r
    # restart's runs that never re-converged can only have lowered continue - restart: upper bounds
    diff = next(line for line in md.splitlines() if line.startswith("| lrp | <= -17"))
    assert diff.startswith("| lrp | <= -17 [")
    from mmb_lite.memory import paired_differences

    assert paired_differences(cont, rest, 1) == [4 - 21, 4 - 21, 0]             # seeds 1, 2, 3
    assert diff.split(" | ")[3].startswith("<= -17 [")                        # their median
    # the same runs with the arms' roles swapped: lower bounds
    swapped = summary_markdown([Arm("lrp", "continue", "lrp", rest.runs), Arm("lrp", "restart", "lrp", cont.runs)])
    assert next(line for line in swapped.splitlines() if line.startswith("| lrp | >= +17 ["))


def test_a_convergence_outside_the_suitable_set_is_not_a_reconvergence():
    """A phase that converged on an instantiation outside its suitable set (the scenario then
    moves on) counts as censored at the cycles it had plus one, like one that never converged."""
    from mmb_lite.memory import Arm

    first = {"start": 1, "cycles": 10, "winner": 2, "suitable": True}
    wrong = {"start": 11, "cycles": 5, "winner": 2, "suitable": False, "previous_winner": 2,
             "previous_winner_trials": 5, "previous_winner_successes": 0}
    right = {"start": 11, "cycles": 7, "winner": 8, "suitable": True}
    undo = {"start": 16, "cycles": 3, "winner": 2, "suitable": True}
    arm = Arm("pursuit", "continue", "pursuit", [_run(1, 30, first, wrong, undo), _run(2, 30, first, right, undo)])
    assert arm.cycles(1) == ([6.0, 7.0], [True, False])      # the wrong phase ran cycles 11-15: 5, plus one
    assert arm.cycles(2) == ([3.0, 3.0], [False, False])


@pytest.mark.parametrize("vals, cens, exact", [
    ([5, 6, 7], [False, True, False], False),            # a lower bound at the median could raise it
    ([5, 6, 7], [False, False, True], True),             # above the median: cannot change it
    ([5, 6, 7, 100], [False, False, False, True], True),
    ([5, 6, 7, 100], [False, False, True, False], False),   # one of the two middle values
    ([6, 6, 6], [True, False, False], True),             # a tie: sorted after the exact ones
    ([6, 6, 6], [True, True, False], False),
])
def test_a_median_with_lower_bounds_is_exact_only_if_none_can_move_it(vals, cens, exact):
    from mmb_lite.memory import _exact

    assert _exact(vals, cens) is exact


def test_a_pair_censored_in_both_arms_leaves_the_difference_without_bound():
    """Seed 1 is censored in both arms: its paired difference can be anything, so the
    median of the differences has no bound (it was marked "<=")."""
    from mmb_lite.memory import Arm, summary_markdown

    def run(seed, cycles_after):             # cycles_after None: never re-converged (censored)
        phases = [{"start": 1, "cycles": 5, "suitable": True, "winner": 1},
                  {"start": 6, "cycles": cycles_after, "suitable": cycles_after is not None,
                   "winner": None if cycles_after is None else 2, "previous_winner_trials": 0}]
        return {"seed": seed, "phases": phases, "seed_cycles": 30}
    arms = [Arm("lrp", "continue", "lrp", runs=[run(1, None), run(2, 8), run(3, 7)]),
            Arm("lrp", "restart", "lrp", runs=[run(1, None), run(2, 9), run(3, 12)])]
    paired = summary_markdown(arms).strip().splitlines()[-1].split("|")
    assert "censored both ways: no bound" in paired[4]          # paired by seed, after the change
