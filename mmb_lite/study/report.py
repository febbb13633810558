"""``mmb-lite report DIR``: a study's report.md and figures, from its two tables only.

For every group of runs (part x backend x grid values) the report gives

* the converged fraction and, where a suitable set is known (the part's ``suitable``
  or ``--suitable``), the fraction converging into it, each with its Wilson 95 % interval;
* the winners' distribution (``{prefix}-winners.png``: stacked bars);
* each instantiation's success rate pooled over all evaluations of all seeds, with
  Wilson 95 % intervals (``{prefix}-success.png``);
* cycles to convergence, a censored quantity: the Kaplan-Meier median with its 95 %
  interval and the runs censored at the cap, counted in every median (``{prefix}-cycles.png``:
  every run a dot, censored runs open at their cap, and each group's Kaplan-Meier curve);
* with exactly one numeric grid key, the rates against that key (``{prefix}-vs-KEY.png``).

A study file's ``[[study.claims]]`` are judged per backend (:mod:`.verdicts`): *holds*,
*does not hold*, or *not decided at this n* with what would decide it; a claim against a
reference part is a comparison (Fisher's exact test, the log-rank test), Holm-adjusted
over every comparison of the report.

The modules behind it, one concept each: :mod:`.inputs` (what is read, checked),
:mod:`.groups` (the runs grouped), :mod:`.verdicts` (claims judged), :mod:`.stats` and
:mod:`.survival` (the intervals and tests), :mod:`.wording` (how numbers are written),
:mod:`.figures`.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

from ..errors import ScenarioError
from ..files import write_output
from .groups import Group, groups
from .inputs import check_rows_are_cells, epoch_lengths, grid_columns, read_meta, read_results
from .phase_report import Arm, phase_comparison, study_arms, summary_markdown
from .phase_report import figure as phase_figure
from .verdicts import judge, method_note
from .wording import fmt_median_cell, fmt_num, fmt_rate, fmt_set

__all__ = ["fmt_rate", "write_report"]


@dataclass(frozen=True)
class _Study:
    """What the report is written from: the checked tables and study.json, grouped."""

    meta: dict
    results: list[dict]
    gs: list[Group]
    parts: list[str]                      # in the study's order
    parts_meta: dict[str, dict]
    epoch_s: dict[str, list[float]]       # per cell, the simulated time of each training epoch
    suitable: list[int] | None            # --suitable, for every part
    phased: bool = False                  # claims on learning phases: a run's cycles are its length, not a time to convergence

    def suitable_of(self, part: str):
        if self.suitable is not None:
            return list(self.suitable)
        return (self.parts_meta.get(part) or {}).get("suitable")


def _read(d: Path, suitable: Sequence[int] | None) -> _Study:
    results = read_results(d)
    meta = read_meta(d / "study.json")
    check_rows_are_cells(results, meta, d / "results.csv")
    if not results:
        raise ScenarioError(str(d / "results.csv"), "", "no runs in the table yet")
    parts_meta = {p["name"]: p for p in meta.get("parts") or []}
    parts = list(parts_meta) or list(dict.fromkeys(r["part"] for r in results))
    gs = groups(results, parts, meta.get("grid_keys") or grid_columns(results))
    return _Study(meta, results, gs, parts, parts_meta, epoch_lengths(d, results),
                  None if suitable is None else list(suitable))


# --------------------------------------------------------------------------- the report

def write_report(studydir: str | Path, out: str | Path | None = None,
                 suitable: Sequence[int] | None = None) -> tuple[Path, list[str]]:
    """Write the report of the study in ``studydir``; returns its path and the claim lines
    (each claim's verdict per backend, then with ``suitable`` each group's fraction into it)."""
    d = Path(studydir)
    if not str(studydir).strip():
        raise ScenarioError("STUDYDIR", "", "expected a study directory, got an empty string")
    if out is not None and not str(out).strip():
        raise ScenarioError("--out", "", "expected a file path, got an empty string")
    st = _read(d, suitable)
    out = Path(out) if out else d / "report.md"
    prefix = out.stem
    from ..files import check_outputs            # before anything is drawn: the figures come before the report

    arms = _phase_arms(st, d)
    st = replace(st, phased=arms is not None)
    figs = ("winners", "success", "cycles") + (("phases",) if arms is not None else ())
    check_outputs(out.parent, {out.name: "a report", **{f"{prefix}-{f}.png": "a figure" for f in figs}})
    meta = st.meta
    lines = [f"# {meta.get('title') or 'Study `' + (meta.get('study') or st.results[0]['study']) + '`'}\n"]
    if meta.get("description"):
        lines.append(meta["description"].strip() + "\n")
    lines.append(_provenance(meta, st.results, d, out))
    claims_md, claim_lines = _claims_section(st, arms)
    lines += claims_md
    if arms is not None:
        lines += _phases_section(st, arms, out.parent, prefix)
    if suitable is not None:
        claim_lines += [f"{g.label}: converged into {fmt_set(suitable)} in {fmt_rate(g.into(suitable), g.n)} of seeds"
                        for g in st.gs]
    if len(st.parts) > 1:
        lines += _overview_section(st)
    for part in st.parts:
        lines += _part_section(st, part)
    lines += _figures_section(st, out.parent, prefix)
    write_output(out, ("\n".join(lines).rstrip("\n") + "\n").encode("utf-8"), "a report")
    return out, claim_lines


def _claims_section(st: _Study, arms: Sequence[Arm] | None = None) -> tuple[list[str], list[str]]:
    """The claims table (a verdict per backend) and the lines ``mmb-lite report`` prints;
    ``arms``: the runs' learning phases, for the claims on a phase."""
    claims = [dict(c) for c in st.meta.get("claims") or []]
    if not claims:
        return [], []
    backends = list(dict.fromkeys(g.backend for g in st.gs))

    def phased(c: Mapping, b: str):
        return phase_comparison(c, _arm(arms or [], c["part"], b), _arm(arms or [], c["reference"], b))

    verdicts = judge(claims, st.gs, backends, phased)
    lines = ["## Claims\n", "| claim | acceptance | " + " | ".join(f"`{b}`" for b in backends) + " |",
             "|---|---|" + "---|" * len(backends)]
    printed = []
    planned = {(c.get("part"), c.get("backend")) for c in _cells(st.meta)}
    for c, per in zip(claims, verdicts):
        cells = [per[b].markdown() if b in per else "no runs yet" if (c["part"], b) in planned else "–"
                 for b in backends]
        printed += [f"{c['text']} [{b}]: {per[b].plain()}" for b in backends if b in per]
        lines.append(f"| {c['text']} | {_acceptance(c)} | " + " | ".join(cells) + " |")
    lines += ["", "Fractions are `count/n = rate [Wilson 95 % interval]`. " + method_note(claims) + "\n"]
    return lines, printed


