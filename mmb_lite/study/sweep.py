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

Merging (``--merge SRC``) brings in the runs of the same study made elsewhere — other
parts run into another directory, another machine, another backend: before anything runs,
every cell not yet finished here whose ``SRC/runs/<cell>/`` is finished with the cell's
resolved scenario is copied in by :func:`mmb_lite.runlog.copy_run` (under the run's lock,
``summary.json`` last, so a reader never sees half a run). A run that is finished here is
never replaced, and a run directory a live process holds is left alone. SRC is only read.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from ..errors import ScenarioError
from ..runlog import atomic_write
from . import tables
from .engines import DaskCluster, LocalPool
from .rundirs import RunRecord, read_run, write_error
from .spec import Cell, Study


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


def sweep(study: Study, out: str | Path, jobs: int | None = None, scheduler: str | None = None,
          quiet: bool = False, argv: Sequence[str] | None = None, engine=None, run: bool = True,
          merge: Sequence[str | Path] = ()) -> SweepOutcome:
    """Run every cell of ``study`` into ``out`` (see the module docstring); returns what it did.
    With ``run=False`` (``--tables-only``) nothing runs: study.json and the tables are
    rewritten from the runs that have finished. ``merge`` lists study directories whose
    finished runs of these cells are copied in first (``--merge``).

    Raises :class:`ScenarioError` (bad input: a cell, ``--out``, ``--scheduler``,
    ``--merge``) before anything runs or is written.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    cells = study.cells()
    out = Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", "", f"{out} exists and is not a directory")
    old = _study_json(out, f"--out {out}")
    if old is not None and old.get("study") != study.name:
        raise ScenarioError("--out", "", f"{out} holds the study {old.get('study')!r}, not {study.name!r}: "
                            "choose another --out")
    if jobs is not None and jobs < 1:
        raise ScenarioError("--jobs", "", f"expected a positive number of processes, got {jobs}")
    sources = merge_sources(merge, study.name, out)
    engine = engine or (DaskCluster(scheduler, jobs) if scheduler else LocalPool(jobs))
    runs = out / "runs"
    records: dict[str, RunRecord] = {}
    todo: list[Cell] = []
    done = SweepOutcome(out, len(cells), 0, 0)
    with engine:
        done.engine = engine.describe()
        runs.mkdir(parents=True, exist_ok=True)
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
        if not run:                             # --tables-only: the finished runs' tables, nothing run
            todo = []
        # the commands that made the directory's runs: the earlier ones, those of the
        # directories runs were merged from, and this one if it merges or runs anything
        merged_from = [_study_json(src, f"--merge {src}") for src in sources if done.merged[str(src)]]
        commands = _commands(old) + [c for meta in merged_from for c in _commands(meta)]
        if argv and (todo or merged_from):
            commands.append(" ".join(argv))
        commands = list(dict.fromkeys(commands))        # each once, in the order first made
        machines = _machines(old) + [m for meta in merged_from for m in _machines(meta)]
        if todo:
            machines.append(_machine_key(machine()))
        machines = [dict(t) for t in dict.fromkeys(tuple(sorted(m.items())) for m in machines)]
        _write_study(out / "study.json", study, cells, argv, done.engine, commands, machines)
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
    _write_study(out / "study.json", study, cells, argv, done.engine, commands, machines,
                 last_sweep={"wall_s": round(done.wall_s, 3), "ran": done.ran, "skipped": done.skipped,
                             "merged": sum(done.merged.values()),
                             "failed": len(done.failed), "run_wall_s": round(done.run_wall_s, 3)})
    return done


def merge_sources(merge: Sequence[str | Path], name: str, out: Path) -> list[Path]:
    """The ``--merge`` directories, checked (study directories of the study ``name``, not
    ``out``) and each once; :class:`ScenarioError` for the first that is not."""
    sources: list[Path] = []
    for src in merge:
        path = Path(src).resolve()
        flag = f"--merge {src}"
        if path == out:
            raise ScenarioError(flag, "", "is --out itself: expected another study directory to copy runs from")
        meta = _study_json(path, flag)
        if meta is None or not (path / "runs").is_dir():
            raise ScenarioError(flag, "", "expected a study directory written by mmb-lite sweep "
                                "(with study.json and runs/)")
        if meta.get("study") != name:
            raise ScenarioError(flag, "study", f"holds the study {meta.get('study')!r}, not {name!r}")
        if path not in sources:
            sources.append(path)
    return sources


def merge_plan(src: Path, runs: Path, cells: list[Cell]) -> list[Cell]:
    """The cells whose run is finished in ``src`` with the cell's resolved scenario and not
    finished in ``runs``: what :func:`merge_runs` tries to copy."""
    plan = []
    for c in cells:
        if read_run(runs / c.id, events=False).status == "finished":
            continue
        theirs = read_run(src / "runs" / c.id, events=False)
        if theirs.status == "finished" and theirs.scenario == c.resolved:
            plan.append(c)
    return plan


def merge_preview(src: Path, runs: Path, cells: list[Cell]) -> list[Cell]:
    """The cells of :func:`merge_plan` that :func:`merge_runs` would copy now (``--dry-run``:
    the same checks, nothing written)."""
    from ..runlog import RunDirError, check_copy

    ok = []
    for c in merge_plan(src, runs, cells):
        with contextlib.suppress(RunDirError, OSError):
            if check_copy(src / "runs" / c.id, runs / c.id):
                ok.append(c)
    return ok


def merge_runs(src: Path, runs: Path, cells: list[Cell]) -> int:
    """Copy each run of :func:`merge_plan` from ``src`` into ``runs`` (:func:`mmb_lite.runlog.copy_run`:
    under the run's lock, ``summary.json`` last; a run finished here is kept); how many were
    copied. A run that cannot be copied (damaged, unreadable, held by a live process, a
    directory with other files) is left as it was, with a ``warning:`` line; the sweep runs
    that cell itself unless ``--tables-only``."""
    import sys

    from ..runlog import RunDirError, copy_run

    copied = 0
    for c in merge_plan(src, runs, cells):
        try:
            copied += copy_run(src / "runs" / c.id, runs / c.id)
        except (RunDirError, OSError) as exc:
            why = exc.expected if isinstance(exc, RunDirError) else (exc.strerror or str(exc))
            print(f"warning: --merge {src}: {c.id} not merged: {why}", file=sys.stderr)
    return copied


def _record(path: Path, outcome: dict) -> RunRecord:
    rec = read_run(path)
    if outcome["status"] == "finished" and rec.status != "finished":
        rec.status = "failed"
        rec.error = (f"the worker on {outcome['host']} finished the run but {path} is not complete here: "
                     "--out must be on a file system shared by the driver and every worker")
        write_error(path, rec.error + "\n")
    elif outcome["status"] != "finished":
        rec.status = "failed"
        rec.error = rec.error or outcome["error"]
        if not (path / "error.txt").is_file():
            write_error(path, outcome["error"] + "\n")
    return rec


def write_results(out: Path, study: Study, cells: list[Cell], records: dict[str, RunRecord]) -> Path:
    recs = [records[c.id] for c in cells if c.id in records]
    m = tables.instantiation_count(recs)
    rows = [tables.result_row(study.name, c, records[c.id], f"runs/{c.id}") for c in cells if c.id in records]
    return tables.write_csv(out / "results.csv", tables.results_columns(study.grid_keys, m), rows)


def write_cycles(out: Path, study: Study, cells: list[Cell], records: dict[str, RunRecord]) -> Path:
    recs = [records[c.id] for c in cells if c.id in records]
    m = tables.instantiation_count(recs)
    rows = [row for c in cells if c.id in records for row in tables.cycle_rows(study.name, c, records[c.id])]
    return tables.write_csv(out / "cycles.csv", tables.cycles_columns(study.grid_keys, m), rows)


def _proc_stat() -> tuple[float, float] | None:
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            f = fh.readline().split()
        user, nice, system, _idle, _iowait, irq, softirq, steal = (int(v) for v in f[1:9])
        tick = os.sysconf("SC_CLK_TCK")
        return (user + nice + system + irq + softirq + steal) / tick, steal / tick
    except (OSError, ValueError, IndexError):
        return None


def busy_cpu_seconds() -> float | None:
    """CPU seconds the whole machine has spent busy since boot (Linux ``/proc/stat``), or
    None elsewhere. The difference over a measurement, less the measurement's own CPU time,
    is what other processes (and the hypervisor) took: the check that a timing was made on
    a quiet machine."""
    t = _proc_stat()
    return None if t is None else t[0]


def stolen_cpu_seconds() -> float | None:
    """CPU seconds a virtual machine's hypervisor gave to others since boot (``steal`` of
    ``/proc/stat``), or None where unknown: time the machine's cores were not there at all."""
    t = _proc_stat()
    return None if t is None else t[1]


