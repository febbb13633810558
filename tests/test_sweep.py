"""Studies: `mmb-lite sweep` and `mmb-lite report` on tiny scenarios (2 epochs, 2-3 cycles).

* a cell is exactly the `mmb-lite run` it names (events.jsonl compared), grid cells too;
* results.csv / cycles.csv: a row per run / per cycle, consistent with each other;
* resuming skips finished runs with the same resolved scenario and re-runs the others;
* bad input (a cell, seeds, --scheduler without Dask, an unreachable scheduler) is exit 2
  before anything is written; a failing run is recorded and the others go on (exit 1);
* a real 2-worker Dask LocalCluster gives the local pool's results;
* Wilson intervals and the report's claims on a table with known numbers (three-valued
  verdicts; tests/test_stats.py has the statistics behind them).
"""

import csv
import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mmb_lite import cli, plugins
from mmb_lite.errors import ScenarioError
from mmb_lite.files import Folder
from mmb_lite.runlog import read_events, strip_wall_times
from mmb_lite.study import load_study, parse_grid, parse_seeds, study_from_scenario, sweep
from mmb_lite.study.stats import bootstrap_median, bootstrap_median_difference, wilson

from helpers import ROOT, no_raster

TINY = ["protocol.epochs=2", "protocol.max_cycles=2", "protocol.t_max_s=3", "protocol.leg_cycles_per_epoch=2"]


def _sets(*extra):
    return [a for ov in (*TINY, *extra) for a in ("--set", ov)]


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _without_wall(rows):
    return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in rows]


POOL = pytest.mark.xdist_group("pool-study")     # one test process makes the pool's study for its tests


@pytest.fixture(scope="module")
def pool_study(tmp_path_factory):
    """Seeds 1-2 x protocol.epochs in {2, 3} on the local pool, one process (runs share it)."""
    out = tmp_path_factory.mktemp("sweep") / "study"
    args = ["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "1-2", "--grid", "protocol.epochs=2,3",
            "--set", "protocol.max_cycles=2", "--set", "protocol.t_max_s=3", "--out", str(out), "--jobs", "1", "--quiet"]
    assert cli.main(args) == 0
    return out


@POOL
def test_a_cell_is_exactly_the_run_it_names(pool_study, tmp_path):
    # seed 2 with 3 epochs ran last in its worker process, after the three other runs: no
    # state leaks between runs (one direct run to compare: each costs as much as a cell)
    for epochs in (3,):
        run = tmp_path / f"run{epochs}"
        assert cli.main(["run", str(ROOT / "scenarios/paper_exp1.toml"), "--seed", "2", "--out", str(run),
                         "--quiet", "--set", "protocol.max_cycles=2", "--set", "protocol.t_max_s=3",
                         "--set", f"protocol.epochs={epochs}"]) == 0
        cell = pool_study / "runs" / f"paper_exp1-planar-2-protocol.epochs={epochs}"
        assert strip_wall_times(read_events(cell)) == strip_wall_times(read_events(run))
        # the same resolved scenario; only the first line, the run id, differs
        cell_toml, run_toml = ((d / "scenario.toml").read_text().split("\n", 1) for d in (cell, run))
        assert cell_toml[0] != run_toml[0] and cell_toml[1] == run_toml[1]
    study = json.loads((pool_study / "study.json").read_text())
    cmds = [c["command"] for c in study["cells"]]
    assert any(c.endswith("--seed 2 --set protocol.max_cycles=2 --set protocol.t_max_s=3 --set protocol.epochs=3") for c in cmds)


