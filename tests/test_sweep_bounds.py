"""A sweep's costs are bounded before any work, and every cell is a distinct run.

* seeds are ranges, counted without being expanded; a study's runs are counted (seeds x
  backends x grid product, summed over parts) before a cell is made, and more than
  ``--max-runs`` (default 100 000) is exit 2 before a cell is made, with or without
  ``--dry-run`` (checked by what the refusal allocates: no list of seeds or runs);
* ``--jobs`` is capped at the number of runs; ``--jobs 0`` is exit 2;
* two cells that are the same run, a grid over or a ``--set`` of ``scenario.seed`` /
  ``scenario.backend``, a repeated ``--grid`` key: exit 2 naming them;
* one function checks every seed: ``run --seed``, ``scenario.seed``, ``--seeds``, study files.

Nothing here runs a simulation: ``--dry-run``, the count check or a stand-in engine.
"""

import contextlib
import importlib
import os
import tracemalloc

import pytest

from mmb_lite import cli, scenario
from mmb_lite.study import load_study, parse_grid, parse_seeds, study_from_scenario, sweep
from mmb_lite.study.spec import Seeds

from helpers import ROOT

sweep_module = importlib.import_module("mmb_lite.study.sweep")     # not the function
EXP1 = str(ROOT / "scenarios/paper_exp1.toml")
BIG_GRID = ["--grid", "protocol.epochs=" + ",".join(str(i) for i in range(1, 1001)),
            "--grid", "protocol.max_cycles=" + ",".join(str(i) for i in range(1, 1001))]


def _listing(d):
    return sorted((str(p.relative_to(d)), p.stat().st_size) for p in d.rglob("*")) if d.exists() else None


def _refused(capsys, args) -> str:
    """Run ``mmb-lite ARGS``; assert exit 2 with exactly one ``error:`` line; that line."""
    capsys.readouterr()
    rc = cli.main(args)
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert rc == 2, captured
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert captured.out == ""
    return lines[0]


@contextlib.contextmanager
def at_most(megabytes: float):
    """The block allocates at most ``megabytes`` at its peak (Python's tracemalloc): a list
    of a million seeds or cells would not fit."""
    tracemalloc.start()
    try:
        yield
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak <= megabytes * 2**20, f"allocated {peak / 2**20:.1f} MB"


def _study_file(tmp_path, body: str):
    path = tmp_path / "s.toml"
    path.write_text(f'[study]\nname = "s"\nscenario = "{EXP1}"\n' + body)
    return path


# --------------------------------------------------------------------------- 1. counted, not enumerated

def test_seeds_are_merged_ranges_counted_without_expansion():
    with at_most(0.1):                                  # no billion-element list
        s = parse_seeds("30-1000000000,1-20,25,21-22,4")
    assert isinstance(s, Seeds) and str(s) == "1-22,25,30-1000000000"
    assert s.ranges == ((1, 22), (25, 25), (30, 1000000000))
    assert len(s) == s.size == 22 + 1 + 999999971
    assert 25 in s and 1000000000 in s and 24 not in s and 0 not in s and "1" not in s
    assert (s[0], s[21], s[22], s[23], s[-1]) == (1, 22, 25, 30, 1000000000)
    assert s == parse_seeds("1-22,25,30-1000000000") and s != parse_seeds("1-22,30-1000000000")
    # what every caller of the old tuples does still works
    assert parse_seeds("1-3,7") == (1, 2, 3, 7) and (1, 4) == parse_seeds("4,1,4") and parse_seeds([2, 1]) == [1, 2]
    assert list(parse_seeds("5,3-4")) == [3, 4, 5] and parse_seeds(7) == (7,)
    huge = parse_seeds("0-9223372036854775807")          # every seed there is, still two integers
    assert huge.size == 2**63 and str(huge) == "0-9223372036854775807"


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """One small dry run first: what the refusals below allocate is the check's, not the imports'."""
    assert cli.main(["sweep", EXP1, "--out", str(tmp_path_factory.mktemp("warm") / "o"), "--dry-run"]) == 0


