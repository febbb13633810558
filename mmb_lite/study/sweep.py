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
from .. import files
from ..files import FileError, Folder
from ..runlog import check_replaceable
from . import tables
from .engines import DaskCluster, LocalPool
from .rundirs import RunRecord, read_error, read_run, write_error
from .cells import Cell
from .spec import Study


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
          quiet: bool = False, argv: Sequence[str] | None = None, engine=None, run: bool = True,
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
    old = _study_json(out, f"--out {out}")
    if old is not None and old.get("study") != study.name:
        raise ScenarioError("--out", "", f"{out} holds the study {old.get('study')!r}, not {study.name!r}: "
                            "choose another --out")
    sources = merge_sources(merge, study.name, out)
    # never more processes (or local Dask workers) than there are runs to make
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(cells) if run else 1))
    engine = engine or (DaskCluster(scheduler, jobs, tls=tls) if scheduler else LocalPool(jobs))
    runs = out / "runs"
    records: dict[str, RunRecord] = {}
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
        flag = f"--merge {src}"
        if not str(src).strip():
            raise ScenarioError("--merge", "", "expected a study folder, got an empty string")
        if Path(src).is_symlink():
            raise FileError(flag, "is a symbolic link where a study folder belongs; name the folder itself")
        path = Path(os.path.abspath(src))
        if path == out:
            raise ScenarioError(flag, "", "is --out itself: expected another study directory to copy runs from")
        meta = _study_json(path, flag)
        if meta is None or files.kind(path / "runs") != "folder":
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
    from ..runlog import check_copy

    ok = []
    for c in merge_plan(src, runs, cells):
        with contextlib.suppress(ScenarioError, OSError):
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

    from ..runlog import copy_run

    copied = 0
    for c in merge_plan(src, runs, cells):
        try:
            copied += copy_run(src / "runs" / c.id, runs / c.id)
        except (ScenarioError, OSError) as exc:         # RunDirError, FileError: one line naming the file
            why = str(exc) if isinstance(exc, ScenarioError) else (exc.strerror or str(exc))
            from ..errors import _oneline

            print(f"warning: --merge {_oneline(src)}: {c.id} not merged: {_oneline(why)}", file=sys.stderr)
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
        if not read_error(path):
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
    files.write_output(path, (json.dumps(data, indent=1) + "\n").encode("utf-8"), "a study's study.json")


def study_path(out: str | Path, flag: str = "--out") -> Path:
    """``out`` made absolute; :class:`ScenarioError` for an empty path or a link (the study
    folder itself is never reached through a symbolic link)."""
    if not str(out).strip():
        raise ScenarioError(flag, "", "expected a folder path, got an empty string")
    path = Path(out)
    try:
        os.lstat(path)
    except FileNotFoundError:
        pass
    except OSError as exc:              # a name too long, a file on the way: one line, not a traceback
        raise FileError(f"{flag} {out}", f"cannot be examined ({exc.strerror or exc})") from None
    if path.is_symlink():
        raise FileError(f"{flag} {out}", "is a symbolic link where the study folder belongs; name the folder itself")
    if path.exists() and not path.is_dir():
        raise FileError(f"{flag} {out}", "exists and is not a folder")
    return Path(os.path.abspath(path))


def check_study_dir(out: Path) -> None:
    """What :func:`owned_study_dir` would refuse, checked without writing anything."""
    if files.kind(out) == "missing":
        return
    with Folder.open(out, label=f"--out {out}") as folder:
        _check_study_names(folder)
        if folder.held():
            raise FileError(folder.label, f"in use: {folder.holder()} holds its lock; wait for it, "
                                          "or choose another --out")


def _check_study_names(folder: Folder) -> None:
    names = [n for n in folder.names() if n not in (files.LOCK, files.MANIFEST) and not files.TEMPORARY.match(n)]
    if names and "study.json" not in names:
        raise FileError(folder.where(names[0]), "is not a file of a study mmb-lite wrote: --out must be a "
                                                "new or empty folder, or a study folder of mmb-lite sweep")
    if "study.json" in names and not folder.owns("study.json"):
        raise FileError(folder.where("study.json"), "was not written by mmb-lite sweep (or was changed since): "
                                                    "the folder is left alone; choose another --out")


@contextlib.contextmanager
def owned_study_dir(out: Path, name: str):
    """Hold the study folder ``out`` for one sweep (see :mod:`mmb_lite.files`): it is new,
    empty, or a study folder mmb-lite wrote (its ``study.json`` as the manifest says we
    wrote it); a folder holding anything else is refused, naming the first foreign file.
    Its ``.lock`` names the sweep; a second sweep on it is :class:`FileError` naming the
    first. ``runs/`` is created (a real folder, not a link)."""
    folder = Folder.open(out, create=True, label=f"--out {out}")
    try:
        _check_study_names(folder)
        with folder.lock({"doing": f"sweep of the study {name}"}, "--out"):
            folder.sub("runs", create=True).close()
            yield folder
    finally:
        folder.close()


def _study_json(d: Path, flag: str) -> dict | None:
    """``d/study.json`` as a dict, None if there is none; :class:`ScenarioError` if it is
    there but not a study's (unreadable, not JSON, not an object)."""
    if d.is_symlink():
        raise FileError(f"{flag}", "is a symbolic link where a study folder belongs; name the folder itself")
    if not d.is_dir() or files.kind(d / "study.json") == "missing":
        return None
    try:
        with Folder.open(d, label=flag) as folder:
            meta = folder.read_json("study.json")
    except FileError as exc:
        raise ScenarioError(flag, "study.json", f"{exc.expected}: expected the study.json "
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
        with Folder.open(path.parent) as folder:
            meta = folder.read_json(path.name)
    except FileError:
        return None
    return meta if isinstance(meta, dict) else None

