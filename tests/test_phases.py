"""A run's learning phases around sensor changes (mmb_lite.study.phases) and their comparison
across a study's arms (mmb_lite.study.phase_report): a phase that never re-converged is censored
at the cycles it was observed, counted in every Kaplan-Meier median, never dropped."""

import json

import pytest

from helpers import ROOT, no_raster
from mmb_lite.record import Cycle
from mmb_lite.scenario import Fault, Sensor
from mmb_lite.study.phase_report import Arm, default_pairs, phase_comparison, study_arms, summary_markdown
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
        (1, 3, 2, 2, 2, False, True), (4, 7, 7, 7, 4, False, True), (8, 9, None, None, 2, True, None)]
    assert [(p.trials, p.successes) for p in ph] == [(3, 2), (4, 1), (2, 0)]
    assert (ph[1].previous_winner, ph[1].previous_winner_trials, ph[1].previous_winner_successes) == (2, 2, 1)
    assert (ph[2].previous_winner, ph[2].previous_winner_trials, ph[2].previous_winner_successes) == (7, 2, 0)
    assert ph[2].to_dict()["censored"] and ph[2].to_dict()["cycles"] == 2     # observed 2 cycles: said so, not dropped


def test_a_fault_at_a_fixed_cycle_or_time_starts_a_phase():
    events = [ev(c, 0.5, sim=10.0) for c in range(1, 7)]             # cycle c ends at 10 c s
    sensors = [Sensor("I1", 0.0, 0.0, (Fault("dead", 3, 0.0, 0.0),)),
               Sensor("I2", 0.0, 0.0, (Fault("bias", 1, 0.0, 0.5),            # from the first reading: no change
                                       Fault("drift", 2, 35.0, 0.1),          # acts from 35 s: in cycle 4
                                       Fault("stuck", 9, 0.0, 0.0)))]         # never acted in this run
    assert changes(events, sensors) == {3: ["I1 dead"], 4: ["I2 drift"]}
    ph = phases(events, 0.9, sensors=sensors)
    assert [(p.start, p.end, p.change, p.censored, p.cycles) for p in ph] == [
        (1, 2, None, True, 2), (3, 3, ["I1 dead"], True, 1), (4, 6, ["I2 drift"], True, 3)]


def _run(seed, cycles, *phs, backend="planar", window=0):
    return RunPhases(f"runs/{seed}", seed, cycles,
                     {"scenario": {"backend": backend}, "protocol": {"stop_after_change_cycles": window}}, list(phs))


FIRST = Phase(1, 10, None, 10, 2, suitable=True)


def test_a_carried_over_convergence_counts_when_its_instantiation_is_still_suitable():
    """The detector dies; the winner k = 4 did not read it: converged in the change's own
    cycle (1 cycle). A winner outside the new set must fail and be re-learnt; a convergence on
    an instantiation outside the set is no re-convergence (strayed), the phase looks on."""
    kept = [ev(1, 0.3), ev(2, 0.95, 4, success=True), ev(3, 0.95, 4, ["I1 begin"], success=True), ev(4, 0.95, 4)]
    ph = phases(kept, 0.9, suitable=[[2, 4, 5], [4, 5, 7]])
    assert [(p.converged_cycle, p.winner, p.cycles, p.censored, p.suitable) for p in ph] == [
        (2, 4, 2, False, True), (3, 4, 1, False, True)]
    assert ph[1].previous_winner == 4 and ph[1].outcomes == (True, False) and ph[1].failures(30) == 1
    lost = [ev(1, 0.3), ev(2, 0.95, 2, success=True), ev(3, 0.38, 2, ["I1 begin"]), ev(4, 0.92, 1),   # strays to k = 1
            ev(5, 0.5, 1), ev(6, 0.7, 5, success=True), ev(7, 0.91, 5, success=True), ev(8, 0.91, 5, success=True)]
    ph = phases(lost, 0.9, suitable=[[2, 4, 5], [4, 5, 7]])
    assert (ph[1].converged_cycle, ph[1].winner, ph[1].cycles, ph[1].strayed, ph[1].suitable) == (7, 5, 5, 1, True)
    assert ph[1].failures(3) == 3 and ph[1].failures(30) == 3
    never = phases(lost[:5], 0.9, suitable=[[2, 4, 5], [4, 5, 7]])[1]
    assert (never.censored, never.cycles, never.strayed, never.suitable) == (True, 3, 1, False)   # observed 3 cycles


