"""What a report reads — ``results.csv``, ``cycles.csv`` and ``study.json`` — each checked
for every column and key the report uses, so that a hand-edited or foreign table stops
with the file, the line and the column named instead of a wrong number in the report."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..files import FileError, MissingFile, short
from .tables import RUN_COLUMNS, read_table

_RESULT_FIELDS = {"status", "converged", "winner", "winner_alpha", "cycles", "epochs", "sim_time_s",
                  "wall_time_s", "run_dir", "error"}


def read_results(d: Path) -> list[dict]:
    """``d/results.csv``, checked (:func:`check_results`); a :class:`ScenarioError` if ``d``
    is not a study directory."""
    try:
        results = read_table(d / "results.csv")
    except MissingFile:
        raise ScenarioError(str(d), "", "not a study directory (no results.csv; run mmb-lite sweep first)") from None
    check_results(results, d / "results.csv")
    return results


def grid_columns(results: list[dict]) -> list[str]:
    """The grid keys of a results table without a study.json: every column that is neither
    a run column, a result nor a per-instantiation count."""
    return [k for k in results[0] if k not in RUN_COLUMNS and k not in _RESULT_FIELDS
            and not re.match(r"(successes|trials)_k\d+$", k)]


def epoch_lengths(d: Path, results: list[dict]) -> dict[str, list[float]]:
    """Per cell, the simulated time of one training epoch in each learning cycle:
    (the cycle's simulated time - its evaluation time) / the run's ``protocol.epochs``
    (from cycles.csv and the ``epochs`` column of results.csv)."""
    try:
        cycles = read_table(d / "cycles.csv")
    except MissingFile:
        return {}
    check_cycles(cycles, d / "cycles.csv")
    epochs = {r["cell"]: r["epochs"] for r in results if r.get("epochs")}
    out: dict[str, list[float]] = {}
    for c in cycles:
        n = epochs.get(c["cell"])
        if n and c.get("sim_time_s") is not None and c.get("eval_time_s") is not None:
            out.setdefault(c["cell"], []).append((c["sim_time_s"] - c["eval_time_s"]) / n)
    return out


#: bounds on the counts in a table (a study of 100 000 runs of 10 000 cycles is far inside)
MAX_COUNT = 10**12
_TEXT_COLUMNS = ("study", "part", "cell", "scenario", "backend", "status", "winner_alpha", "run_dir", "error")
_REQUIRED = (*RUN_COLUMNS, "status", "converged", "winner", "cycles", "sim_time_s", "wall_time_s", "run_dir")


def _is_int(v: Any, low: int = 0, high: int = MAX_COUNT) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and low <= v <= high


def _is_number(v: Any, low: float = 0.0) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= low


def check_results(rows: list[dict], where: Path) -> None:
    """Check the rows of ``results.csv`` (typed by :func:`read_table`) for every column the
    report reads; text columns are made strings again (a part named ``2024`` reads as a
    number). :class:`~mmb_lite.files.FileError` naming the file, the line and the column."""
    from ..runlog import MAX_CYCLES

    if not rows:
        return
    columns = list(rows[0])
    missing = [c for c in _REQUIRED if c not in columns]
    if missing:
        raise FileError(where, f"has no column {missing[0]!r}: not a results table of mmb-lite sweep")
    from ..scenario import MAX_INSTANTIATIONS

    per_k = [c for c in columns if c.startswith(("successes_k", "trials_k"))]
    odd = [c for c in per_k if not re.fullmatch(r"(successes|trials)_k[1-9]\d{0,8}", c)]
    if odd:
        raise FileError(where, f"has a column {short(odd[0])}: not a results table of mmb-lite sweep")
    ks = sorted({int(c.rsplit("_k", 1)[1]) for c in per_k})
    if ks != list(range(1, len(ks) + 1)) or len(ks) > MAX_INSTANTIATIONS:
        raise FileError(where, f"has per-instantiation columns for k = {short(ks, 40)}: expected k = 1..M "
                               f"(M <= {MAX_INSTANTIATIONS}), as mmb-lite sweep writes them")
    for k in ks:
        for name in (f"successes_k{k}", f"trials_k{k}"):
            if name not in columns:
                raise FileError(where, f"has no column {name!r} (but one for k = {k}): not a results table of "
                                       "mmb-lite sweep")
    m = len(ks)
    grid = [c for c in columns if c not in _REQUIRED and c not in _RESULT_FIELDS and c != "error" and c not in per_k]
    seen: dict[str, int] = {}
    same: dict[tuple, int] = {}
    for i, r in enumerate(rows, start=2):            # a run counted twice would inflate n
        first = seen.setdefault(str(r.get("cell")), i)
        if first != i:
            raise FileError(where, f"line {i}: the cell {short(str(r.get('cell')))} is already on line {first}: "
                                   "a run counts once")
        key = tuple(str(r.get(c)) for c in ("part", "backend", "seed", *grid))
        first = same.setdefault(key, i)
        if first != i:
            raise FileError(where, f"line {i}: part, backend, seed and grid values are those of line {first}: "
                                   "the same run under another name (a run counts once)")

    for i, r in enumerate(rows, start=2):
        def bad(col: str, what: str) -> FileError:
            return FileError(where, f"line {i}, column {col}: expected {what}, got {short(r.get(col))}")

        for col in _TEXT_COLUMNS:
            if col in r and r[col] is not None and not isinstance(r[col], str):
                r[col] = str(r[col])
        for col in ("study", "part", "cell", "scenario", "backend"):
            if not r[col] or not r[col].isprintable():
                raise bad(col, "a name")
        if not _is_int(r["seed"], 0, 2**63 - 1):
            raise bad("seed", "a seed in 0 .. 2^63-1")
        if r["status"] not in ("finished", "failed"):
            raise bad("status", "finished or failed")
        if r["converged"] is not None and not isinstance(r["converged"], bool):
            raise bad("converged", "True, False or nothing")
        if r["status"] == "finished" and r["converged"] is None:
            raise bad("converged", "True or False for a finished run")
        if r["winner"] is not None and not _is_int(r["winner"], 1, max(m, 1)):
            raise bad("winner", f"an instantiation 1..{max(m, 1)} or nothing")
        if r["status"] == "finished" and r["converged"] != (r["winner"] is not None):
            raise bad("winner", "a winner exactly when the run converged" + (" (converged = True)" if r["converged"]
                                                                           else " (converged = False): nothing"))
        if not _is_int(r["cycles"], 0, MAX_CYCLES) and (r["cycles"] is not None or r["status"] == "finished"):
            raise bad("cycles", f"a number of cycles 0..{MAX_CYCLES}"
                      + (" or nothing" if r["status"] != "finished" else ""))
        for col in ("sim_time_s", "wall_time_s"):
            if r[col] is not None and not _is_number(r[col]):
                raise bad(col, "a finite number of seconds >= 0 or nothing")
        if r.get("epochs") is not None and not _is_int(r["epochs"], 1):
            raise bad("epochs", "a number of training epochs >= 1 or nothing")
        for k in ks:
            s, t = r[f"successes_k{k}"], r[f"trials_k{k}"]
            for col, v in ((f"successes_k{k}", s), (f"trials_k{k}", t)):
                if v is not None and not _is_int(v):
                    raise bad(col, "a count >= 0 or nothing")
            if (s or 0) > (t or 0):
                raise bad(f"successes_k{k}", f"at most trials_k{k} = {t or 0} successes")
        if ks and r["status"] == "finished" and sum(r[f"trials_k{k}"] or 0 for k in ks) != r["cycles"]:
            raise bad("cycles", f"the number of trials, one per cycle ({sum(r[f'trials_k{k}'] or 0 for k in ks)})")
        run_dir = r["run_dir"]
        if run_dir is not None and (Path(run_dir).is_absolute() or ".." in Path(run_dir).parts):
            raise bad("run_dir", "a folder inside the study directory")
        for col in grid:
            v = r[col]
            if isinstance(v, float) and not math.isfinite(v):
                raise bad(col, "a finite grid value")


def check_rows_are_cells(rows: list[dict], meta: dict, where: Path) -> None:
    """Every row of ``results.csv`` is a cell ``study.json`` lists, with that cell's part,
    backend and seed (nothing to check when study.json lists no cells)."""
    cells = meta.get("cells")
    if not isinstance(cells, list) or not cells:
        return
    listed = {c.get("id"): c for c in cells if isinstance(c, dict) and isinstance(c.get("id"), str)}
    for i, r in enumerate(rows, start=2):
        c = listed.get(r["cell"])
        if c is None:
            raise FileError(where, f"line {i}: the cell {short(r['cell'])} is not one of the study's "
                                   "(study.json lists its cells): not this study's run")
        for col in ("part", "backend", "seed"):
            if str(c.get(col)) != str(r[col]):
                raise FileError(where, f"line {i}, column {col}: the cell {short(r['cell'])} has {col} "
                                       f"{short(c.get(col))} in study.json, not {short(r[col])}")


def check_cycles(rows: list[dict], where: Path) -> None:
    """Check the columns of ``cycles.csv`` the report reads (cell, sim_time_s, eval_time_s)."""
    for i, r in enumerate(rows, start=2):
        for col in ("cell", "sim_time_s", "eval_time_s"):
            if col not in r:
                raise FileError(where, f"has no column {col!r}: not a cycles table of mmb-lite sweep")
        if r["cell"] is not None and not isinstance(r["cell"], str):
            r["cell"] = str(r["cell"])
        for col in ("sim_time_s", "eval_time_s"):
            if r[col] is not None and not _is_number(r[col]):
                raise FileError(where, f"line {i}, column {col}: expected a finite number of seconds >= 0 "
                                       f"or nothing, got {short(r[col])}")


def read_meta(path: Path) -> dict:
    """``study.json`` (``{}`` if there is none), every key the report reads checked:
    :class:`~mmb_lite.files.FileError` naming the file and the key otherwise."""
    from ..files import MAX_JSON_BYTES, loads_json, read_file

    try:
        meta = loads_json(read_file(path, MAX_JSON_BYTES), path)
    except MissingFile:
        return {}
    if not isinstance(meta, dict):
        raise FileError(path, f"expected a JSON object (the study.json mmb-lite sweep writes), got {short(meta)}")
    check_meta(meta, path)
    return meta


def check_meta(meta: dict, where: Path) -> None:
    from ..scenario import MAX_INSTANTIATIONS
    from .claims import CLAIM_KINDS, claim_problem

    def bad(key: str, what: str, v: Any) -> ScenarioError:
        return ScenarioError(str(where), key, f"expected {what}, got {short(v)}")

    def text(key: str, v: Any) -> None:
        if v is not None and not isinstance(v, str):
            raise bad(key, "a string", v)

    def ks(key: str, v: Any, empty_ok: bool = True) -> None:
        if v is not None and not (isinstance(v, list) and (v or empty_ok)
                                  and all(_is_int(k, 1, MAX_INSTANTIATIONS) for k in v)):
            raise bad(key, f"a list of instantiations 1..{MAX_INSTANTIATIONS}", v)

    def strings(key: str, v: Any) -> None:
        if v is not None and not (isinstance(v, list) and all(isinstance(s, str) for s in v)):
            raise bad(key, "a list of strings", v)

    for key in ("study", "title", "description", "engine", "command", "source"):
        text(key, meta.get(key))
    strings("grid_keys", meta.get("grid_keys"))
    strings("commands", meta.get("commands"))
    parts = meta.get("parts")
    if parts is not None and not isinstance(parts, list):
        raise bad("parts", "a list of parts", parts)
    for j, p in enumerate(parts or []):
        key = f"parts[{j}]"
        if not isinstance(p, dict) or not isinstance(p.get("name"), str) or not p["name"]:
            raise bad(key, "a part with a name", p)
        ks(f"{key}.suitable", p.get("suitable"))
        text(f"{key}.description", p.get("description"))
        strings(f"{key}.sets", p.get("sets"))
    claims = meta.get("claims")
    if claims is not None and not isinstance(claims, list):
        raise bad("claims", "a list of claims", claims)
    for j, c in enumerate(claims or []):
        key = f"claims[{j}]"
        if not isinstance(c, dict):
            raise bad(key, "a claim (an object)", c)
        for k in ("text", "part"):
            if not isinstance(c.get(k), str):
                raise bad(f"{key}.{k}", "a string", c.get(k))
        if c.get("kind") not in CLAIM_KINDS:
            raise bad(f"{key}.kind", f"one of {', '.join(CLAIM_KINDS)}", c.get("kind"))
        problem = claim_problem(c)
        if problem:
            raise ScenarioError(str(where), key + problem[0], problem[1])
        names = [p["name"] for p in parts or []]
        if "reference" in c and names and c["reference"] not in names:
            raise bad(f"{key}.reference", f"one of the parts {', '.join(names)}", c["reference"])
        ks(f"{key}.suitable", c.get("suitable"))
        of = c.get("of", "all")
        if not (of in ("all", "suitable", "unsuitable") or (isinstance(of, list) and of and all(
                _is_int(k, 1, MAX_INSTANTIATIONS) for k in of))):
            raise bad(f"{key}.of", "all, suitable, unsuitable or a list of instantiations", of)
    for key in ("machine", "last_sweep"):
        if meta.get(key) is not None and not isinstance(meta[key], dict):
            raise bad(key, "an object", meta[key])
    machines = meta.get("machines")
    if machines is not None and not (isinstance(machines, list) and all(isinstance(m, dict) for m in machines)):
        raise bad("machines", "a list of objects", machines)
    last = meta.get("last_sweep") or {}
    if last:
        if not _is_number(last.get("wall_s")):
            raise bad("last_sweep.wall_s", "a number of seconds >= 0", last.get("wall_s"))
        for k in ("ran", "skipped", "merged"):
            if (k in last or k != "merged") and not _is_int(last.get(k)):
                raise bad(f"last_sweep.{k}", "a number of runs >= 0", last.get(k))


