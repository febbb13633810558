"""``mmb-lite report DIR``: a study's report.md and figures, from its two tables only.

For every group of runs (part x backend x grid values) the report gives

* the converged fraction and, where a suitable set is known (the part's ``suitable``
  or ``--suitable``), the fraction converging into it, each with its Wilson 95 % interval;
* the winners' distribution (``{prefix}-winners.png``: stacked bars);
* each instantiation's success rate pooled over all evaluations of all seeds, with
  Wilson 95 % intervals (``{prefix}-success.png``);
* cycles to convergence: median with its bootstrap 95 % interval, the range
  (``{prefix}-cycles.png``: every converged run a dot);
* with exactly one numeric grid key, the rates against that key (``{prefix}-vs-KEY.png``).

A study file's ``[[study.claims]]`` are checked and tabulated per backend::

    [[study.claims]]
    text = "exp. 1 selects an instantiation that maximises I1"
    part = "exp1"
    kind = "into_suitable"        # or "converged", or "success_rate"
    # of = "unsuitable"           # success_rate: "all", "suitable", "unsuitable" or [k, ...]
    at_least = 0.9                # or at_most = 0.15

A claim *holds* when the measured fraction meets its bound; its interval says how sure
that is for the number of seeds run.
"""

from __future__ import annotations

import math
import re
import statistics
from collections import OrderedDict
from pathlib import Path
from typing import Any, Sequence

from ..errors import ScenarioError
from ..files import FileError, MissingFile, short, write_output
from .stats import bootstrap_median, wilson
from .tables import RUN_COLUMNS, read_table


# --------------------------------------------------------------------------- numbers

class Group:
    """The runs of one part on one backend at one grid point."""

    def __init__(self, part: str, backend: str, grid: tuple[tuple[str, Any], ...], rows: list[dict]):
        self.part, self.backend, self.grid, self.rows = part, backend, grid, rows

    @property
    def label(self) -> str:
        g = ", ".join(f"{k} = {v}" for k, v in self.grid)
        return f"{self.part} / {self.backend}" + (f" / {g}" if g else "")

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def m(self) -> int:
        return max([int(k[len("trials_k"):]) for r in self.rows for k, v in r.items()
                    if k.startswith("trials_k") and v is not None] or [0])

    def count(self, pred) -> int:
        return sum(1 for r in self.rows if pred(r))

    @property
    def finished(self) -> int:
        return self.count(lambda r: r["status"] == "finished")

    @property
    def converged(self) -> int:
        return self.count(lambda r: r["status"] == "finished" and r["converged"])

    def into(self, suitable: Sequence[int]) -> int:
        return self.count(lambda r: r["status"] == "finished" and r["converged"] and r["winner"] in suitable)

    def winners(self) -> dict[int | None, int]:
        out: dict[int | None, int] = {}
        for r in self.rows:
            w = r["winner"] if r["status"] == "finished" and r["converged"] else None
            out[w] = out.get(w, 0) + 1
        return out

    def pooled(self, ks: Sequence[int]) -> tuple[int, int]:
        """(successes, trials) of the instantiations ``ks``, pooled over every run."""
        s = sum(r.get(f"successes_k{k}") or 0 for r in self.rows for k in ks)
        t = sum(r.get(f"trials_k{k}") or 0 for r in self.rows for k in ks)
        return int(s), int(t)

    def cycles_to_convergence(self) -> list[int]:
        return [r["cycles"] for r in self.rows if r["status"] == "finished" and r["converged"]]

    def per_cycle_sim_time(self) -> float:
        """Median over the finished runs of simulated time per learning cycle (s)."""
        v = [r["sim_time_s"] / r["cycles"] for r in self.rows
             if r["status"] == "finished" and r.get("cycles") and r.get("sim_time_s") is not None]
        return float(statistics.median(v)) if v else math.nan

    def median(self, column: str) -> float:
        v = sorted(r[column] for r in self.rows if r.get(column) is not None)
        if not v:
            return math.nan
        mid = len(v) // 2
        return float(v[mid]) if len(v) % 2 else (v[mid - 1] + v[mid]) / 2


def _row_head(suit) -> list[str]:
    head = ["seeds", "failed", "converged"]
    if suit:
        head.append("into the suitable set" if suit is True else f"into {_set(suit)}")
    return head + ["winners", "cycles to convergence: median [95 %] (range)", "median sim time per run (s)",
                   "median sim time per cycle (s)", "median sim time per epoch (s)", "median wall per run (s)"]