def test_the_study_summary_uses_kaplan_meier_and_counts_censored_runs():
    """A phase that never re-converged is censored at the cycles it was observed: the
    Kaplan-Meier median, the censored runs counted, and the log-rank comparison."""
    fast = Phase(11, 40, ["I1 begin"], 14, 5, previous_winner=2, previous_winner_trials=2, suitable=True,
                 outcomes=(False,) * 3 + (True,) * 27)
    never = Phase(11, 40, ["I1 begin"], None, None, previous_winner=2, previous_winner_trials=3,
                  previous_winner_successes=1, outcomes=(False,) * 30)
    cont = Arm("lrp_continue", "continue", [_run(s, 40, FIRST, fast, window=30) for s in (1, 2, 3)],
               suitable=[[2, 4, 5], [4, 5, 7]])
    rest = Arm("lrp_restart", "restart", [_run(1, 40, FIRST, never, window=30), _run(2, 40, FIRST, never, window=30),
                                          _run(3, 40, FIRST, fast, window=30)], suitable=[[2, 4, 5], [4, 5, 7]])
    assert cont.times(1) == ([4, 4, 4], [True] * 3)
    assert rest.times(1) == ([30, 30, 4], [False, False, True])          # censored at the 30 cycles observed
    assert cont.failures(1) == [3, 3, 3] and rest.failures(1) == [30, 30, 3]
    assert cont.old_winner_suitable(1) == (0, 3)
    md = summary_markdown([cont, rest], pairs=[(cont, rest)])
    after = md.split("**After change 1.**")[1]
    row_r = next(line for line in after.splitlines() if line.startswith("| lrp_restart | restart"))
    assert "1/3 = 0.33" in row_r and "2 of 3 censored at 30" in row_r and "not reached" in row_r
    assert "21.00 [" in row_r                                           # mean failures (30 + 30 + 3) / 3
    cmp = phase_comparison({"kind": "cycles", "phase": 1}, cont, rest)
    assert cmp.effect[0] > 1                                           # continue re-converges sooner
    assert "log-rank" in cmp.measured and "Schoenfeld, 4 convergences" in cmp.detectable
    fails = phase_comparison({"kind": "failures", "phase": 1}, cont, rest)
    assert fails.effect[0] == pytest.approx(3 - 21) and "permutation" in fails.measured
    assert "| lrp_continue continue | lrp_restart restart | 1 | failures in the window |" in md


def test_comparisons_are_repeated_within_each_stratum_of_the_old_winner():
    """A carried-over p re-converges at once where the old winner is still suitable and must
    unlearn it where it is not: the comparison is given for each stratum, with its own runs."""
    kept = Phase(11, 40, ["I1 dead"], 11, 4, previous_winner=4, suitable=True, outcomes=(True,) * 30)     # 1 cycle
    slow = Phase(11, 40, ["I1 dead"], 30, 5, previous_winner=2, suitable=True, outcomes=(False,) * 20 + (True,) * 10)
    relearn = Phase(11, 40, ["I1 dead"], 20, 5, previous_winner=4, suitable=True, outcomes=(False,) * 10 + (True,) * 20)
    quick = Phase(11, 40, ["I1 dead"], 15, 5, previous_winner=2, suitable=True, outcomes=(False,) * 5 + (True,) * 25)
    sets = [[2, 4, 5], [4, 5, 7]]
    cont = Arm("lrp_continue", "continue", [_run(s, 40, FIRST, kept, window=30) for s in (1, 2, 3)]
               + [_run(s, 40, FIRST, slow, window=30) for s in (4, 5)], suitable=sets)
    rest = Arm("lrp_restart", "restart", [_run(s, 40, FIRST, relearn, window=30) for s in (1, 2, 3)]
               + [_run(s, 40, FIRST, quick, window=30) for s in (4, 5)], suitable=sets)
    still, lost = cont.by_old_winner(1)
    assert [r.seed for r in still.runs] == [1, 2, 3] and [r.seed for r in lost.runs] == [4, 5]
    assert still.times(1) == ([1, 1, 1], [True] * 3) and lost.times(1) == ([20, 20], [True] * 2)
    assert Arm("p", "x", cont.runs).by_old_winner(1) is None            # no suitable sets: no strata
    md = summary_markdown([cont, rest], pairs=[(cont, rest)])
    rows = {line.split(" | ")[3]: line for line in md.splitlines() if line.startswith("| lrp_continue continue |")}
    kept_row = rows["cycles to re-convergence, runs whose old winner is still suitable"]
    lost_row = rows["cycles to re-convergence, runs whose old winner is no longer suitable"]
    assert "median 1 " in kept_row and "median 10 " in kept_row          # 1 cycle against 10
    assert "median 20 " in lost_row and "median 5 " in lost_row          # here continue is the slower
    fails = rows["failures in the window, runs whose old winner is no longer suitable"]
    assert "20.00 (n = 2) vs 5.00 (n = 2)" in fails


