"""A run's learning phases around sensor changes (mmb_lite.study.phases) and their comparison
across a study's arms (mmb_lite.study.phase_report): censored phases counted as lower bounds
and marked so, never dropped."""

import json

import pytest

from mmb_lite.record import Cycle
from mmb_lite.scenario import Fault, Sensor
from mmb_lite.study.phase_report import Arm, median_is_exact, paired_differences, study_arms, summary_markdown
from mmb_lite.study.phases import Phase, RunPhases, changes, main, phases, run_phases

SUITABLE = [[2, 5, 6], [1, 7, 8], [2, 5, 6]]
TINY = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1", "protocol.t_max_s=2", "protocol.max_cycles=4",
        "sensors[0].faults[0].start_cycle=3"]


def ev(c, top, k=1, change=None, success=False, sim=10.0):
    p = [(1 - top) / 7] * 8
    p[k - 1] = top
    return Cycle(cycle=c, k=k, alpha=(0,) * 8, mode="learning", success=success, min_distance_m=1.0,
                 final_distance_m=1.0, eval_time_s=1.0, start=(0.0, 0.0, 0.0), accepted_moves=0,
                 probabilities=tuple(p), sim_time_s=sim, wall_time_s=0.0, sensor_change=tuple(change or ()))


def test_phases_count_cycles_from_each_change_to_reconvergence():
    events = [ev(1, 0.3), ev(2, 0.95, 2, success=True), ev(3, 0.95, 2, success=True),   # converged on k = 2
              ev(4, 0.95, 2, ["I1 begin"], success=True),            # the winner survived the change once
              ev(5, 0.38, 2), ev(6, 0.6, 7), ev(7, 0.92, 7),         # ... then left and re-converged on 7
              ev(8, 0.92, 7, ["I1 end"]), ev(9, 0.5, 7)]             # undone; the run ended unconverged
    ph = phases(events, 0.9, suitable=SUITABLE)
    assert [(p.start, p.end, p.converged_cycle, p.winner, p.cycles, p.censored, p.suitable) for p in ph] == [
        (1, 3, 2, 2, 2, False, True), (4, 7, 7, 7, 4, False, True), (8, 9, None, None, 3, True, None)]
    assert [(p.trials, p.successes) for p in ph] == [(3, 2), (4, 1), (2, 0)]
    assert (ph[1].previous_winner, ph[1].previous_winner_trials, ph[1].previous_winner_successes) == (2, 2, 1)
    assert (ph[2].previous_winner, ph[2].previous_winner_trials, ph[2].previous_winner_successes) == (7, 2, 0)
    assert ph[2].to_dict()["censored"] and ph[2].to_dict()["cycles"] == 3     # said so, not dropped


def test_a_fault_at_a_fixed_cycle_or_time_starts_a_phase():
    events = [ev(c, 0.5, sim=10.0) for c in range(1, 7)]             # cycle c ends at 10 c s
    sensors = [Sensor("I1", 0.0, 0.0, (Fault("dead", 3, 0.0, 0.0),)),
               Sensor("I2", 0.0, 0.0, (Fault("bias", 1, 0.0, 0.5),            # from the first reading: no change
                                       Fault("drift", 2, 35.0, 0.1),          # acts from 35 s: in cycle 4
                                       Fault("stuck", 9, 0.0, 0.0)))]         # never acted in this run
    assert changes(events, sensors) == {3: ["I1 dead"], 4: ["I2 drift"]}
    ph = phases(events, 0.9, sensors=sensors)
    assert [(p.start, p.end, p.change, p.censored, p.cycles) for p in ph] == [
        (1, 2, None, True, 3), (3, 3, ["I1 dead"], True, 2), (4, 6, ["I2 drift"], True, 4)]


def _run(seed, cycles, *phs, backend="planar"):
    return RunPhases(f"runs/{seed}", seed, cycles, {"scenario": {"backend": backend}}, list(phs))


FIRST = Phase(1, 10, None, 10, 2, suitable=True)


def test_the_study_summary_counts_censored_phases_as_lower_bounds():
    """A phase that never re-converged counts at (cycles it had + 1) and its median is
    marked as a bound when such runs could have lowered it; the difference table compares
    the two arms."""
    fast = Phase(11, 14, ["I1 begin"], 14, 8, previous_winner=2, previous_winner_trials=2, suitable=True)
    undo = Phase(15, 20, ["I1 end"], 20, 2, suitable=True)
    never = Phase(11, 30, ["I1 begin"], None, None, previous_winner=2, previous_winner_trials=3,
                  previous_winner_successes=1)
    late = Phase(15, 30, ["I1 end"], 20, 2, suitable=True)
    cont = Arm("lrp", "continue", [_run(s, 20, FIRST, fast, undo) for s in (1, 2, 3)])
    rest = Arm("lrp", "restart", [_run(1, 30, FIRST, never), _run(2, 30, FIRST, never), _run(3, 30, FIRST, fast, late)])
    assert cont.cycles(1) == ([4.0] * 3, [False] * 3)
    assert rest.cycles(1) == ([21.0, 21.0, 4.0], [True, True, False])      # 30 - 11 + 2
    md = summary_markdown([cont, rest])
    row_c = next(line for line in md.splitlines() if line.startswith("| lrp | continue"))
    row_r = next(line for line in md.splitlines() if line.startswith("| lrp | restart"))
    assert "| 3/3 = 1.00" in row_c and "| 4 [4, 4] |" in row_c and "0/6 = 0.00" in row_c
    assert "1/3 = 0.33" in row_r and ">= 21" in row_r and "2/8 = 0.25" in row_r
    assert "I1 begin: cycles to it" in md and "I1 end: the first winner re-found" in md
    # restart's runs that never re-converged can only have lowered continue - restart: upper bounds
    diff = next(line for line in md.splitlines() if line.startswith("| lrp | <= -17"))
    assert paired_differences(cont, rest, 1) == [4 - 21, 4 - 21, 0]             # seeds 1, 2, 3
    assert diff.split(" | ")[3].startswith("<= -17 [")                        # their median
    # the same runs with the arms' roles swapped: lower bounds
    swapped = summary_markdown([Arm("lrp", "continue", rest.runs), Arm("lrp", "restart", cont.runs)])
    assert next(line for line in swapped.splitlines() if line.startswith("| lrp | >= +17 ["))