def _group_cells(g: Group, suit, epoch_s: dict[str, list[float]]) -> list[str]:
    """The cells of a group's row, after its backend and grid columns (see _row_head)."""
    cyc = g.cycles_to_convergence()
    med, lo, hi = bootstrap_median(cyc)
    cyc_txt = f"{_num(med)} [{_num(lo)}, {_num(hi)}] ({min(cyc)}–{max(cyc)})" if cyc else "–"
    w = g.winners()
    wtxt = ", ".join(f"k{k}: {n}" for k, n in sorted(((k, n) for k, n in w.items() if k is not None)))
    if None in w:
        wtxt += (", " if wtxt else "") + f"none: {w[None]}"
    row = [str(g.n), str(g.n - g.finished), fmt_rate(g.converged, g.n)]
    if suit:
        row.append(fmt_rate(g.into(suit), g.n))
    per_epoch = [v for r in g.rows for v in epoch_s.get(r["cell"], ())]
    return row + [wtxt, cyc_txt, _num(g.median("sim_time_s")), _num(g.per_cycle_sim_time()),
                  f"{statistics.median(per_epoch):.2f}" if per_epoch else "–", f"{g.median('wall_time_s'):.1f}"]


def _epoch_lengths(d: Path, results: list[dict]) -> dict[str, list[float]]:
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


def groups(results: list[dict], parts: Sequence[str], grid_keys: Sequence[str]) -> list[Group]:
    """The runs grouped by part, backend and grid values, in the study's order."""
    order = {p: i for i, p in enumerate(parts)}
    by: "OrderedDict[tuple, list[dict]]" = OrderedDict()
    for r in results:
        grid = tuple((k, r.get(k)) for k in grid_keys if r.get(k) is not None)
        by.setdefault((r["part"], r["backend"], grid), []).append(r)
    keys = sorted(by, key=lambda k: (order.get(k[0], len(order)), k[0]))     # stable: keeps backend/grid order
    return [Group(p, b, g, by[(p, b, g)]) for p, b, g in keys]


def fmt_rate(s: int, n: int, digits: int = 2) -> str:
    """``s/n = 0.90 [0.70, 0.97]`` (Wilson 95 %)."""
    if n == 0:
        return "–"
    lo, hi = wilson(s, n)
    return f"{s}/{n} = {s / n:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def claim_value(claim: dict, g: Group) -> tuple[int, int]:
    """(count, of) that a claim's fraction is measured as, for one group."""
    suitable = claim.get("suitable") or []
    if claim["kind"] == "into_suitable":
        return g.into(suitable), g.n
    if claim["kind"] == "converged":
        return g.converged, g.n
    of = claim.get("of", "all")
    m = g.m
    ks = (list(range(1, m + 1)) if of == "all" else list(suitable) if of == "suitable"
          else [k for k in range(1, m + 1) if k not in suitable] if of == "unsuitable" else list(of))
    return g.pooled(ks)


def holds(claim: dict, s: int, n: int) -> bool | None:
    if n == 0:
        return None
    p = s / n
    return p >= claim["at_least"] if "at_least" in claim else p <= claim["at_most"]


# --------------------------------------------------------------------------- what is read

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
    for i, r in enumerate(rows, start=2):            # a run counted twice would inflate n
        first = seen.setdefault(str(r.get("cell")), i)
        if first != i:
            raise FileError(where, f"line {i}: the cell {short(str(r.get('cell')))} is already on line {first}: "
                                   "a run counts once")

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
        run_dir = r["run_dir"]
        if run_dir is not None and (Path(run_dir).is_absolute() or ".." in Path(run_dir).parts):
            raise bad("run_dir", "a folder inside the study directory")
        for col in grid:
            v = r[col]
            if isinstance(v, float) and not math.isfinite(v):
                raise bad(col, "a finite grid value")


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
    from .spec import CLAIM_KINDS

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
        bounds = [b for b in ("at_least", "at_most") if b in c]
        if len(bounds) != 1 or not _is_number(c[bounds[0]]) or c[bounds[0]] > 1:
            raise bad(key, "exactly one of at_least / at_most, a fraction in [0, 1]",
                      {b: c.get(b) for b in ("at_least", "at_most")})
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


def _path_kind(path: Path) -> str:
    import os

    from ..files import kind_of

    try:
        return kind_of(os.lstat(path))
    except FileNotFoundError:
        return "missing"
    except OSError:
        return "unknown"


# --------------------------------------------------------------------------- the report

