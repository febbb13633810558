"""mmb-lite evaluate (mmb_lite.evaluation): a behaviour from a grid of starts around the target."""

import json
import math
import os
import shutil

import numpy as np
import pytest

from helpers import SCENARIOS, no_raster
from mmb_lite import cli, evaluate, load, read_run
from mmb_lite.control.motor_map import MotorMap
from mmb_lite.errors import ScenarioError
from mmb_lite.evaluation import COLUMNS, Grid, from_run, rows_from_csv
from mmb_lite.experiment import Experiment
from mmb_lite.runlog import cycle_arrays

EXP1 = SCENARIOS / "paper_exp1.toml"
SMALL = Grid((2.0,), (0.0, 180.0), (0.0,))
SHORT = ["protocol.t_max_s=8"]


def test_the_grid_puts_every_start_around_the_target():
    starts = Grid((1.5, 3.0), (0.0, 90.0, 225.0), (0.0, 180.0)).starts((2.5, 0.0))
    assert len(starts) == 12 and [s["start"] for s in starts] == list(range(12))
    for s in starts:
        d = math.hypot(s["x_m"] - 2.5, s["y_m"])
        assert d == pytest.approx(s["distance_m"], abs=1e-9)
        assert math.degrees(math.atan2(s["y_m"], s["x_m"] - 2.5)) % 360 == pytest.approx(s["bearing_deg"], abs=1e-9)
        to_target = math.atan2(-s["y_m"], 2.5 - s["x_m"])
        off = math.degrees(math.atan2(math.sin(s["heading"] - to_target), math.cos(s["heading"] - to_target)))
        assert off % 360 == pytest.approx(s["heading_offset_deg"], abs=1e-9)     # 0 faces the target
    # offset +90: turned left of the target, so the target is on the robot's right
    s90 = next(s for s in Grid((2.0,), (0.0,), (90.0,)).starts((0.0, 0.0)))
    rel = math.atan2(-s90["y_m"], -s90["x_m"]) - s90["heading"]
    assert math.degrees(math.atan2(math.sin(rel), math.cos(rel))) == pytest.approx(-90.0)
    from mmb_lite.viz.evaluation import _offset_title
    assert [_offset_title(o) for o in (0.0, 90.0, 180.0, 270.0)] == [
        "facing the target", "turned 90° left of the target", "facing away (180°)", "turned 90° right of the target"]
    # the paper's start (0, 0) facing +x with the target at (2.5, 0): d 2.5, bearing 180, offset 0
    s = Grid((2.5,), (180.0,), (0.0,)).starts((2.5, 0.0))[0]
    assert (s["x_m"], s["y_m"]) == (0.0, 0.0) and s["heading"] == 0.0


def test_an_evaluation_writes_a_row_per_start(tmp_path):
    with no_raster():                       # the figure is test_evaluate_a_trained_map's and the next tests'
        ev = evaluate(EXP1, behavior="oracle", grid=Grid((1.5, 2.0), (0.0, 90.0, 180.0), (0.0, 180.0)), seed=3,
                      overrides=["protocol.t_max_s=12"], out=tmp_path / "ev")
    assert ev.n == 12 and ev.successes == 12
    rows = rows_from_csv((tmp_path / "ev" / "evaluation.csv").read_text())
    assert [list(r) for r in rows] == [list(COLUMNS)] * 12
    assert [r["start"] for r in rows] == list(range(12))
    for r, mine in zip(rows, ev.rows):
        assert r["success"] == mine["success"] and r["time_to_target_s"] == mine["time_to_target_s"]
        assert 0 < r["time_to_target_s"] <= 12.0 and r["min_distance_m"] <= 1.0 + 1e-9
        assert r["time_to_target_s"] == pytest.approx(r["eval_time_s"])      # the run stops at the target
    summary = json.loads((tmp_path / "ev" / "evaluation.json").read_text())
    assert summary["starts"] == 12 and summary["successes"] == 12 and summary["behavior"] == "oracle"
    times = sorted(r["time_to_target_s"] for r in rows)
    assert summary["median_time_to_target_s"] == times[5]     # Kaplan-Meier with nothing censored: the 6th of 12
    assert summary["by_distance"] == {"1.5": {"n": 6, "successes": 6}, "2": {"n": 6, "successes": 6}}
    assert "12/12" in ev.table() and "0 of 12 censored" in ev.table()