@POOL
def test_results_and_cycles_tables_are_tidy_and_agree(pool_study):
    results = _csv(pool_study / "results.csv")
    cycles = _csv(pool_study / "cycles.csv")
    assert len(results) == 4
    for col in ("study", "scenario", "backend", "seed", "protocol.epochs", "status", "converged", "winner",
                "winner_alpha", "cycles", "successes_k1", "trials_k8", "sim_time_s", "wall_time_s", "run_dir"):
        assert col in results[0]
    assert {(r["seed"], r["protocol.epochs"]) for r in results} == {(s, e) for s in "12" for e in "23"}
    assert all(r["status"] == "finished" for r in results)
    assert len(cycles) == sum(int(r["cycles"]) for r in results) == 8
    for r in results:
        mine = [c for c in cycles if c["cell"] == r["cell"]]
        for k in range(1, 9):
            assert int(r[f"trials_k{k}"]) == sum(c["k"] == str(k) for c in mine)
            assert int(r[f"successes_k{k}"]) == sum(c["k"] == str(k) and c["success"] == "True" for c in mine)
        summary = json.loads((pool_study / r["run_dir"] / "summary.json").read_text())
        assert float(r["sim_time_s"]) == summary["sim_time_s"]
        assert abs(sum(float(mine[-1][f"p_k{k}"]) for k in range(1, 9)) - 1) < 1e-9


def test_resume_skips_finished_runs_and_reruns_the_others(tmp_path):
    out = tmp_path / "s"
    study = study_from_scenario(ROOT / "scenarios/paper_exp1.toml", (1, 2, 3), sets=TINY)
    first = sweep(study, out, jobs=2, quiet=True)
    assert (first.ran, first.skipped, first.failed) == (3, 0, [])
    table = _without_wall(_csv(out / "results.csv"))
    again = sweep(study, out, jobs=2, quiet=True)
    assert (again.ran, again.skipped) == (0, 3)
    # a run killed half-way (no finished summary) and a run of another scenario are re-run
    s2 = out / "runs" / "paper_exp1-planar-2" / "summary.json"
    s2.write_text(s2.read_text().replace('"status": "finished"', '"status": "running"'))
    sc3 = out / "runs" / "paper_exp1-planar-3" / "scenario.toml"
    sc3.write_text(sc3.read_text().replace("t_max_s = 3.0", "t_max_s = 2.5"))
    # a run recorded before a key existed (the key at its default) is the same run
    sc1 = out / "runs" / "paper_exp1-planar-1" / "scenario.toml"
    assert "reset_each_cycle = true\n" in sc1.read_text()
    sc1.write_text(sc1.read_text().replace("reset_each_cycle = true\n", ""))
    s1 = sc1.parent / "summary.json"           # ... and its summary the digest of that text
    body = sc1.read_text().split("\n", 1)[1]
    s1.write_text(json.dumps(dict(json.loads(s1.read_text()),
                                  scenario_sha256=hashlib.sha256(body.encode()).hexdigest())))
    third = sweep(study, out, jobs=2, quiet=True)
    assert (third.ran, third.skipped) == (2, 1)
    assert _without_wall(_csv(out / "results.csv")) == table
    # another study may not take over the directory
    other = study_from_scenario(ROOT / "scenarios/paper_exp2.toml", (1,), sets=TINY)
    with pytest.raises(ScenarioError, match="holds the study 'paper_exp1'"):
        sweep(other, out, quiet=True)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork: pool workers do not inherit descriptors")
def test_a_forked_worker_does_not_keep_the_lock_its_parent_released(tmp_path):
    """A sweep's pool workers are forked while the sweep holds its folder's lock; one still
    shutting down when the sweep returns must not hold that lock for the next sweep (what
    made the resume test above fail now and then on a loaded machine: "in use")."""
    folder = Folder.open(tmp_path / "s", create=True)
    lock = folder.lock({"doing": "a sweep"})
    r, w = os.pipe()                                # the parent tells the child when to end
    ready_r, ready_w = os.pipe()                    # the child tells the parent it runs
    pid = os.fork()
    if pid == 0:                                    # the worker: alive until the parent has looked
        try:
            os.close(w)
            os.write(ready_w, b"1")                 # past fork: its fork hooks have run
            os.read(r, 1)
        finally:
            os._exit(0)
    os.close(r)
    os.close(ready_w)
    try:
        assert os.read(ready_r, 1) == b"1"
        lock.release()
        assert not folder.held()
        with folder.lock({"doing": "the next sweep"}):       # taken while the child still lives
            assert folder.held()
    finally:
        os.close(w)
        os.close(ready_r)
        os.waitpid(pid, 0)
        folder.close()