def _acceptance(c: dict) -> str:
    """What a claim asserts, in the table's words."""
    if "phase" in c:
        what = {"into_suitable": f"the fraction of runs re-converged into {fmt_set(c.get('suitable'))}",
                "cycles": f"cycles to re-convergence into {fmt_set(c.get('suitable'))} (censored)",
                "failures": "the failures in the cycles observed after it (mean per run)"}[c["kind"]]
        margin = c.get("equivalence_margin")
        eq = ("" if margin is None else f"; equivalent if the hazard ratio's interval is inside [{1 / margin:.2f}, "
              f"{margin:g}]" if c["kind"] == "cycles" else f"; equivalent if the difference's interval is inside ±{margin:g}")
        return f"after change {c['phase']}, part `{c['part']}` differs from part `{c['reference']}` in {what}{eq}"
    if "reference" in c:
        what = {"into_suitable": f"the fraction of seeds converging into {fmt_set(c.get('suitable'))}",
                "converged": "the fraction of seeds converging",
                "cycles": "cycles to convergence (censored at the cap)"}[c["kind"]]
        margin = c.get("equivalence_margin")
        eq = ("" if margin is None else f"; equivalent if the hazard ratio's interval is inside "
              f"[{1 / margin:.2f}, {margin:g}]" if c["kind"] == "cycles" else f"; equivalent if the difference's "
              f"interval is inside ±{margin:g}")
        return f"part `{c['part']}` differs from part `{c['reference']}` in {what}{eq}"
    bound = f"≥ {c['at_least']:g}" if "at_least" in c else f"≤ {c['at_most']:g}"
    what = {"into_suitable": f"of seeds converge into {fmt_set(c.get('suitable'))}",
            "converged": "of seeds converge",
            "success_rate": f"success rate of {_of(c)}, pooled evaluations"}[c["kind"]]
    return f"{bound} {what} (part `{c['part']}`)"


def _phase_arms(st: _Study, d: Path) -> list[Arm] | None:
    """The learning phases of every finished run, one arm per part and backend, when a claim
    is on a phase (``phase = j``); each phase's suitable set is its claims' ``suitable``."""
    phased = [c for c in st.meta.get("claims") or [] if "phase" in c]
    if not phased:
        return None
    sets: dict[str, list] = {}
    for c in phased:
        for part in (c["part"], c["reference"]):
            s = sets.setdefault(part, [])
            s += [None] * (c["phase"] + 1 - len(s))
            if c.get("suitable"):
                s[c["phase"]] = list(c["suitable"])
    return study_arms(d, by="scenario.backend", suitable_of=sets)