def test_a_convergence_outside_the_suitable_set_is_not_a_reconvergence():
    """A phase that converged on an instantiation outside its suitable set (the scenario then
    moves on) counts as censored at the cycles it had plus one, like one that never converged."""
    wrong = Phase(11, 15, ["I1 begin"], 15, 2, previous_winner=2, previous_winner_trials=5, suitable=False)
    right = Phase(11, 17, ["I1 begin"], 17, 8, suitable=True)
    undo = Phase(16, 18, ["I1 end"], 18, 2, suitable=True)
    arm = Arm("pursuit", "continue", [_run(1, 30, FIRST, wrong, undo), _run(2, 30, FIRST, right, undo)])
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
    assert median_is_exact(vals, cens) is exact


def test_a_pair_censored_in_both_arms_leaves_the_difference_without_bound():
    """Seed 1 is censored in both arms: its paired difference can be anything, so the
    median of the differences has no bound (it was marked "<=")."""
    def run(seed, cycles_after):             # cycles_after None: never re-converged (censored)
        first = Phase(1, 5, None, 5, 1, suitable=True)
        after = Phase(6, 30 if cycles_after is None else 5 + cycles_after, ["I1 begin"],
                      None if cycles_after is None else 5 + cycles_after, None if cycles_after is None else 2,
                      suitable=None if cycles_after is None else True)
        return _run(seed, 30, first, after)
    arms = [Arm("lrp", "continue", [run(1, None), run(2, 8), run(3, 7)]),
            Arm("lrp", "restart", [run(1, None), run(2, 9), run(3, 12)])]
    head, _, row = summary_markdown(arms).strip().splitlines()[-3:]
    paired = dict(zip(*([c.strip() for c in line.strip("|").split("|")] for line in (head, row))))
    assert "censored both ways: no bound" in paired["paired by seed: median of the differences, I1 begin [95 %]"]


def test_runs_pair_by_backend_and_seed():
    first = Phase(1, 5, None, 5, 1)
    after = [Phase(6, 6 + n, ["I1 dead"], 6 + n, 2) for n in range(4)]
    a = Arm("p", "x", [_run(1, 20, first, after[0]), _run(1, 20, first, after[3], backend="dart")])
    b = Arm("p", "y", [_run(1, 20, first, after[1], backend="dart"), _run(1, 20, first, after[2])])
    assert paired_differences(a, b, 1) == [3 - 1, 0 - 2]                      # dart, then planar


def test_a_real_run_with_a_fault_and_a_study_of_two_arms(tmp_path, capsys):
    """Short runs of scenarios/fault_recovery.toml (the I1 detector dies at cycle 3): the
    phases from the run directory, the command line, and the table of a study of them."""
    pytest.importorskip("pymunk")
    from mmb_lite import Experiment, load
    from mmb_lite.study.tables import write_csv

    rows = []
    for arm in ("continue", "restart"):
        for seed in (1, 2):
            sc = load("scenarios/fault_recovery.toml", TINY + [f'protocol.after_change="{arm}"'])
            Experiment(sc, seed=seed).run(out=str(tmp_path / "runs" / f"{arm}-{seed}"))
            rows.append({"part": "lrp", "seed": seed, "status": "finished", "run_dir": f"runs/{arm}-{seed}"})
    r = run_phases(tmp_path / "runs" / "continue-1")
    assert (r.seed, r.cycles) == (1, 4)
    assert [(p.start, p.end, p.change, p.trials) for p in r.phases] == [(1, 2, None, 2), (3, 4, ["I1 dead"], 2)]
    assert main([str(tmp_path / "runs" / "restart-2")]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["after_change"] == "restart" and [p["start"] for p in printed["phases"]] == [1, 3]
    assert all("censored" in p and isinstance(p["cycles"], int) for p in printed["phases"])

    write_csv(tmp_path / "results.csv", ["part", "seed", "status", "run_dir"], rows)
    arms = study_arms(tmp_path)
    assert [(a.part, a.value, len(a.runs)) for a in arms] == [("lrp", "continue", 2), ("lrp", "restart", 2)]
    assert main(["--study", str(tmp_path), "--figure", str(tmp_path / "phases.png")]) == 0
    out = capsys.readouterr().out
    assert "| lrp | continue | 2 |" in out and "median difference continue - restart, I1 dead" in out
    assert (tmp_path / "phases.png").stat().st_size > 0
    assert main(["--study", str(tmp_path), "--by", "protocol.nonsense"]) == 2
    assert "--by: protocol.nonsense: not a key" in capsys.readouterr().err