def machine() -> dict:
    """The facts of this machine a timing needs beside it."""
    try:
        load = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        load = None
    cpu = platform.processor() or ""
    with contextlib.suppress(OSError), open("/proc/cpuinfo", encoding="utf-8") as fh:
        cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    return {"host": socket.gethostname(), "cpus": os.cpu_count(), "cpu": cpu, "platform": platform.platform(),
            "python": platform.python_version(), "load_average": load}


def _write_study(path: Path, study: Study, cells: list[Cell], argv, engine: str,
                 commands: Sequence[str] = (), machines: Sequence[dict] = (), **extra) -> None:
    old = _json(path) or {}
    data = {
        "study": study.name,
        "title": study.title,
        "description": study.description,
        "source": study.source,
        "command": " ".join(argv) if argv else None,
        "commands": list(commands),     # the sweep commands that made or merged its runs, first first
        "machines": list(machines),     # the machines those runs were made on (host, cores, cpu)
        "engine": engine,
        "machine": machine(),
        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "grid_keys": study.grid_keys,
        "parts": [{"name": p.name, "scenario": p.scenario, "suitable": list(p.suitable) if p.suitable else None,
                   "description": p.description, "sets": list(p.sets), "grid": {k: list(v) for k, v in p.grid}}
                  for p in study.parts],
        "claims": [dict(c) for c in study.claims],
        "cells": [{"id": c.id, "part": c.part, "backend": c.backend, "seed": c.seed,
                   "grid": {k: v for k, v in c.grid}, "overrides": list(c.overrides), "command": c.command()}
                  for c in cells],
        **extra,
    }
    if extra:                           # the end of a sweep: keep the machine facts of its start
        data["machine"], data["started_utc"] = old.get("machine", data["machine"]), old.get("started_utc")
    atomic_write(path, (json.dumps(data, indent=1) + "\n").encode("utf-8"))