def _arm(arms: Sequence[Arm], part: str, backend: str) -> Arm | None:
    return next((a for a in arms if a.part == part and a.value == backend), None)


def _phase_pairs(st: _Study, arms: Sequence[Arm]) -> list[tuple[Arm, Arm]]:
    """The arms the phase claims compare, each pair once, in the claims' order."""
    out: list[tuple[Arm, Arm]] = []
    for c in st.meta.get("claims") or []:
        if "phase" not in c:
            continue
        for b in dict.fromkeys(a.value for a in arms):
            a, r = _arm(arms, c["part"], b), _arm(arms, c["reference"], b)
            if a is not None and r is not None and not any(a is x and r is y for x, y in out):
                out.append((a, r))
    return out


def _phases_section(st: _Study, arms: Sequence[Arm], folder: Path, prefix: str) -> list[str]:
    """The learning phases around the sensor changes (:mod:`.phase_report`): a table per phase,
    the comparisons the claims make, and the figure."""
    pairs = _phase_pairs(st, arms)
    path = phase_figure(arms, folder / f"{prefix}-phases.png", st.meta.get("study") or "study", "scenario.backend",
                        pairs)
    return ["## Learning phases around the sensor changes\n",
            "Phase 0 is the first learning, from uniform p; phase j the learning after the j-th sensor change "
            "(`mmb_lite/study/phase_report.py`). A phase has re-converged at its first cycle after which some "
            "p_k > the stop probability with k in the phase's suitable set (a convergence carried over from before "
            "the change counts when its k is still suitable: nothing had to be re-learnt); cycles count from the "
            "change's own cycle. A phase that ended first (the run's window after the change, its cap, or the next "
            "change) is censored at the cycles it was observed and counted in every Kaplan-Meier median. The "
            "failures are the critic's in the W cycles from the change on (W = `protocol.stop_after_change_cycles`), "
            "per run observed for all of them. \"Old winner\": the instantiation the learner was converged on when "
            "the change came.\n",
            summary_markdown(arms, "scenario.backend", pairs),
            f"![learning phases: Kaplan-Meier curves after each change and the failures]({path.name})\n"]


def _overview_section(st: _Study) -> list[str]:
    """One row per group, when there is more than one part."""
    head = ["part", "backend", "grid", "suitable", *_row_head(True, st.phased),
            "success of the suitable k (pooled)", "success of the other k (pooled)"]
    lines = ["## Overview\n",
             "One row per part, backend and grid point; the sections below give each part's description, "
             "overrides and the success rate of every instantiation.\n",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in st.gs:
        suit = st.suitable_of(g.part)
        cells = _group_cells(g, suit, st.epoch_s, st.phased)
        if not suit:
            cells.insert(3, "–")
            cells += ["–", "–"]
        else:
            others = [k for k in range(1, g.m + 1) if k not in suit]
            cells += [fmt_rate(*g.pooled(suit)), fmt_rate(*g.pooled(others))]
        grid = ", ".join(f"`{k}` = {v}" for k, v in g.grid) or "–"
        lines.append("| " + " | ".join([f"`{g.part}`", f"`{g.backend}`", grid, fmt_set(suit) if suit else "–",
                                        *cells]) + " |")
    return lines + [""]


def _part_section(st: _Study, part: str) -> list[str]:
    """A part's description, its table (a row per backend and grid point), the success rate
    of each instantiation and its failed runs."""
    pg = [g for g in st.gs if g.part == part]
    if not pg:
        return []
    pm = st.parts_meta.get(part, {})
    lines = [f"## Part `{part}` — scenario `{pg[0].rows[0]['scenario']}`\n"]
    if pm.get("description"):
        lines.append(pm["description"].strip() + "\n")
    if pm.get("sets"):
        lines.append("Overrides in every run: " + ", ".join(f"`{s}`" for s in pm["sets"]) + ".\n")
    suit = st.suitable_of(part)
    gk = [k for k, _ in pg[0].grid]
    lines += _table(["backend", *[f"`{k}`" for k in gk], *_row_head(suit, st.phased)],
                    [[f"`{g.backend}`", *[str(v) for _, v in g.grid], *_group_cells(g, suit, st.epoch_s, st.phased)]
                     for g in pg])
    m = max(g.m for g in pg)
    if m:
        lines.append("Success rate of each instantiation, pooled over every evaluation of every seed "
                     "(successes/evaluations = rate [Wilson 95 %]):\n")
        lines += _table(["backend", *[f"`{k}`" for k in gk], *[f"k = {k}" for k in range(1, m + 1)]],
                        [[f"`{g.backend}`", *[str(v) for _, v in g.grid],
                          *[fmt_rate(*g.pooled([k])) for k in range(1, m + 1)]] for g in pg])
    failed = [r for g in pg for r in g.rows if r["status"] != "finished"]
    lines += [f"* failed: `{r['cell']}` — {r.get('error') or 'no error recorded'}" for r in failed[:20]]
    return lines + ([""] if failed else [])


def _figures_section(st: _Study, folder: Path, prefix: str) -> list[str]:
    from . import figures

    figs = figures.draw(st.gs, folder, prefix, st.suitable_of, with_cycles=not st.phased)
    return ["## Figures\n", *[f"![{title}]({path.name})\n" for title, path in figs]] if figs else []


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
            *["| " + " | ".join(r) + " |" for r in rows], ""]