@pytest.mark.slow
def test_driver_killed_loses_at_most_the_runs_in_flight(tmp_path):
    out = tmp_path / "k"
    cmd = [sys.executable, "-m", "mmb_lite", "sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "1-6",
           "--out", str(out), "--jobs", "2", "--quiet", *_sets("protocol.epochs=4")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(
            '"finished": true' in p.read_text() for p in out.glob("runs/*/summary.json")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(1.5)                                  # the workers notice the driver is gone
    finished = sum('"finished": true' in p.read_text() for p in out.glob("runs/*/summary.json"))
    assert 1 <= finished < 6
    study = study_from_scenario(ROOT / "scenarios/paper_exp1.toml", parse_seeds("1-6"),
                                sets=[*TINY, "protocol.epochs=4"])
    done = sweep(study, out, jobs=2, quiet=True)
    assert done.skipped == finished and done.ran == 6 - finished and not done.failed
    assert all(r["status"] == "finished" for r in _csv(out / "results.csv"))


def test_a_bad_cell_is_exit_2_naming_it_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "bad"
    code = cli.main(["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "1-2", "--grid",
                     "protocol.epochs=2,-1", "--out", str(out), "--quiet", *_sets()])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith("error: cell paper_exp1-planar-1-protocol.epochs=-1:") and "protocol.epochs" in err[0]
    assert not out.exists()
    for bad in (["--seeds", "3-1"], ["--seeds", "x"], ["--grid", "protocol.epochs"], ["--backend", "nosuch"],
                ["--jobs", "0"]):
        code = cli.main(["sweep", str(ROOT / "scenarios/paper_exp1.toml"), *bad, "--out", str(out), "--quiet"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith("error: "), (bad, err)
    assert not out.exists()


def test_dry_run_lists_every_cell_and_runs_nothing(tmp_path, capsys):
    out = tmp_path / "dry"
    assert cli.main(["sweep", str(ROOT / "studies/reproduction.toml"), "--backend", "planar", "--seeds", "1-2",
                     "--grid", "learner.beta=0.3,0.5", "--out", str(out), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "12 runs of the study reproduction; nothing run"
    line = next(ln for ln in lines if ln.startswith("exp2-planar-2-learner.beta=0.5: mmb-lite run "))
    assert line.endswith("paper_exp2.toml --backend planar --seed 2 --set learner.beta=0.5")
    assert not out.exists()


def test_scheduler_without_dask_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)           # import distributed -> ImportError
    code = cli.main(["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--scheduler", "local",
                     "--out", str(tmp_path / "x"), "--quiet", *_sets()])
    err = capsys.readouterr().err
    assert code == 2 and "mmb-lite[cluster]" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_unreachable_scheduler_is_bad_input_within_its_timeout():
    pytest.importorskip("distributed")
    from mmb_lite.study.engines import DaskCluster

    with pytest.raises(ScenarioError, match="cannot reach a Dask scheduler at tcp://127.0.0.1:1 within 1 s"):
        with DaskCluster("tcp://127.0.0.1:1", timeout=1.0):       # the client's own timeout ends the wait
            pass


def test_a_failed_run_is_recorded_and_the_others_go_on(tmp_path, capsys):
    out = tmp_path / "f"
    with plugins.registered("backends", "nanbot", "nan_backend:NaNBackend"):        # inherited by fork
        code = cli.main(["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "1", "--backend",
                         "nanbot,planar", "--out", str(out), "--jobs", "2", "--quiet", *_sets("protocol.max_cycles=3")])
    assert code == 1
    rows = {r["backend"]: r for r in _csv(out / "results.csv")}
    assert rows["planar"]["status"] == "finished"
    assert rows["nanbot"]["status"] == "failed" and "SimulationError" in rows["nanbot"]["error"]
    assert "non-finite" in (out / "runs" / "paper_exp1-nanbot-1" / "error.txt").read_text()
    assert "failed: paper_exp1-nanbot-1" in capsys.readouterr().err


@pytest.mark.slow
@POOL
def test_a_local_dask_cluster_gives_the_pools_results(pool_study, tmp_path):
    """--scheduler local: the sweep starts its own cluster (2 workers), runs on it and closes
    it; seed 2's two cells (one per worker) as the pool ran them, after other runs in its
    process. (tests/test_dask_security.py runs a sweep on a running TLS cluster by default.)"""
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    args = ["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "2", "--grid", "protocol.epochs=2,3",
            "--set", "protocol.max_cycles=2", "--set", "protocol.t_max_s=3", "--out", str(out), "--scheduler", "local",
            "--jobs", "2", "--quiet"]
    assert cli.main(args) == 0
    for table in ("results.csv", "cycles.csv"):
        dask = _without_wall(_csv(out / table))
        pool = [r for r in _without_wall(_csv(pool_study / table)) if r["seed"] == "2"]
        assert dask and dask == pool
    assert json.loads((out / "study.json").read_text())["engine"] == "a local Dask cluster (2 workers)"


# --------------------------------------------------------------------------- specs

def test_seed_specs_and_grid_values():
    assert parse_seeds("1-3,7") == (1, 2, 3, 7)
    assert parse_seeds("4,1,4") == (1, 4)
    assert parse_seeds([2, 1]) == (1, 2)
    for bad in ("", "0-", "-1", "1..3", "a", True, [1.5]):
        with pytest.raises(ScenarioError):
            parse_seeds(bad)
    assert parse_grid("protocol.d_threshold_m=0.5,1,1.5") == ("protocol.d_threshold_m", (0.5, 1, 1.5))
    assert parse_grid("learner.plugin=lrp,lri") == ("learner.plugin", ("lrp", "lri"))
    assert parse_grid('learner={plugin="lri", beta=0.5},{plugin="lrp"}')[1][0] == {"plugin": "lri", "beta": 0.5}
    assert parse_grid("world.target=[1, 0],[2, 0]")[1] == ([1, 0], [2, 0])
    with pytest.raises(ScenarioError, match="twice"):
        parse_grid("protocol.epochs=2,2")


def test_a_grid_value_reaches_the_run_as_its_override(tmp_path):
    study = study_from_scenario(ROOT / "scenarios/paper_exp1.toml", (1,), sets=TINY,
                                grid=[parse_grid('learner={plugin="lri", beta=0.4},{plugin="pursuit"}')])
    cells = study.cells()
    assert [c.resolved["learner"]["plugin"] for c in cells] == ["lri", "pursuit"]
    assert cells[0].resolved["learner"]["beta"] == 0.4
    assert len({c.id for c in cells}) == 2


def test_the_reproduction_study_file(tmp_path):
    study = load_study(ROOT / "studies/reproduction.toml")
    cells = study.cells()
    count = {}
    for c in cells:
        count[(c.part, c.backend)] = count.get((c.part, c.backend), 0) + 1
    assert count == {("exp1", "planar"): 60, ("exp1", "dart"): 40, ("exp1_learning_off", "planar"): 20,
                     ("exp2", "planar"): 60, ("exp2", "dart"): 30}      # held-out seeds 21 onward
    assert min(c.seed for c in cells) == 21
    planar = study.with_options(backends=["planar"], seeds=(1, 2))
    assert {(c.part, c.backend) for c in planar.cells()} == {("exp1", "planar"), ("exp1_learning_off", "planar"),
                                                             ("exp2", "planar")}
    reduced = {(c.part, c.backend, c.seed) for c in study.with_options(seeds=(1, 2)).cells()}
    assert reduced == {(p, b, s) for p, b in count for s in (1, 2)}
    off = [c for c in cells if c.part == "exp1_learning_off"][0]
    assert off.resolved["behavior"]["learning_rate"] == 0.0 and off.resolved["protocol"]["max_cycles"] == 10
    bad = tmp_path / "bad.toml"
    bad.write_text('[study]\nscenario = "../x.toml"\nseedz = "1-2"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml: study.seedz: unknown key"):
        load_study(bad)


# --------------------------------------------------------------------------- statistics and the report

def test_wilson_interval_against_known_values():
    lo, hi = wilson(20, 20)
    assert lo == pytest.approx(0.8389, abs=1e-4) and hi == 1.0
    assert wilson(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert all(math.isnan(v) for v in wilson(0, 0))
    for s in range(0, 31):                          # every interval contains its rate, inside [0, 1]
        a, b = wilson(s, 30)
        assert 0 <= a <= s / 30 <= b <= 1


def test_bootstrap_intervals_are_seeded_and_cover_the_median():
    x = [4, 5, 9, 12, 17, 18, 22, 30, 41, 65]
    med, lo, hi = bootstrap_median(x)
    assert med == 17.5 and lo <= med <= hi and (lo, hi) == bootstrap_median(x)[1:]
    d, dlo, dhi = bootstrap_median_difference([v + 10 for v in x], x)
    assert d == 10 and dlo <= 10 <= dhi


def test_report_on_a_table_with_known_numbers(tmp_path, capsys):
    """10 seeds: 9 converge (8 into {2, 5, 6}); k = 1 succeeds 1 of 20 times."""
    d = tmp_path / "study"
    d.mkdir()
    cols = ["study", "part", "cell", "scenario", "backend", "seed", "protocol.d_threshold_m", "status", "converged",
            "winner", "winner_alpha", "cycles", "successes_k1", "successes_k2", "trials_k1", "trials_k2",
            "sim_time_s", "wall_time_s", "run_dir", "error"]
    rows = []
    for seed in range(1, 11):
        winner = {1: "", 2: 1}.get(seed, 2)
        rows.append(["s", "exp1", f"c{seed}", "paper_exp1", "planar", seed, 1.0, "finished", winner != "",
                     winner, "", 10 + seed, 1 if seed == 1 else 0, 4, 2, 8 + seed, 100.0, 1.0,   # a trial per cycle
                     f"runs/c{seed}", ""])
    with open(d / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows(rows)
    claims = [{"text": "into", "part": "exp1", "kind": "into_suitable", "suitable": [2, 5, 6], "at_least": 0.9, "of": "all"},
              {"text": "k1 fails", "part": "exp1", "kind": "success_rate", "of": [1], "suitable": None, "at_most": 0.15}]
    (d / "study.json").write_text(json.dumps({"study": "s", "grid_keys": ["protocol.d_threshold_m"], "claims": claims,
                                              "parts": [{"name": "exp1", "suitable": [2, 5, 6]}]}))
    path, lines = cli_report(capsys, d, "--suitable", "2,5,6")
    text = path.read_text()
    # decided by the interval, not the rate: 0.9 and 0.15 are inside them (tests/test_stats.py has more)
    assert ("| into | ≥ 0.9 of seeds converge into {2, 5, 6} (part `exp1`) | 8/10 = 0.80 [0.49, 0.94] "
            "**not decided at n = 10** (decided from n = 35 runs if the rate stays 0.80) |") in text
    assert "1/20 = 0.05 [0.01, 0.24] **not decided at n = 20** (decided from n = 49 evaluations" in text
    assert "k1: 1, k2: 8, none: 1" in text
    assert "| `planar` | 1.0 | 10 | 0 | 9/10 = 0.90 [0.60, 0.98] | 8/10 = 0.80 [0.49, 0.94] |" in text
    assert any("converged into {2, 5, 6} in 8/10" in ln for ln in lines)
    assert {p.name for p in d.glob("*.png")} == {"report-winners.png", "report-success.png", "report-cycles.png",
                                                  "report-vs-protocol_d_threshold_m.png"}


def cli_report(capsys, d, *extra):
    """``mmb-lite report D ...``: the report's path and the claim lines it printed before it."""
    capsys.readouterr()
    with no_raster():                   # figure files; the reduced reproduction below draws its own
        assert cli.main(["report", str(d), *extra]) == 0
    *lines, wrote = capsys.readouterr().out.splitlines()
    assert wrote.startswith("wrote ")
    return Path(wrote.removeprefix("wrote ")), lines


def test_a_reduced_reproduction_end_to_end(tmp_path, capsys):
    """The reproduction study, one planar seed and a few short cycles, into a report shaped
    like docs/reproduction.md: the claims table, then one section per part."""
    out = tmp_path / "repro"
    assert cli.main(["sweep", str(ROOT / "studies/reproduction.toml"), "--backend", "planar", "--seeds", "1",
                     "--out", str(out), "--quiet", *_sets("protocol.max_cycles=3")]) == 0
    results = _csv(out / "results.csv")
    assert sorted(r["part"] for r in results) == ["exp1", "exp1_learning_off", "exp2"]
    off = next(r for r in results if r["part"] == "exp1_learning_off")
    assert int(off["cycles"]) == 3          # --set comes after the part's own max_cycles = 10
    report = tmp_path / "reproduction.md"
    assert cli.main(["report", str(out), "--out", str(report)]) == 0
    text = report.read_text()
    assert text.startswith("# Reproduction of the paper's experiments\n")
    sections = [ln for ln in text.splitlines() if ln.startswith("## ")]
    assert sections == ["## Claims", "## Overview", "## Part `exp1` — scenario `paper_exp1`",
                        "## Part `exp1_learning_off` — scenario `paper_exp1`",
                        "## Part `exp2` — scenario `paper_exp2`", "## Figures"]
    claims = [ln for ln in text.splitlines() if ln.startswith("| ") and any(
        v in ln for v in ("**holds**", "**does not hold**", "**not decided at n = "))]
    assert len(claims) == 4
    # the claim's numbers are those of the table: the learning-off control's pooled evaluations
    s = sum(int(off[f"successes_k{k}"]) for k in range(1, 9))
    assert f"| {s}/3 = " in next(ln for ln in claims if "untrained map" in ln)
    assert (tmp_path / "reproduction-winners.png").is_file()
    assert "wrote" in capsys.readouterr().out
    # the epoch length of the learning-off part: (cycle sim time - evaluation) / epochs, median
    import statistics
    import tomllib

    epochs = tomllib.loads((out / off["run_dir"] / "scenario.toml").read_text())["protocol"]["epochs"]
    per = [(float(c["sim_time_s"]) - float(c["eval_time_s"])) / epochs
           for c in _csv(out / "cycles.csv") if c["part"] == "exp1_learning_off"]
    part_text = text[text.index("## Part `exp1_learning_off`"):]
    row = next(ln for ln in part_text.splitlines() if ln.startswith("| `planar`"))
    assert f"| {statistics.median(per):.2f} |" in row


def test_the_run_directory_reader_knows_every_state(tmp_path):
    """finished, missing (never started, unreadable), failed; a readable unfinished run has its own status."""
    from mmb_lite.study.rundirs import read_run, write_error

    d = tmp_path / "r"
    assert read_run(d).status == "missing"                     # never started
    assert cli.main(["run", str(ROOT / "scenarios/paper_exp1.toml"), "--seed", "3", "--out", str(d),
                     "--quiet", *_sets()]) == 0
    rec = read_run(d)
    assert rec.status == "finished" and [c.cycle for c in rec.run.cycles] == [1, 2]
    assert rec.scenario["scenario"]["seed"] == 3                # the run's own seed
    arrays = (d / "arrays.npz").read_bytes()
    (d / "arrays.npz").write_bytes(arrays[: len(arrays) // 2])   # a finished run whose arrays were cut
    assert read_run(d).status == "missing"
    (d / "arrays.npz").write_bytes(arrays)
    summary = (d / "summary.json").read_text()
    for status in ("interrupted", "running"):                  # an unfinished run without its cycle files
        (d / "summary.json").write_text(summary.replace('"status": "finished"', f'"status": "{status}"'))
        assert read_run(d).status == "missing"
    (d / "summary.json").write_text(summary[: len(summary) // 2])   # cut by a kill
    assert read_run(d).status == "missing"
    write_error(d, "Traceback ...\nSimulationError: non-finite torso pose\n")
    rec = read_run(d)
    assert rec.status == "failed" and rec.error == "SimulationError: non-finite torso pose"


def test_the_longest_runs_start_first(tmp_path):
    """The engine gets the cells ordered by their cost bound: more cycles and the 3-D backend
    first, cell order among equals."""
    seen = []

    class Recording:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            pass

        def describe(self):
            return "recording"

        def run(self, tasks):
            for t in tasks:
                seen.append(t["id"])
                yield {"id": t["id"], "host": "", "pid": 0, "status": "failed", "error": "not run",
                       "run_wall_s": 0.0, "cell_wall_s": 0.0}

    st = study_from_scenario(ROOT / "scenarios" / "paper_exp1.toml", seeds=(1, 2),
                             grid=[parse_grid("protocol.max_cycles=2,5")], backends=["planar", "dart"])
    cells = {c.id: c for c in st.cells()}
    sweep(st, tmp_path / "s", quiet=True, engine=Recording())
    assert sorted(seen) == sorted(cells)
    costs = [cells[i].cost for i in seen]
    assert costs == sorted(costs, reverse=True) and costs[0] > costs[-1]
    assert [cells[i].backend for i in seen[:4]] == ["dart"] * 4
    assert [i for i in seen if cells[i].cost == costs[0]] == [i for i in cells if cells[i].cost == costs[0]]


def test_tables_only_tabulates_the_finished_runs_and_runs_nothing(tmp_path, capsys):
    out = tmp_path / "s"
    assert sweep(study_from_scenario(ROOT / "scenarios/paper_exp1.toml", (1,), sets=TINY), out, jobs=1, quiet=True).ran == 1
    (out / "results.csv").unlink()
    bigger = ["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "1-2", "--out", str(out), "--quiet",
              *_sets(), "--tables-only"]
    assert cli.main(bigger) == 0
    assert [r["seed"] for r in _csv(out / "results.csv")] == ["1"]
    assert not (out / "runs" / "paper_exp1-planar-2").exists()
    assert "1 of 2 runs finished" in capsys.readouterr().out


def test_merge_brings_in_runs_made_elsewhere_and_never_replaces_a_finished_one(tmp_path, capsys):
    scen = str(ROOT / "scenarios/paper_exp1.toml")
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["sweep", scen, "--seeds", "1-2", "--out", str(a), "--quiet", "--jobs", "1", *_sets()]) == 0
    assert cli.main(["sweep", scen, "--seeds", "2", "--out", str(b), "--quiet", "--jobs", "1", *_sets()]) == 0
    before_a = {p.relative_to(a): p.read_bytes() for p in a.rglob("*") if p.is_file()}
    mine = b / "runs" / "paper_exp1-planar-2" / "summary.json"
    inode = mine.stat().st_ino
    half = b / "runs" / "paper_exp1-planar-1"               # a killed run of seed 1 here: replaced
    shutil.copytree(a / "runs" / "paper_exp1-planar-1", half)
    (half / "summary.json").write_text((half / "summary.json").read_text().replace('"finished"', '"running"'))
    capsys.readouterr()
    assert cli.main(["sweep", scen, "--seeds", "1-2", "--out", str(b), "--quiet", *_sets(),
                     "--merge", str(a), "--tables-only"]) == 0
    out = capsys.readouterr().out
    assert f"merged 1 finished run from {a}" in out and "2 of 2 runs finished" in out
    assert sorted(r["seed"] for r in _csv(b / "results.csv")) == ["1", "2"]
    assert read_events(half) == read_events(a / "runs" / "paper_exp1-planar-1")
    assert mine.stat().st_ino == inode                      # the finished run here was left alone
    assert (half / ".lock").read_text() == "" and not list((b / "runs").glob(".*"))     # released, no leftovers
    assert {p.relative_to(a): p.read_bytes() for p in a.rglob("*") if p.is_file()} == before_a    # SRC only read
    meta = json.loads((b / "study.json").read_text())
    assert [("--merge" in c, "--seeds 1-2" in c) for c in meta["commands"]] == [(False, False), (False, True), (True, True)]
    import socket

    assert [m["host"] for m in meta["machines"]] == [socket.gethostname()]      # one machine made them all
    with no_raster():                   # what the report says of the commands, not its figures
        assert cli.main(["report", str(b)]) == 0
    report = (b / "report.md").read_text()
    assert report.count("`mmb-lite sweep ") == 3 and f"The runs were made on {socket.gethostname()} (" in report
    # resuming after the merge runs nothing
    assert sweep(study_from_scenario(scen, (1, 2), sets=TINY), b, jobs=1, quiet=True).ran == 0


def test_merge_refuses_another_study_before_writing_anything(tmp_path, capsys):
    scen = str(ROOT / "scenarios/paper_exp1.toml")
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["sweep", scen, "--seeds", "1", "--out", str(a), "--quiet", "--name", "other", *_sets()]) == 0
    assert cli.main(["sweep", scen, "--seeds", "1", "--out", str(b), "--quiet", *_sets()]) == 0
    before = {p: p.read_bytes() for p in b.rglob("*") if p.is_file()}
    capsys.readouterr()
    (tmp_path / "list" / "runs").mkdir(parents=True)
    (tmp_path / "list" / "study.json").write_text("[]")
    (tmp_path / "garbled" / "runs").mkdir(parents=True)
    (tmp_path / "garbled" / "study.json").write_text("{")
    for src, expected in ((a, "holds the study 'other', not 'paper_exp1'"), (tmp_path / "nothing", "study directory"),
                          (b, "is --out itself"), (str(b) + "/", "is --out itself"),
                          (tmp_path / "list", "study.json: expected a JSON object"),
                          (tmp_path / "garbled", "study.json: does not parse as JSON")):
        for extra in ([], ["--dry-run"], ["--tables-only"]):
            assert cli.main(["sweep", scen, "--seeds", "1", "--out", str(b), "--quiet", *_sets(),
                             "--merge", str(src), *extra]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and f"--merge {src}" in err[0] and expected in err[0]
    assert {p: p.read_bytes() for p in b.rglob("*") if p.is_file()} == before


def test_merge_leaves_alone_what_it_must_not_replace_and_says_why(tmp_path, capsys):
    """Held by a live writer, holding other files: each cell is left as it was, with one
    warning line; a finished run with another scenario is kept, a damaged source run not copied."""
    from mmb_lite.files import Folder

    scen = str(ROOT / "scenarios/paper_exp1.toml")
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["sweep", scen, "--seeds", "1-4", "--out", str(a), "--quiet", "--jobs", "1", *_sets()]) == 0
    assert cli.main(["sweep", scen, "--seeds", "3", "--out", str(b), "--quiet", *_sets("learner.beta=0.4")]) == 0
    runs = b / "runs"
    (runs / "paper_exp1-planar-1").mkdir()
    held_dir = Folder.open(runs / "paper_exp1-planar-1")
    held = held_dir.lock({"run_id": "a-live-writer"})                  # another writer's flock
    (runs / "paper_exp1-planar-2").mkdir()
    (runs / "paper_exp1-planar-2" / "notes.txt").write_text("mine")
    other = (runs / "paper_exp1-planar-3" / "events.jsonl").read_bytes()  # finished with beta = 0.4
    (a / "runs" / "paper_exp1-planar-4" / "arrays.npz").write_bytes(b"PK\x03\x04 truncated")
    capsys.readouterr()
    try:
        assert cli.main(["sweep", scen, "--seeds", "1-4", "--out", str(b), "--quiet", *_sets(),
                         "--merge", str(a), "--merge", str(a) + "/", "--tables-only"]) == 0
    finally:
        held.release()
        held_dir.close()
    cap = capsys.readouterr()
    warnings = sorted(line for line in cap.err.splitlines() if line.startswith("warning:"))
    assert len(warnings) == 2, cap.err           # a damaged source run is not a finished one: not tried
    assert "paper_exp1-planar-1 not merged: " in warnings[0] and "in use: process" in warnings[0]
    assert "paper_exp1-planar-2 not merged" in warnings[1] and "notes.txt" in warnings[1]
    assert f"merged 0 finished runs from {a}" in cap.out and cap.out.count("merged ") == 1   # a given twice: once
    assert (runs / "paper_exp1-planar-2" / "notes.txt").read_text() == "mine"
    assert (runs / "paper_exp1-planar-3" / "events.jsonl").read_bytes() == other
    assert not (runs / "paper_exp1-planar-1" / "summary.json").exists()
    assert not (runs / "paper_exp1-planar-4").exists()
    commands = json.loads((b / "study.json").read_text())["commands"]
    assert len(commands) == 1 and "--merge" not in commands[0]      # a merge of nothing made no run here
    # --dry-run says what a merge would copy (here: the cell held a moment ago), and copies nothing
    assert cli.main(["sweep", scen, "--seeds", "1-4", "--out", str(b), *_sets(), "--merge", str(a), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("would be merged from") == 1 and "paper_exp1-planar-1: " in out.split("would be merged")[0]
    assert "4 runs of the study paper_exp1, 1 of them to be merged; nothing run" in out
    assert not (runs / "paper_exp1-planar-1" / "summary.json").exists()