@pytest.mark.parametrize("dry", [True, False], ids=["dry-run", "sweep"])
@pytest.mark.parametrize("what", ["seeds", "grid"])
def test_too_many_runs_is_refused_before_a_cell_is_made(tmp_path, capsys, warm, what, dry):
    out = tmp_path / "out"
    extra = ["--seeds", "1-1000000000"] if what == "seeds" else BIG_GRID
    n = "1000000000" if what == "seeds" else "1000000"
    with at_most(64):                                   # some 17 MB: the parser, the scenario, the count
        line = _refused(capsys, ["sweep", EXP1, *extra, "--out", str(out), *(["--dry-run"] if dry else [])])
    assert f"{n} runs" in line and "--max-runs" in line and "100000" in line
    assert not out.exists()


def test_a_study_file_is_counted_over_its_parts_and_backends(tmp_path, capsys, warm):
    path = _study_file(tmp_path, 'seeds = { planar = "1-60000", dart = "1-40001" }\nbackends = ["planar", "dart"]\n'
                                 '[study.parts.a]\n[study.parts.b]\nsets = ["protocol.epochs=2"]\n'
                                 'grid = { "learner.beta" = [0.3, 0.5] }\n')
    study = load_study(path)
    assert study.count() == 100001 + 2 * 100001
    out = tmp_path / "out"
    with at_most(64):
        line = _refused(capsys, ["sweep", str(path), "--out", str(out)])
    assert "300003 runs" in line and "a: 100001" in line and "b: 200002" in line and "--max-runs" in line
    assert not out.exists()
    # the count is the number of cells the study makes
    repro = load_study(ROOT / "studies/reproduction.toml")
    small = repro.with_options(seeds=(1, 2), sets=["protocol.max_cycles=2"])
    assert small.count() == len(small.cells()) == 10
    assert repro.with_options(seeds=parse_seeds("1-1000000")).count() == 5 * 10**6


def test_max_runs_raises_or_lowers_the_limit(tmp_path, capsys):
    out = tmp_path / "out"
    line = _refused(capsys, ["sweep", EXP1, "--seeds", "1-3", "--grid", "protocol.epochs=2,3", "--max-runs", "5",
                             "--out", str(out), "--dry-run"])
    assert "6 runs" in line and "limit of 5" in line and "--max-runs" in line
    assert cli.main(["sweep", EXP1, "--seeds", "1-3", "--grid", "protocol.epochs=2,3", "--max-runs", "6",
                     "--out", str(out), "--dry-run"]) == 0
    assert "6 runs of the study" in capsys.readouterr().out
    for bad in ("0", "-1"):
        assert "--max-runs" in _refused(capsys, ["sweep", EXP1, "--max-runs", bad, "--out", str(out), "--dry-run"])
    with pytest.raises(scenario.ScenarioError, match="--max-runs"):
        sweep(study_from_scenario(EXP1, (1, 2, 3)), out, max_runs=2)
    assert not out.exists()


def test_the_count_comes_before_any_cell_is_made(tmp_path, capsys, monkeypatch):
    def no_cells(self, reg=None):
        raise AssertionError("Study.cells() called before the count was checked")
    monkeypatch.setattr("mmb_lite.study.spec.Study.cells", no_cells)
    for dry in ([], ["--dry-run"]):
        _refused(capsys, ["sweep", EXP1, "--seeds", "1-100001", "--out", str(tmp_path / "o"), *dry])
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- 2. --jobs capped

