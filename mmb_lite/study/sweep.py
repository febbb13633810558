"""The sweep driver: validate every cell, skip the finished ones, run the rest, write the tables.

``DIR/`` after a sweep::

    study.json     the study as run: parts, claims, every cell and its `mmb-lite run` command
    runs/<cell>/   one ordinary run directory per cell (written by the workers)
    results.csv    a row per run        (rewritten after every run that ends)
    cycles.csv     a row per cycle      (written when the sweep ends or is interrupted)

Resuming is running the same command again: a cell whose directory says *finished* with
the same resolved scenario (the scenario with the cell's overrides, seed and backend) is
skipped; every other cell — never started, killed half-way, failed, or run with another
scenario — is run afresh. A failed run (an exception, non-finite physics, a dead worker)
is recorded with status ``failed`` and its error, and the others go on.

The study directory and its ``study.json`` are :mod:`.study_dir`; merging runs made
elsewhere (``--merge``) is :mod:`.merging`; the facts of the machine recorded with the
runs are :mod:`.machine`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..errors import ScenarioError
from ..runlog import check_replaceable
from . import tables
from .cells import Cell
from .engines import DaskCluster, LocalPool
from .machine import machine
from .merging import merge_runs, merge_sources
from .rundirs import CellRun, read_error, read_run, write_error
from .spec import Study
from .study_dir import (check_study_dir, machine_key, owned_study_dir, read_study_json, recorded_commands,
                        recorded_machines, study_path, write_study_json)


@dataclass
class SweepOutcome:
    """What a sweep did (the tables hold what it found)."""

    out: Path
    cells: int
    skipped: int                    # already finished with the same resolved scenario (merged ones not counted)
    ran: int
    merged: dict[str, int] = field(default_factory=dict)     # SRC -> runs copied in from it
    failed: list[str] = field(default_factory=list)
    wall_s: float = 0.0             # the whole sweep, validation to tables
    run_wall_s: float = 0.0         # the sum of Experiment.run's wall times of the runs made now
    engine: str = ""

    @property
    def results(self) -> Path:
        return self.out / "results.csv"

    @property
    def cycles(self) -> Path:
        return self.out / "cycles.csv"


#: the most runs a sweep makes unless told otherwise (``--max-runs``): a study is counted
#: before any cell is made, so a mistyped ``--seeds 1-1000000000`` is refused at once
MAX_RUNS = 100_000


def check_runs(study: Study, max_runs: int = MAX_RUNS) -> int:
    """The number of runs of ``study`` (:meth:`Study.count`: counted, nothing enumerated
    or read); :class:`ScenarioError` if it is more than ``max_runs``."""
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise ScenarioError("--max-runs", "", f"expected a positive number of runs, got {max_runs!r}")
    n = study.count()
    if n > max_runs:
        def text(k: int) -> str:        # str() of an int of thousands of digits raises
            return str(k) if k.bit_length() <= 200 else f"more than 10^{int(k.bit_length() * 0.30103)}"
        parts = "" if len(study.parts) == 1 else " (" + ", ".join(f"{p.name}: {text(p.count())}"
                                                                  for p in study.parts) + ")"
        raise ScenarioError(f"study {study.name}", "", f"{text(n)} runs (seeds x backends x grid values){parts}, "
                            f"more than the limit of {max_runs}: sweep fewer seeds or grid values, "
                            "or raise the limit with --max-runs N")
    return n


def sweep(study: Study, out: str | Path, jobs: int | None = None, scheduler: str | None = None,
          quiet: bool = False, argv: Sequence[str] | None = None, engine: Any = None, run: bool = True,
          merge: Sequence[str | Path] = (), tls: tuple[str, str, str | None] | None = None,
          max_runs: int | None = None) -> SweepOutcome:
    """Run every cell of ``study`` into ``out`` (see the module docstring); returns what it did.
    With ``run=False`` (``--tables-only``) nothing runs: study.json and the tables are
    rewritten from the runs that have finished. ``merge`` lists study directories whose
    finished runs of these cells are copied in first (``--merge``). ``tls`` is the
    (CA, cert, key) files for a ``tls://`` scheduler (``--tls-ca-file/--tls-cert/--tls-key``).
    A study of more than ``max_runs`` runs (``--max-runs``, default :data:`MAX_RUNS`) is
    refused before a cell is made; the engine gets at most one process (or local Dask
    worker) per cell.

    Raises :class:`ScenarioError` (bad input: the number of runs, ``--jobs``, a cell, two
    cells that are the same run, ``--out``, ``--scheduler``, ``--merge``) before anything
    runs or is written.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ScenarioError("--jobs", "", f"expected a positive number of processes, got {jobs!r}")
    check_runs(study, MAX_RUNS if max_runs is None else max_runs)     # counted before a cell is made
    cells = study.cells()
    out = study_path(out)
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", "", f"{out} exists and is not a directory")
    old = read_study_json(out, f"--out {out}")
    if old is not None and old.get("study") != study.name:
        raise ScenarioError("--out", "", f"{out} holds the study {old.get('study')!r}, not {study.name!r}: "
                            "choose another --out")
    sources = merge_sources(merge, study.name, out)
    # never more processes (or local Dask workers) than there are runs to make
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(cells) if run else 1))
    engine = engine or (DaskCluster(scheduler, jobs, tls=tls) if scheduler else LocalPool(jobs))
    runs = out / "runs"
    records: dict[str, CellRun] = {}
    todo: list[Cell] = []
    done = SweepOutcome(out, len(cells), 0, 0)
    check_study_dir(out)                        # refused before a cluster starts or a folder is made
    with engine, owned_study_dir(out, study.name):
        done.engine = engine.describe()
        for src in sources:
            done.merged[str(src)] = merge_runs(src, runs, cells)
        for c in cells:
            rec = read_run(runs / c.id)
            if rec.status == "finished" and rec.scenario == c.resolved:
                records[c.id] = rec
            else:
                todo.append(c)
        done.skipped = len(records) - sum(done.merged.values())
        todo.sort(key=lambda c: -c.cost)        # longest first (stable: cell order among equals)
        for c in todo if run else ():           # a cell's folder must take a run: checked before any runs
            check_replaceable(runs / c.id, f"cell {c.id}:")
        if not run:                             # --tables-only: the finished runs' tables, nothing run
            todo = []
        # the commands that made the directory's runs: the earlier ones, those of the
        # directories runs were merged from, and this one if it merges or runs anything
        merged_from = [read_study_json(src, f"--merge {src}") for src in sources if done.merged[str(src)]]
        commands = recorded_commands(old) + [c for meta in merged_from for c in recorded_commands(meta)]
        if argv and (todo or merged_from):
            commands.append(" ".join(argv))
        commands = list(dict.fromkeys(commands))        # each once, in the order first made
        machines = recorded_machines(old) + [m for meta in merged_from for m in recorded_machines(meta)]
        if todo:
            machines.append(machine_key(machine()))
        machines = [dict(t) for t in dict.fromkeys(tuple(sorted(m.items())) for m in machines)]
        write_study_json(out / "study.json", study, cells, argv, done.engine, commands, machines)
        by_id = {c.id: c for c in todo}
        bar = tqdm(total=len(todo), disable=quiet or not todo, unit="run", desc=study.name, smoothing=0.1)
        try:
            for outcome in engine.run(c.task(runs / c.id) for c in todo):
                cell = by_id[outcome["id"]]
                rec = _record(runs / cell.id, outcome)
                records[cell.id] = rec
                done.ran += 1
                done.run_wall_s += outcome.get("run_wall_s", 0.0)
                if rec.status != "finished":
                    done.failed.append(cell.id)
                bar.update(1)
                if done.failed:
                    bar.set_postfix(failed=len(done.failed))
                write_results(out, study, cells, records)
        finally:
            bar.close()
            write_results(out, study, cells, records)
            write_cycles(out, study, cells, records)
    done.wall_s = time.perf_counter() - t0
    write_study_json(out / "study.json", study, cells, argv, done.engine, commands, machines,
                 last_sweep={"wall_s": round(done.wall_s, 3), "ran": done.ran, "skipped": done.skipped,
                             "merged": sum(done.merged.values()),
                             "failed": len(done.failed), "run_wall_s": round(done.run_wall_s, 3)})
    return done


