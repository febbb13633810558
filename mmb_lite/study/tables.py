"""The study's tidy tables: ``results.csv`` (a row per run) and ``cycles.csv`` (a row per cycle).

Both start with the run columns ``study, part, cell, scenario, backend, seed`` and one
column per grid key, named by the key itself (``protocol.epochs``). Booleans are written
``True``/``False``, missing values as empty cells, so ``pandas.read_csv(path)`` needs no
options; :func:`read_table` reads them back with the standard library.

``results.csv`` columns after the run columns::

    status                 finished | failed (every status but finished: the cell's run is tabulated
                           only once finished, or the sweep saw it fail)
    converged, winner      winner is k (1-based), empty if none
    winner_alpha           the winner's alpha, e.g. "0 0 1 0"
    cycles                 learning cycles run
    successes_k1..kM       evaluations passed by instantiation k
    trials_k1..kM          evaluations of instantiation k
    sim_time_s, wall_time_s
    run_dir                the run directory, relative to the study directory
    error                  the first line of the error of a failed run

``cycles.csv`` columns after the run columns::

    cycle, k, mode, success, min_distance_m, final_distance_m, eval_time_s,
    sim_time_s, wall_time_s, p_k1..p_kM (the probabilities after the cycle's update)
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any, Iterable, Sequence

from ..files import read_text, write_output
from .rundirs import CellRun
from .cells import Cell, display_value

RUN_COLUMNS = ("study", "part", "cell", "scenario", "backend", "seed")
CYCLE_FIELDS = ("cycle", "k", "mode", "success", "min_distance_m", "final_distance_m", "eval_time_s",
                "sim_time_s", "wall_time_s")


def instantiation_count(records: Iterable[CellRun]) -> int:
    """The largest number of instantiations of any run (the width of the per-k columns)."""
    return max((len(r.run.instantiations) for r in records if r.run is not None), default=0)


def results_columns(grid_keys: Sequence[str], m: int) -> list[str]:
    return [*RUN_COLUMNS, *grid_keys, "status", "converged", "winner", "winner_alpha", "cycles", "epochs",
            *[f"successes_k{k}" for k in range(1, m + 1)], *[f"trials_k{k}" for k in range(1, m + 1)],
            "sim_time_s", "wall_time_s", "run_dir", "error"]


def cycles_columns(grid_keys: Sequence[str], m: int) -> list[str]:
    return [*RUN_COLUMNS, *grid_keys, *CYCLE_FIELDS, *[f"p_k{k}" for k in range(1, m + 1)]]


def _run_part(study: str, cell: Cell) -> dict[str, Any]:
    row = {"study": study, "part": cell.part, "cell": cell.id, "scenario": cell.scenario,
           "backend": cell.backend, "seed": cell.seed}
    row.update({k: display_value(v) for k, v in cell.grid})
    return row


def result_row(study: str, cell: Cell, rec: CellRun, run_dir: str) -> dict[str, Any]:
    run = rec.run
    row = _run_part(study, cell)
    row.update(status="finished" if rec.status == "finished" else "failed", run_dir=run_dir,
               error=rec.error if rec.status != "finished" else "",
               epochs=cell.resolved.get("protocol", {}).get("epochs"))      # training epochs per cycle
    if run is not None:
        row.update(converged=run.converged, cycles=len(run.cycles))
    if run is not None and run.instantiations:         # its first cycle has begun
        alpha = run.winner_alpha
        row.update(winner=run.winner, winner_alpha=" ".join(str(a) for a in alpha) if alpha else None,
                   sim_time_s=run.sim_time_s, wall_time_s=run.wall_time_s)
        for name, counts in (("successes", run.successes), ("trials", run.trials)):
            for k, n in enumerate(counts, start=1):
                row[f"{name}_k{k}"] = n
    return row


def cycle_rows(study: str, cell: Cell, rec: CellRun) -> list[dict[str, Any]]:
    base = _run_part(study, cell)
    rows = []
    for c in rec.run.cycles if rec.run is not None else ():
        row = dict(base)
        row.update({f: getattr(c, f) for f in CYCLE_FIELDS})
        for k, p in enumerate(c.probabilities, start=1):
            row[f"p_k{k}"] = p
        rows.append(row)
    return rows


def write_csv(path: Path, columns: Sequence[str], rows: Iterable[dict]) -> Path:
    """Write ``rows`` atomically (a reader never sees half a table)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return write_output(Path(path), buf.getvalue().encode("utf-8"), "a table")


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """A table written by :func:`write_csv`, values typed back (bool, int, float, str, None)."""
    from ..files import FileError

    text = read_text(path)
    if "\x00" in text:
        raise FileError(path, "is not a table mmb-lite wrote (it holds a NUL character)")
    rows = []
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        for row in reader:
            if None in row or None in row.values():        # more, or fewer, cells than columns
                raise FileError(path, f"line {reader.line_num}: not as many cells as the header has columns: "
                                      "not a table mmb-lite wrote")
            rows.append({k: _typed(v) for k, v in row.items()})
    except csv.Error as exc:
        raise FileError(path, f"is not a table mmb-lite wrote ({exc})") from None
    if len(set(reader.fieldnames or ())) != len(reader.fieldnames or ()):
        raise FileError(path, "names a column twice: not a table mmb-lite wrote")
    return rows


def _typed(v: str) -> Any:
    if v == "":
        return None
    if v in ("True", "False"):
        return v == "True"
    for cast in (int, float):
        try:
            return cast(v)
        except ValueError:
            pass
    return v