def test_a_failed_start_is_censored_at_t_max():
    ev = evaluate(EXP1, behavior="fixed_heading", grid=SMALL, seed=0, overrides=SHORT)   # heads +x
    east, west = ev.rows                   # bearing 0: the start is east of the target, heading away
    assert not east["success"] and east["time_to_target_s"] is None and east["eval_time_s"] == pytest.approx(8.0, abs=0.1)
    assert west["success"] and west["time_to_target_s"] < 8.0
    km = ev.time_to_target()
    assert km.censored == (8.0,) and ev.summary()["success_rate"] == 0.5


def test_same_seed_same_rows_and_every_engine_agrees(tmp_path):
    grid = Grid((2.5,), (90.0, 270.0), (0.0, 90.0))
    sets = ["protocol.t_max_s=6", 'behavior.inputs=["I1"]']
    a = evaluate(EXP1, behavior="klinotaxis", grid=grid, seed=11, overrides=sets)
    b = evaluate(EXP1, behavior="klinotaxis", grid=grid, seed=11, overrides=sets, jobs=2)
    assert a.csv() == b.csv()              # two processes, the starts in chunks: the same rows
    c = evaluate(EXP1, behavior="klinotaxis", grid=grid, seed=12, overrides=sets)
    assert a.csv() != c.csv()