def write_report(studydir: str | Path, out: str | Path | None = None,
                 suitable: Sequence[int] | None = None) -> tuple[Path, list[str]]:
    """Write the report of the study in ``studydir``; returns its path and the claim lines."""
    d = Path(studydir)
    if not str(studydir).strip():
        raise ScenarioError("STUDYDIR", "", "expected a study directory, got an empty string")
    if out is not None and not str(out).strip():
        raise ScenarioError("--out", "", "expected a file path, got an empty string")
    try:
        results = read_table(d / "results.csv")
    except MissingFile:
        raise ScenarioError(str(d), "", "not a study directory (no results.csv; run mmb-lite sweep first)") from None
    check_results(results, d / "results.csv")
    meta = read_meta(d / "study.json")
    if not results:
        raise ScenarioError(str(d / "results.csv"), "", "no runs in the table yet")
    out = Path(out) if out else d / "report.md"
    prefix = out.stem
    from ..files import check_outputs            # before anything is drawn: the figures come before the report

    check_outputs(out.parent, {out.name: "a report", **{f"{prefix}-{f}.png": "a figure"
                                                        for f in ("winners", "success", "cycles")}})
    parts_meta = {p["name"]: p for p in meta.get("parts") or []}
    part_names = list(parts_meta) or list(dict.fromkeys(r["part"] for r in results))
    grid_keys = meta.get("grid_keys") or [k for k in results[0] if k not in RUN_COLUMNS and k not in _RESULT_FIELDS
                                          and not re.match(r"(successes|trials)_k\d+$", k)]
    gs = groups(results, part_names, grid_keys)
    epoch_s = _epoch_lengths(d, results)

    def suitable_of(part: str):
        if suitable is not None:
            return list(suitable)
        return (parts_meta.get(part) or {}).get("suitable")

    lines: list[str] = []
    claim_lines: list[str] = []
    title = meta.get("title") or f"Study `{meta.get('study') or results[0]['study']}`"
    lines.append(f"# {title}\n")
    if meta.get("description"):
        lines.append(meta["description"].strip() + "\n")
    lines.append(_provenance(meta, results, d, out))

    # claims ------------------------------------------------------------------
    claims = [dict(c) for c in meta.get("claims") or []]
    if claims:
        backends = list(dict.fromkeys(g.backend for g in gs))
        lines.append("## Claims\n")
        lines.append("| claim | acceptance | " + " | ".join(f"`{b}`" for b in backends) + " |")
        lines.append("|---|---|" + "---|" * len(backends))
        for c in claims:
            cells = []
            for b in backends:
                mine = [g for g in gs if g.part == c["part"] and g.backend == b]
                if not mine:
                    cells.append("–")
                    continue
                s = sum(claim_value(c, g)[0] for g in mine)
                n = sum(claim_value(c, g)[1] for g in mine)
                ok = holds(c, s, n)
                verdict = "" if ok is None else (" **holds**" if ok else " **does not hold**")
                cells.append(fmt_rate(s, n) + verdict)
                claim_lines.append(f"{c['text']} [{b}]: {fmt_rate(s, n)}{verdict.replace('*', '')}")
            bound = f"≥ {c['at_least']:g}" if "at_least" in c else f"≤ {c['at_most']:g}"
            what = {"into_suitable": f"of seeds converge into {_set(c.get('suitable'))}",
                    "converged": "of seeds converge",
                    "success_rate": f"success rate of {_of(c)}, pooled evaluations"}[c["kind"]]
            lines.append(f"| {c['text']} | {bound} {what} (part `{c['part']}`) | " + " | ".join(cells) + " |")
        lines.append("")
        lines.append("Fractions are `count/n = rate [Wilson 95 % interval]`; a claim holds when the rate meets "
                     "its bound.\n")

    if suitable is not None:
        for g in gs:
            s, n = g.into(suitable), g.n
            claim_lines.append(f"{g.label}: converged into {_set(suitable)} in {fmt_rate(s, n)} of seeds")

    # overview: one row per group, when there is more than one part -----------
    if len(part_names) > 1:
        lines.append("## Overview\n")
        lines.append("One row per part, backend and grid point; the sections below give each part's description, "
                     "overrides and the success rate of every instantiation.\n")
        head = ["part", "backend", "grid", "suitable", *_row_head(True),
                "success of the suitable k (pooled)", "success of the other k (pooled)"]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for g in gs:
            suit = suitable_of(g.part)
            cells = _group_cells(g, suit, epoch_s)
            if not suit:
                cells.insert(3, "–")
                cells += ["–", "–"]
            else:
                others = [k for k in range(1, g.m + 1) if k not in suit]
                cells += [fmt_rate(*g.pooled(suit)), fmt_rate(*g.pooled(others))]
            grid = ", ".join(f"`{k}` = {v}" for k, v in g.grid) or "–"
            lines.append("| " + " | ".join([f"`{g.part}`", f"`{g.backend}`", grid, _set(suit) if suit else "–", *cells]) + " |")
        lines.append("")

    # per part ----------------------------------------------------------------
    for part in part_names:
        pg = [g for g in gs if g.part == part]
        if not pg:
            continue
        pm = parts_meta.get(part, {})
        scen = pg[0].rows[0]["scenario"]
        lines.append(f"## Part `{part}` — scenario `{scen}`\n")
        if pm.get("description"):
            lines.append(pm["description"].strip() + "\n")
        if pm.get("sets"):
            lines.append("Overrides in every run: " + ", ".join(f"`{s}`" for s in pm["sets"]) + ".\n")
        suit = suitable_of(part)
        gk = [k for k, _ in pg[0].grid]
        head = ["backend", *[f"`{k}`" for k in gk], *_row_head(suit)]
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for g in pg:
            row = [f"`{g.backend}`", *[str(v) for _, v in g.grid], *_group_cells(g, suit, epoch_s)]
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
        m = max(g.m for g in pg)
        if m:
            lines.append("Success rate of each instantiation, pooled over every evaluation of every seed "
                         "(successes/evaluations = rate [Wilson 95 %]):\n")
            head = ["backend", *[f"`{k}`" for k in gk], *[f"k = {k}" for k in range(1, m + 1)]]
            lines.append("| " + " | ".join(head) + " |")
            lines.append("|" + "---|" * len(head))
            for g in pg:
                rates = []
                for k in range(1, m + 1):
                    s, n = g.pooled([k])
                    rates.append(fmt_rate(s, n))
                lines.append("| " + " | ".join([f"`{g.backend}`", *[str(v) for _, v in g.grid], *rates]) + " |")
            lines.append("")
        failed = [r for g in pg for r in g.rows if r["status"] != "finished"]
        for r in failed[:20]:
            lines.append(f"* failed: `{r['cell']}` — {r.get('error') or 'no error recorded'}")
        if failed:
            lines.append("")

    # figures -----------------------------------------------------------------
    from . import figures

    figs = figures.draw(gs, out.parent, prefix, suitable_of)
    if figs:
        lines.append("## Figures\n")
        for title_, path in figs:
            lines.append(f"![{title_}]({path.name})\n")
    text = "\n".join(lines).rstrip("\n") + "\n"
    write_output(out, text.encode("utf-8"), "a report")
    return out, claim_lines