# --------------------------------------------------------------------------- a group's row

def _row_head(suit, phased: bool = False) -> list[str]:
    """The head of a group's columns; ``phased``: the runs' state at their end, and their length
    (the learning phases have their own section)."""
    head = ["seeds", "failed", "converged at the end" if phased else "converged"]
    if suit:
        head.append(("at the end " if phased else "") + ("into the suitable set" if suit is True else f"into {fmt_set(suit)}"))
    return head + ["winners at the end" if phased else "winners",
                   "cycles run: median (range)" if phased else
                   "cycles to convergence: Kaplan-Meier median [95 %] (range of the converged), censored",
                   "median sim time per run (s)", "median sim time per cycle (s)", "median sim time per epoch (s)",
                   "median wall per run (s)"]


def _group_cells(g: Group, suit, epoch_s: dict[str, list[float]], phased: bool = False) -> list[str]:
    """The cells of a group's row, after its backend and grid columns (see _row_head)."""
    w = g.winners()
    wtxt = ", ".join(f"k{k}: {n}" for k, n in sorted(((k, n) for k, n in w.items() if k is not None)))
    if None in w:
        wtxt += (", " if wtxt else "") + f"none: {w[None]}"
    row = [str(g.n), str(g.n - g.finished), fmt_rate(g.converged, g.n)]
    if suit:
        row.append(fmt_rate(g.into(suit), g.n))
    per_epoch = [v for r in g.rows for v in epoch_s.get(r["cell"], ())]
    ran = [r["cycles"] for r in g.rows if r["status"] == "finished"]
    cycles = (f"{fmt_num(g.median('cycles'))} ({min(ran)}–{max(ran)})" if ran else "–") if phased else \
        fmt_median_cell(g.kaplan_meier(), g.cycles_to_convergence())
    return row + [wtxt, cycles, fmt_num(g.median("sim_time_s")),
                  fmt_num(g.per_cycle_sim_time()), f"{statistics.median(per_epoch):.2f}" if per_epoch else "–",
                  f"{g.median('wall_time_s'):.1f}"]


def _of(c: dict) -> str:
    of = c.get("of", "all")
    if of == "all":
        return "all instantiations"
    if of == "suitable":
        return f"k in {fmt_set(c.get('suitable'))}"
    if of == "unsuitable":
        return f"k not in {fmt_set(c.get('suitable'))}"
    return f"k in {fmt_set(of)}"


# --------------------------------------------------------------------------- provenance

def _machine_list(machines: list) -> str:
    """``vm (2 cores, Intel Xeon)``, joined with "and"."""
    names = [f"{m.get('host')} ({m.get('cpus')} cores, {m.get('cpu')})" for m in machines if isinstance(m, dict)]
    return " and ".join(names) if names else "an unrecorded machine"


def _cells(meta: dict) -> list[dict]:
    """The cells ``study.json`` lists (those that are objects naming their id, part and
    backend; none if it lists none)."""
    cells = meta.get("cells")
    return [c for c in cells if isinstance(c, dict) and all(isinstance(c.get(k), str) for k in ("id", "part", "backend"))
            ] if isinstance(cells, list) else []


def _not_made(meta: dict, results: list[dict]) -> str:
    """``, of the study's 210: 64 not made yet (exp1 on dart 40, exp2 on dart 24)``, or
    nothing when every cell of ``study.json`` has a row in ``results``."""
    cells = _cells(meta)
    have = {r.get("cell") for r in results}
    missing = [c for c in cells if c.get("id") not in have]
    if not missing:
        return ""
    per: dict[tuple, int] = {}
    for c in missing:
        per[(c.get("part"), c.get("backend"))] = per.get((c.get("part"), c.get("backend")), 0) + 1
    which = ", ".join(f"{part} on {backend} {k}" for (part, backend), k in per.items())
    return f", of the study's {len(cells)}: {len(missing)} not made yet ({which})"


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
           f"{n} runs ({failed} failed){_not_made(meta, results)}; the runs' wall times sum to {sum(walls):.0f} s"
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