class _Engine:
    """A stand-in for LocalPool / DaskCluster: records its jobs, runs nothing."""

    made: list = []

    def __init__(self, *args, **kw):
        self.args = args
        _Engine.made.append(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def describe(self):
        return "stand-in"

    def run(self, tasks):
        list(tasks)
        return iter(())


@pytest.mark.parametrize("jobs, scheduler, run, want", [
    (100, None, True, 2), (None, None, True, min(2, os.cpu_count() or 1)), (1, None, True, 1),
    (100, "local", True, 2), (100, None, False, 1)])
def test_jobs_are_capped_at_the_number_of_runs(tmp_path, monkeypatch, jobs, scheduler, run, want):
    monkeypatch.setattr(sweep_module, "LocalPool", _Engine)
    monkeypatch.setattr(sweep_module, "DaskCluster", _Engine)
    _Engine.made = []
    study = study_from_scenario(EXP1, (1, 2), sets=["protocol.max_cycles=2"])
    sweep(study, tmp_path / "out", jobs=jobs, scheduler=scheduler, quiet=True, run=run)
    (engine,) = _Engine.made
    assert engine.args[-1] == want
    if scheduler:
        assert engine.args[0] == "local"


def test_jobs_zero_or_negative_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    for bad in ("0", "-2"):
        for dry in ([], ["--dry-run"]):
            assert "--jobs" in _refused(capsys, ["sweep", EXP1, "--jobs", bad, "--out", str(out), *dry])
    with pytest.raises(scenario.ScenarioError, match="--jobs"):
        sweep(study_from_scenario(EXP1, (1,)), out, jobs=0)
    assert not out.exists()


# --------------------------------------------------------------------------- 3. every cell a distinct run

def test_two_cells_that_are_one_run_are_refused_naming_both(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    before = _listing(out)
    # 2 and 2.0 are one value of an integer key: one run under two ids
    line = _refused(capsys, ["sweep", EXP1, "--grid", "protocol.epochs=2,2.0", "--out", str(out)])
    assert "paper_exp1-planar-1-protocol.epochs=2 " in line and "paper_exp1-planar-1-protocol.epochs=2.0" in line
    assert "same run" in line
    # the same value twice, however spelled, is refused as it is read
    line = _refused(capsys, ["sweep", EXP1, "--grid", "learner.beta=0.5,5e-1", "--out", str(out), "--dry-run"])
    assert "learner.beta" in line and "twice" in line
    # two parts with the same scenario and sets
    path = _study_file(tmp_path, 'seeds = "1-2"\n[study.parts.a]\nsets = ["protocol.epochs=2"]\n'
                                 '[study.parts.b]\nsets = ["protocol.epochs=2"]\n')
    line = _refused(capsys, ["sweep", str(path), "--out", str(out)])
    assert "a-planar-1" in line and "b-planar-1" in line and "same run" in line
    # a part's --set equal to another part's grid value
    path = _study_file(tmp_path, 'seeds = "1"\n[study.parts.a]\nsets = ["protocol.epochs=3"]\n'
                                 '[study.parts.b]\ngrid = { "protocol.epochs" = [2, 3] }\n')
    line = _refused(capsys, ["sweep", str(path), "--out", str(out), "--dry-run"])
    assert "a-planar-1 " in line and "b-planar-1-protocol.epochs=3" in line
    # one grid key shadowing another
    line = _refused(capsys, ["sweep", EXP1, "--grid", "protocol.epochs=2,3", "--grid", "protocol={epochs=4}",
                             "--out", str(out), "--dry-run"])
    assert "paper_exp1-planar-1-protocol.epochs=2-protocol=" in line and "protocol.epochs=3-protocol=" in line
    # a backend named twice
    assert "twice" in _refused(capsys, ["sweep", EXP1, "--backend", "planar,planar", "--out", str(out), "--dry-run"])
    assert _listing(out) == before
    # distinct cells are fine
    assert cli.main(["sweep", EXP1, "--grid", "protocol.epochs=2,3", "--out", str(out), "--dry-run"]) == 0


@pytest.mark.parametrize("args, pointer", [
    (["--grid", "scenario.seed=1,2"], "--seeds"),
    (["--grid", "scenario.backend=planar,dart"], "--backend"),
    (["--set", "scenario.seed=3"], "--seeds"),
    (["--set", "scenario.backend=dart"], "--backend"),
    (["--set", 'scenario={name="x", seed=3}'], "--seeds"),
    (["--grid", 'scenario={name="x", backend="dart"},{name="y"}'], "--backend"),
])
def test_the_seed_and_backend_are_not_grid_or_set_keys_of_a_sweep(tmp_path, capsys, args, pointer):
    out = tmp_path / "out"
    for target in (EXP1, str(_study_file(tmp_path, 'seeds = "1-2"\n'))):
        line = _refused(capsys, ["sweep", target, *args, "--out", str(out), "--dry-run"])
        assert "scenario" in line and pointer in line
    assert not out.exists()


@pytest.mark.parametrize("body, where", [
    ('sets = ["scenario.seed=4"]\n', "study.sets"),
    ('grid = { "scenario.seed" = [1, 2] }\n', "study.grid.scenario.seed"),
    ('[study.parts.p]\nsets = ["scenario.backend=dart"]\n', "study.parts.p.sets"),
])
def test_a_study_file_may_not_set_the_seed_or_backend(tmp_path, capsys, body, where):
    line = _refused(capsys, ["sweep", str(_study_file(tmp_path, body)), "--out", str(tmp_path / "o"), "--dry-run"])
    assert where in line and ("--seeds" in line or "--backend" in line)
    # outside a sweep, scenario.seed stays an ordinary key
    assert cli.main(["validate", EXP1, "--set", "scenario.seed=4"]) == 0
    assert 'seed = 4' in capsys.readouterr().out


def test_a_repeated_grid_key_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    line = _refused(capsys, ["sweep", EXP1, "--grid", "protocol.epochs=2", "--grid", "protocol.epochs=3",
                             "--out", str(out), "--dry-run"])
    assert "protocol.epochs" in line and "twice" in line
    path = _study_file(tmp_path, 'grid = { "protocol.epochs" = [2, 3] }\n')
    _refused(capsys, ["sweep", str(path), "--grid", "protocol.epochs=4", "--grid", "protocol.epochs=5",
                      "--out", str(out), "--dry-run"])
    # one --grid replacing a study file's key stays allowed
    assert cli.main(["sweep", str(path), "--grid", "protocol.epochs=4,5", "--out", str(out), "--dry-run"]) == 0
    listed = capsys.readouterr().out
    assert "protocol.epochs=4" in listed and "protocol.epochs=5" in listed and "protocol.epochs=2" not in listed
    assert not out.exists()


# --------------------------------------------------------------------------- 4. one seed check

def test_every_seed_is_checked_by_one_function(tmp_path, capsys, monkeypatch):
    calls = []
    real = scenario.check_seed

    def spy(seed, source, key=""):
        calls.append(source)
        return real(seed, source, key)
    monkeypatch.setattr(scenario, "check_seed", spy)
    big, top = str(2**63), str(2**63 - 1)
    msg = "expected an integer in 0 .. 2^63-1"
    out = tmp_path / "out"
    assert msg in _refused(capsys, ["run", EXP1, "--seed", big, "--out", str(out)]) and "--seed" in calls
    assert msg in _refused(capsys, ["sweep", EXP1, "--seeds", f"1-{big}", "--out", str(out)]) and "--seeds" in calls
    path = _study_file(tmp_path, f'seeds = "{big}"\n')
    assert msg in _refused(capsys, ["sweep", str(path), "--out", str(out), "--dry-run"]) and str(path) in calls
    n = len(calls)
    assert msg in _refused(capsys, ["validate", EXP1, "--set", f"scenario.seed={big}"])
    assert len(calls) > n                                  # scenario.seed: check_limits calls it
    assert msg in _refused(capsys, ["sweep", EXP1, "--seeds", "1-" + "9" * 5000, "--out", str(out)])
    assert not out.exists()
    # the largest seed is one a sweep and a run both accept
    assert cli.main(["sweep", EXP1, "--seeds", top, "--out", str(out), "--dry-run"]) == 0
    assert f"--seed {top}" in capsys.readouterr().out
    with pytest.raises(scenario.ScenarioError, match=r"0 \.\. 2\^63-1"):
        Seeds([2**63])
    with pytest.raises(scenario.ScenarioError, match=r"0 \.\. 2\^63-1"):
        study_from_scenario(EXP1, (-1,))
    assert parse_grid("protocol.epochs=2,3")[1] == (2, 3)