_RESULT_FIELDS = {"status", "converged", "winner", "winner_alpha", "cycles", "epochs", "sim_time_s",
                  "wall_time_s", "run_dir", "error"}


def _set(ks) -> str:
    return "{" + ", ".join(str(k) for k in ks or []) + "}"


def _of(c: dict) -> str:
    of = c.get("of", "all")
    if of == "all":
        return "all instantiations"
    if of == "suitable":
        return f"k in {_set(c.get('suitable'))}"
    if of == "unsuitable":
        return f"k not in {_set(c.get('suitable'))}"
    return f"k in {_set(of)}"


def _num(v: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.0f}" if abs(v - round(v)) < 1e-9 or abs(v) >= 100 else f"{v:.1f}"


def _machine_list(machines: list) -> str:
    """``vm (2 cores, Intel Xeon)``, joined with "and"."""
    names = [f"{m.get('host')} ({m.get('cpus')} cores, {m.get('cpu')})" for m in machines if isinstance(m, dict)]
    return " and ".join(names) if names else "an unrecorded machine"


def _provenance(meta: dict, results: list[dict], d: Path, out: Path) -> str:
    n = len(results)
    failed = sum(r["status"] != "finished" for r in results)
    walls = [r["wall_time_s"] for r in results if r.get("wall_time_s") is not None]
    mach = meta.get("machine") or {}
    cmds = meta.get("commands") or [meta.get("command") or f"mmb-lite sweep ... --out {d}"]
    default = out.resolve() == (d / "report.md").resolve()
    last = meta.get("last_sweep")
    # the engine and machine are those of the last sweep: say them only if it made runs
    ran_here = not last or last.get("ran", 0) > 0
    # the cores and cpu, unless the "made on" line below names them
    where = "" if meta.get("machines") else f"{mach.get('cpus')} cores, {mach.get('cpu')}; "
    txt = ["Made by " + ", ".join(f"`{c}`" for c in cmds)
           + f" then `mmb-lite report {d}" + ("" if default else f" --out {out}") + "`.",
           f"{n} runs ({failed} failed); the runs' wall times sum to {sum(walls):.0f} s"
           + (f", on {meta.get('engine')}" if meta.get("engine") and ran_here else "")
           + (f" ({where}load average {mach.get('load_average')} at the start)" if mach and ran_here else "") + ".",
           *([f"The runs were made on {_machine_list(meta['machines'])}."] if meta.get("machines") else []),
           "Seeds are consecutive from the first, never chosen by outcome. Each run directory under "
           "`runs/` equals the `mmb-lite run` listed for it in `study.json`.\n"]
    if last:
        merged = f"{last['merged']} merged from other study directories, " if last.get("merged") else ""
        txt.insert(2, f"The last sweep took {last['wall_s']:.0f} s of wall time ({last['ran']} runs made, "
                      f"{merged}{last['skipped']} already finished).")
    return "\n".join(txt)