def test_runs_not_observed_for_the_whole_window_do_not_count_in_the_failures():
    short = Phase(11, 20, ["I1 dead"], 12, 4, outcomes=(False,) + (True,) * 9)       # the cap came first
    full = Phase(11, 40, ["I1 dead"], 12, 4, outcomes=(False,) * 2 + (True,) * 28)
    arm = Arm("p", "x", [_run(1, 20, FIRST, short, window=30), _run(2, 40, FIRST, full, window=30)])
    assert arm.window == 30 and arm.failures(1) == [2]


def test_runs_pair_by_part_and_value():
    first = Phase(1, 5, None, 5, 1)
    after = [Phase(6, 6 + n, ["I1 dead"], 6 + n, 2) for n in range(4)]
    a = Arm("p", "x", [_run(1, 20, first, after[0])])
    b = Arm("p", "y", [_run(1, 20, first, after[1])])
    c = Arm("q", "x", [_run(1, 20, first, after[2])])
    assert default_pairs([a, b, c]) == [(a, b)]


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
    assert "| lrp | continue | 2 | 2 |" in out and "| lrp continue | lrp restart | 1 | cycles to re-convergence |" in out
    assert (tmp_path / "phases.png").stat().st_size > 0
    assert main(["--study", str(tmp_path), "--by", "protocol.nonsense"]) == 2
    assert "--by: protocol.nonsense: not a key" in capsys.readouterr().err


def test_a_study_report_judges_phase_claims_and_shows_the_phases(tmp_path):
    """A tiny memory study through mmb-lite sweep and report: the dead detector after a
    convergence forced in cycle 1 (beta 0.9, a critic every run passes), a window of 3 cycles;
    the report's claims on phase 1 get verdicts, and its learning-phase section and figure exist."""
    pytest.importorskip("pymunk")
    from mmb_lite.cli import main as cli

    study = tmp_path / "mem.toml"
    scen = (ROOT / "scenarios" / "memory_dead.toml").as_posix()
    tiny = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1", "protocol.t_max_s=1", "protocol.d_threshold_m=4.0",
            "protocol.stop_after_change_cycles=3", "protocol.max_cycles=6", "learner.beta=0.9"]
    study.write_text(f'''[study]
name = "mem"
scenario = "{scen}"
seeds = "1-3"
suitable = [4, 5, 7]
sets = {json.dumps(tiny)}
[study.parts.cont]
sets = {json.dumps(tiny + ['protocol.after_change="continue"'])}
[study.parts.rest]
sets = {json.dumps(tiny + ['protocol.after_change="restart"'])}
[[study.claims]]
text = "failures differ"
part = "cont"
reference = "rest"
kind = "failures"
phase = 1
equivalence_margin = 2.0
[[study.claims]]
text = "cycles differ"
part = "cont"
reference = "rest"
kind = "cycles"
phase = 1
''')
    out = tmp_path / "study"
    assert cli(["sweep", str(study), "--out", str(out), "--jobs", "1", "--quiet"]) == 0
    with no_raster():                   # the report's text is the subject; the figure is drawn above
        assert cli(["report", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert "## Learning phases around the sensor changes" in md and (out / "report-phases.png").stat().st_size > 0
    claims = md.split("## Claims")[1].split("##")[0]
    row = next(line for line in claims.splitlines() if line.startswith("| failures differ"))
    assert "after change 1, part `cont` differs from part `rest`" in row and "permutation test" in row
    assert "Holm-adjusted" in row and ("does not hold" in row or "not detected" in row or "holds" in row)
    after = md.split("**After change 1.**")[1]
    assert "| cont | planar | 3 | 3 | I1 begin |" in after        # every seed reached the change
    assert "(W = 3)" in after
    # the runs' own rows give their state at the end and their length, not a time to convergence
    over = md.split("## Overview")[1].split("## Part")[0]
    assert "converged at the end" in over and "cycles run: median (range)" in over and "Kaplan-Meier" not in over
    assert not (out / "report-cycles.png").exists()