SHORT_RUN = pytest.mark.xdist_group("evaluate-short-run")     # one test process makes the short run once


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A run of 2 cycles of 4 epochs (seed 1) and its Experiment: (the experiment, its folder).
    Read only; a test that edits it works on a copy."""
    out = tmp_path_factory.mktemp("short") / "run"
    exp = Experiment(load(EXP1, overrides=["protocol.epochs=4", "protocol.max_cycles=2"]), seed=1)
    exp.run(out=str(out))
    return exp, out


@SHORT_RUN
def test_a_run_keeps_what_rebuilds_its_maps_exactly(short_run):
    exp, path = short_run
    run = read_run(path)
    for c, mine in zip(run.cycles, exp.results):
        for k in ("input_weights", "output_weights", "amplitudes"):
            assert np.array_equal(getattr(c, k), getattr(mine, k))
    last = run.cycles[-1]
    rebuilt = MotorMap(2, np.random.default_rng(0), **run.scenario().behavior.params)
    rebuilt.set_weights(last.input_weights, last.output_weights, last.amplitudes)
    xs = np.random.default_rng(5).uniform(0, 1, (300, 2))
    xs[:20] = exp.behavior.input_weights[0]                   # inputs at the learning example's
    # every greedy decision is the trained map's; a tie the amplitudes do not break (untrained
    # neurons) is drawn from the map's generator, here put in the same state
    rebuilt.rng.bit_generator.state = exp.behavior.rng.bit_generator.state
    for x in xs:
        assert rebuilt.act(x, explore=False) == exp.behavior.act(x, explore=False)
    untrained = np.flatnonzero(last.amplitudes == 1.0)
    assert len(untrained) > 1        # such ties exist: the untrained neurons share the first input and amplitude 1
    subject = from_run(path, cycle=1)
    assert subject.k == run.cycles[0].k and np.array_equal(subject.weights["amplitudes"], run.cycles[0].amplitudes)


@SHORT_RUN
def test_evaluate_a_trained_map(short_run, tmp_path, capsys):
    out = tmp_path / "ev"
    code = cli.main(["evaluate", str(short_run[1]), "--cycle", "2", "--distances", "2.5", "--bearings", "180,",
                     "--headings", "0,180", "--set", "protocol.t_max_s=6", "--out", str(out), "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "cycle 2 (k = " in printed and "2 starts" in printed
    rows = rows_from_csv((out / "evaluation.csv").read_text())
    assert len(rows) == 2 and rows[0]["behavior"].startswith("motor_map of ")
    assert sorted(os.listdir(out)) == [".mmb-lite-written", "evaluation.csv", "evaluation.json", "evaluation.png"]


@SHORT_RUN
def test_a_run_without_amplitudes_is_refused(short_run, tmp_path):
    shutil.copytree(short_run[1], tmp_path / "run")
    npz = tmp_path / "run" / "arrays.npz"
    arrays = dict(np.load(npz))
    del arrays["amplitudes"]
    np.savez(npz, **arrays)
    with pytest.raises(ScenarioError, match="cycle 1 stored no exploration amplitudes"):
        from_run(tmp_path / "run", 1)


def test_the_figure_shows_each_start(tmp_path):
    ev = evaluate(EXP1, behavior="fixed_heading", grid=Grid((2.0,), (0.0, 90.0, 180.0, 270.0), (0.0, 180.0)),
                  seed=0, overrides=SHORT)
    assert 0 < ev.successes < ev.n            # both kinds of mark are drawn
    fig = ev.figure()
    axes = [a for a in fig.axes if a.get_visible() and a.get_label() != "<colorbar>"][:2]
    for ax, o in zip(axes, (0.0, 180.0)):
        rows = [r for r in ev.rows if r["heading_offset_deg"] == o]
        dots, crosses = [], []
        for coll in ax.collections:
            (dots if len(coll.get_array() if coll.get_array() is not None else []) else crosses).append(coll)
        reached = [r for r in rows if r["success"]]
        shown = np.concatenate([c.get_offsets() for c in dots]) if dots else np.zeros((0, 2))
        missed = np.concatenate([c.get_offsets() for c in crosses]) if crosses else np.zeros((0, 2))
        assert sorted(map(tuple, np.round(shown, 9))) == sorted((round(r["x_m"], 9), round(r["y_m"], 9)) for r in reached)
        assert len(missed) == len(rows) - len(reached)
        if dots:                             # the colour is the time to the target
            assert sorted(np.concatenate([c.get_array() for c in dots])) == sorted(r["time_to_target_s"] for r in reached)
        assert f"{len(reached)}/{len(rows)} reached" in ax.get_title()


@pytest.mark.parametrize("args, why", [
    (["--distances", "0.5"], "--distances: expected distances in (1, 10000] m"),
    (["--distances", "2,2"], "--distances: a value is listed twice"),
    (["--bearings", "north"], "--bearings: expected an integer count or numbers with commas"),
    (["--bearings", "0"], "--bearings: expected a count of 1..1000 angles"),
    (["--headings", "400,"], "--headings: expected angles in [-360, 360] deg"),
    (["--behavior", "nope"], "unknown behaviors plugin 'nope'"),
    (["--backend", "nope"], "--backend: unknown backends plugin 'nope'"),
    (["--cycle", "2"], "--cycle: is the cycle of a run directory's trained Motor Map"),
    (["--jobs", "0"], "--jobs: expected a positive integer"),
    (["--tls-cert", "x.pem"], "--tls-cert: TLS credentials are for a running Dask scheduler"),
    (["--seed", "-1"], "--seed: expected an integer in 0 .. 2^63-1"),
])
def test_bad_arguments_are_one_line_exit_2(tmp_path, capsys, args, why):
    out = tmp_path / "ev"
    code = cli.main(["evaluate", str(EXP1), "--behavior", "oracle", "--out", str(out), "--quiet", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and why in err[0], err
    assert not out.exists()


@SHORT_RUN
def test_bad_run_arguments(short_run, tmp_path, capsys):
    for args, why in ((["--cycle", "5"], "--cycle: expected a cycle of the run, 1..2, got 5"),
                      (["--behavior", "oracle"], "--behavior: a run directory's behaviour is its trained Motor Map"),
                      (["--set", "behavior.neurons=5"], "behavior: the scenario's behaviour is no longer the run's")):
        code = cli.main(["evaluate", str(short_run[1]), "--out", str(tmp_path / "ev"), "--quiet", *args])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and why in err[0], err


def test_nothing_it_did_not_write_is_replaced(tmp_path, capsys):
    out = tmp_path / "ev"
    out.mkdir()
    (out / "evaluation.csv").write_text("mine\n")
    code = cli.main(["evaluate", str(EXP1), "--behavior", "oracle", "--distances", "2", "--bearings", "1",
                     "--headings", "1", "--out", str(out), "--quiet"])
    assert code == 2 and "evaluation.csv: exists and is not an evaluation table mmb-lite wrote" in capsys.readouterr().err
    assert (out / "evaluation.csv").read_text() == "mine\n" and sorted(os.listdir(out)) == ["evaluation.csv"]
    (out / "evaluation.csv").unlink()
    os.symlink(tmp_path / "elsewhere.png", out / "evaluation.png")
    code = cli.main(["evaluate", str(EXP1), "--behavior", "oracle", "--distances", "2", "--bearings", "1",
                     "--headings", "1", "--out", str(out), "--quiet"])
    assert code == 2 and not (tmp_path / "elsewhere.png").exists()
    os.unlink(out / "evaluation.png")
    # what it wrote, it may write again
    args = ["evaluate", str(EXP1), "--behavior", "oracle", "--distances", "2", "--bearings", "1", "--headings", "1",
            "--out", str(out), "--quiet", "--set", "protocol.t_max_s=6"]
    with no_raster():                       # the figure is drawn for real in test_evaluate_a_trained_map
        assert cli.main(args) == 0 and cli.main(args) == 0


def test_evaluate_from_python_is_mmb_lite_evaluate():
    import mmb_lite
    from mmb_lite import evaluation

    assert mmb_lite.evaluate is evaluation.evaluate


def test_on_the_3d_robot():
    pytest.importorskip("dartpy")
    ev = evaluate(EXP1, behavior="oracle", grid=Grid((1.6,), (90.0,), (0.0,)), backend="dart", seed=0,
                  overrides=["protocol.t_max_s=6"])
    assert ev.backend == "dart" and ev.rows[0]["backend"] == "dart" and ev.successes == 1


def test_cycle_arrays_keep_the_amplitudes():
    exp = Experiment(load(EXP1, overrides=["protocol.epochs=2"]), seed=2)
    c = exp.run_cycle(1)
    assert np.array_equal(cycle_arrays(c)["amplitudes"], exp.behavior.amplitudes)


@pytest.mark.slow            # a cluster of its own: ~12 CPU-s; the default suite's Dask test is test_dask_security's
def test_a_dask_cluster_gives_the_same_rows():
    """--scheduler local: a TLS Dask cluster of 2 workers on loopback, the starts in chunks: the rows of one process."""
    pytest.importorskip("distributed")
    grid, sets = Grid((2.5,), (90.0, 270.0), (0.0,)), ["protocol.t_max_s=5", 'behavior.inputs=["I1"]']
    here = evaluate(EXP1, behavior="random_heading", grid=grid, seed=2, overrides=sets)
    there = evaluate(EXP1, behavior="random_heading", grid=grid, seed=2, overrides=sets, scheduler="local", jobs=2)
    assert here.csv() == there.csv()


def test_a_dead_detector_in_the_evaluated_world():
    """--set reaches the world: klinotaxis on a dead I1 (reads 0, never falls) never tumbles, walks straight."""
    ev = evaluate(EXP1, behavior="klinotaxis", grid=Grid((2.5,), (180.0,), (0.0, 180.0)), seed=0,
                  overrides=['behavior.inputs=["I1"]', 'sensors=[{chemical="I1", faults=[{kind="dead"}]}]',
                             "protocol.t_max_s=10"])
    facing, away = ev.rows
    assert facing["success"] and not away["success"]
    assert away["final_distance_m"] > 2.5 + 1.0          # it walked straight away


def test_the_default_grid():
    assert Grid().n == 96 and Grid().check(1.0) == Grid()