def _record(path: Path, outcome: dict) -> CellRun:
    """The cell run at ``path`` after its worker's ``outcome``: ``failed`` (and ``error.txt``) if the
    worker failed, or if it finished but the run is not complete here (``--out`` not shared)."""
    rec = read_run(path)
    if outcome["status"] == "finished" and rec.status != "finished":
        rec.status = "failed"
        rec.error = (f"the worker on {outcome['host']} finished the run but {path} is not complete here: "
                     "--out must be on a file system shared by the driver and every worker")
        write_error(path, rec.error + "\n")
    elif outcome["status"] != "finished":
        rec.status = "failed"
        rec.error = rec.error or outcome["error"]
        if not read_error(path):
            write_error(path, outcome["error"] + "\n")
    return rec


def write_results(out: Path, study: Study, cells: list[Cell], records: dict[str, CellRun]) -> Path:
    """``out/results.csv``: a row per finished cell run in ``records``, in cell order."""
    recs = [records[c.id] for c in cells if c.id in records]
    m = tables.instantiation_count(recs)
    rows = [tables.result_row(study.name, c, records[c.id], f"runs/{c.id}") for c in cells if c.id in records]
    return tables.write_csv(out / "results.csv", tables.results_columns(study.grid_keys, m), rows)


def write_cycles(out: Path, study: Study, cells: list[Cell], records: dict[str, CellRun]) -> Path:
    """``out/cycles.csv``: a row per cycle of every cell run in ``records``, in cell order."""
    recs = [records[c.id] for c in cells if c.id in records]
    m = tables.instantiation_count(recs)
    rows = [row for c in cells if c.id in records for row in tables.cycle_rows(study.name, c, records[c.id])]
    return tables.write_csv(out / "cycles.csv", tables.cycles_columns(study.grid_keys, m), rows)