def _study_json(d: Path, flag: str) -> dict | None:
    """``d/study.json`` as a dict, None if there is none; :class:`ScenarioError` if it is
    there but not a study's (unreadable, not JSON, not an object)."""
    path = d / "study.json"
    if not path.exists():
        return None
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else "not JSON"
        raise ScenarioError(flag, "study.json", f"cannot be read ({why}): expected the study.json "
                            "mmb-lite sweep writes") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("study"), str):
        raise ScenarioError(flag, "study.json", "expected a JSON object with the study's name (\"study\")")
    return meta


def _machine_key(m: dict) -> dict:
    return {k: m.get(k) for k in ("host", "cpus", "cpu")}


def _machines(meta: dict | None) -> list[dict]:
    """The machines a study.json says its runs were made on (``machines``, or the one
    ``machine`` of a directory written before ``machines`` existed)."""
    if not meta:
        return []
    ms = meta.get("machines")
    if isinstance(ms, list):
        return [_machine_key(m) for m in ms if isinstance(m, dict)]
    return [_machine_key(meta["machine"])] if isinstance(meta.get("machine"), dict) else []


def _commands(meta: dict | None) -> list[str]:
    """The sweep commands a study.json records (``commands``, or the one ``command`` of a
    directory written before ``commands`` existed); entries that are not strings are dropped."""
    if not meta:
        return []
    cmds = meta.get("commands")
    if isinstance(cmds, list):
        return [c for c in cmds if isinstance(c, str)]
    return [meta["command"]] if isinstance(meta.get("command"), str) else []


def _json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
