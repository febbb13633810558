"""Learning phases of a run whose sensors change after convergence (the paper's memory).

A run of a memory scenario (e.g. ``scenarios/memory_sink.toml``) has learning phases
separated by sensor changes: the first from cycle 1, then one from every cycle whose
event carries ``sensor_change``. A phase *re-converges* at the first cycle, from its
change on, after which some p_k > ``stop_probability`` — having been at or below it
at some cycle of the phase (so a convergence carried over from before the change does not
count). For each phase this module reports:

* ``start`` — the cycle of the change (1 for the first phase), ``change`` its description;
* ``converged_cycle``, ``winner`` (k, 1-based) and ``cycles`` = converged_cycle - start + 1,
  the learning cycles the phase took, the change's own cycle included; None if the run
  ended first;
* ``suitable`` — whether the winner is in the phase's suitable set, when one is given;
* ``previous_winner`` and its ``previous_winner_trials`` / ``previous_winner_successes`` in
  this phase (after a change: does the old winner fail?).

Usage::

    python -m mmb_lite.memory RUN_DIR [RUN_DIR ...] [--suitable 2,5,6 1,7,8 2,5,6]
    python -m mmb_lite.memory --study STUDY_DIR --suitable 2,5,6 1,7,8 2,5,6 [--figure PNG]

The first prints one JSON object per run (its phases). The second summarises a study
(``studies/memory.toml``) as a Markdown table, one row per part and
``protocol.after_change``: for each change, the fraction of runs that re-converged into the
phase's suitable set (Wilson 95 %), the median cycles to re-convergence into it with its
bootstrap 95 % interval (a convergence on another instantiation, after which the scenario
moves on, counts as not re-converged), and how the old winner fared; then the median difference continue - restart
with its interval, unpaired and paired by seed. A run that did not re-converge before it ended counts at a lower bound
(the cycles it had, plus one); a median that such a bound may have lowered is marked ``>=``,
and a difference it may have moved is marked as the bound it is (``>=`` when the censored
runs are in the continue arm, ``<=`` when in the restart arm, "no bound" when in both).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .runlog import read_events
from .scenario import load


def phases(events: Sequence[dict], stop_probability: float = 0.9,
           suitable: Sequence[Sequence[int]] | None = None) -> list[dict]:
    """The learning phases of one run's events (see the module docstring)."""
    starts = [(1, None)] + [(e["cycle"], e["sensor_change"]) for e in events if e.get("sensor_change")]
    out = []
    for j, (start, change) in enumerate(starts):
        end = starts[j + 1][0] if j + 1 < len(starts) else None
        left = start == 1
        ph = {"start": start, "change": change, "converged_cycle": None, "winner": None, "cycles": None}
        for e in events:
            if e["cycle"] < start or (end is not None and e["cycle"] >= end):
                continue
            top = max(e["probabilities"])
            if top <= stop_probability:
                left = True
            elif left:
                ph["converged_cycle"] = e["cycle"]
                ph["winner"] = 1 + e["probabilities"].index(top)
                ph["cycles"] = e["cycle"] - start + 1
                break
        previous = out[-1]["winner"] if out else None
        if previous is not None:                  # how the old winner fared after the change
            tried = [e for e in events if e["cycle"] >= start and (end is None or e["cycle"] < end) and e["k"] == previous]
            ph["previous_winner"] = previous
            ph["previous_winner_trials"] = len(tried)
            ph["previous_winner_successes"] = sum(bool(e["success"]) for e in tried)
        if suitable is not None and j < len(suitable):
            ph["suitable"] = None if ph["winner"] is None else ph["winner"] in suitable[j]
        out.append(ph)
    return out


def run_phases(run_dir: str | Path, suitable: Sequence[Sequence[int]] | None = None) -> dict:
    run_dir = Path(run_dir)
    sc = load(run_dir / "scenario.toml")
    events = read_events(run_dir)
    return {"run": str(run_dir), "seed_cycles": len(events), "after_change": sc.protocol.after_change,
            "learner": sc.learner.plugin,
            "phases": phases(events, sc.learner.stop_probability, suitable)}


@dataclass
class Arm:
    """The runs of one part and ``after_change`` value of a memory study."""

    part: str
    after_change: str
    learner: str
    runs: list = field(default_factory=list)        #: run_phases() of each run

    def reached(self, j: int) -> list[dict]:
        """The runs that reached phase ``j`` (0: the first learning, 1: after the change,
        2: after the undo)."""
        return [r for r in self.runs if len(r["phases"]) > j]

    def phase(self, j: int) -> list[dict]:
        """Phase ``j`` of every run that reached it."""
        return [r["phases"][j] for r in self.reached(j)]

    def cycles(self, j: int) -> tuple[list[float], list[bool]]:
        """Cycles to re-convergence *into the phase's suitable set* in phase ``j`` per run
        that reached it, and which are lower bounds (censored): a phase that ended without
        converging, or converged on an instantiation outside its suitable set, counts at the
        cycles it had plus one."""
        vals, cens = [], []
        for r in self.reached(j):
            ph = r["phases"][j]
            if ph["cycles"] is not None and ph.get("suitable") is not False:
                vals.append(float(ph["cycles"]))
                cens.append(False)
            else:
                nxt = r["phases"][j + 1]["start"] if len(r["phases"]) > j + 1 else r["seed_cycles"] + 1
                vals.append(float(nxt - ph["start"] + 1))
                cens.append(True)
        return vals, cens


def study_arms(studydir: str | Path, suitable: Sequence[Sequence[int]]) -> list[Arm]:
    """Read every finished run of a memory study into its :class:`Arm`."""
    from .study.tables import read_table

    studydir = Path(studydir)
    arms: dict[tuple[str, str], Arm] = {}
    for row in read_table(studydir / "results.csv"):
        if row["status"] != "finished":
            continue
        r = run_phases(studydir / row["run_dir"], suitable)
        r["seed"] = row["seed"]
        key = (row["part"], r["after_change"])
        arms.setdefault(key, Arm(row["part"], r["after_change"], r["learner"])).runs.append(r)
    return sorted(arms.values(), key=lambda a: (a.part, a.after_change != "continue"))


def paired_differences(a: Arm, b: Arm, j: int) -> list[float]:
    """Per seed in both arms that reached phase ``j``: cycles in ``a`` minus cycles in ``b``
    (the two arms share a seed's first phase, so the seed pairs them)."""
    ca = {r["seed"]: v for r, v in zip(a.reached(j), a.cycles(j)[0])}
    cb = {r["seed"]: v for r, v in zip(b.reached(j), b.cycles(j)[0])}
    return [ca[s] - cb[s] for s in sorted(set(ca) & set(cb), key=str)]


def paired_censoring(a: Arm, b: Arm, j: int) -> list[tuple[bool, bool]]:
    """Per seed of :func:`paired_differences`: whether its cycles in ``a`` and in ``b`` are
    lower bounds."""
    ca = {r["seed"]: c for r, c in zip(a.reached(j), a.cycles(j)[1])}
    cb = {r["seed"]: c for r, c in zip(b.reached(j), b.cycles(j)[1])}
    return [(ca[s], cb[s]) for s in sorted(set(ca) & set(cb), key=str)]


def _exact(vals: Sequence[float], cens: Sequence[bool]) -> bool:
    """True if no lower bound among ``vals`` can have lowered their median: every censored
    value lies above the value(s) the median is taken from (sorted with censored values
    after exact ones of the same size, it comes after position ``n // 2``). A censored
    value *at* the median could be larger, and so could the median."""
    order = sorted(zip(vals, cens))             # (v, False) before (v, True)
    return all(i > len(order) // 2 for i, (_, c) in enumerate(order) if c)


def _median_text(vals: Sequence[float], cens: Sequence[bool]) -> str:
    from .study.stats import bootstrap_median

    if not vals:
        return "—"
    m, lo, hi = bootstrap_median(vals)
    return f"{'' if _exact(vals, cens) else '>= '}{m:g} [{lo:g}, {hi:g}]"


def _bound(raises: bool, lowers: bool) -> str:
    """The mark of a difference continue - restart computed with lower bounds in it: a
    censored continue run can only raise it (``>=``), a censored restart run only lower it
    (``<=``); both at once leave no bound."""
    return {(False, False): "", (True, False): ">= ", (False, True): "<= "}.get((raises, lowers), "")


def _difference_text(d: float, lo: float, hi: float, raises: bool, lowers: bool) -> str:
    if d != d:
        return "—"
    if raises and lowers:
        return f"{d:+g} [{lo:+g}, {hi:+g}] (censored both ways: no bound)"
    return f"{_bound(raises, lowers)}{d:+g} [{lo:+g}, {hi:+g}]"


def summary_markdown(arms: Sequence[Arm]) -> str:
    """The study's table (see the module docstring) as Markdown."""
    from .study.report import fmt_rate
    from .study.stats import bootstrap_median, bootstrap_median_difference

    lines = ["| automaton | after a change | runs | first phase converged | "
             "first phase: cycles, median [95 %] | change: re-converged into the new suitable set | change: cycles to it, median [95 %] | "
             "change: old winner's success after it | undo: re-converged | undo: cycles to it, median [95 %] | "
             "undo: the first winner re-found |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for a in arms:
        first = [r["phases"][0] for r in a.runs]
        cells = [a.part, a.after_change, str(len(a.runs)), fmt_rate(sum(p.get("suitable") is True for p in first), len(first)),
                 _median_text(*a.cycles(0))]
        for j in (1, 2):
            ph = a.phase(j)
            cells.append(fmt_rate(sum(p.get("suitable") is True for p in ph), len(ph)))
            cells.append(_median_text(*a.cycles(j)))
            if j == 1:
                s = sum(p.get("previous_winner_successes", 0) for p in ph)
                n = sum(p.get("previous_winner_trials", 0) for p in ph)
                cells.append(fmt_rate(s, n) + f" ({n} trials)" if n else "—")
            else:
                refound = [r for r in a.reached(2) if r["phases"][2]["winner"] is not None]
                same = sum(r["phases"][2]["winner"] == r["phases"][0]["winner"] for r in refound)
                cells.append(fmt_rate(same, len(refound)))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "| automaton | median difference continue - restart, change [95 %] | the same, undo [95 %] | "
              "paired by seed: median of the differences, change [95 %] | the same, undo [95 %] |",
              "|---|---|---|---|---|"]
    for part in dict.fromkeys(a.part for a in arms):
        by = {a.after_change: a for a in arms if a.part == part}
        if set(by) != {"continue", "restart"}:
            continue
        out = [part]
        c, r = by["continue"], by["restart"]
        for j in (1, 2):
            d, lo, hi = bootstrap_median_difference(c.cycles(j)[0], r.cycles(j)[0])
            out.append(_difference_text(d, lo, hi, not _exact(*c.cycles(j)), not _exact(*r.cycles(j))))
        for j in (1, 2):
            d, lo, hi = bootstrap_median(paired_differences(c, r, j))
            kinds = paired_censoring(c, r, j)
            # a censored continue run can only raise its difference, a censored restart run
            # only lower it, a pair censored in both arms either: then there is no bound
            out.append(_difference_text(d, lo, hi, any(a for a, _ in kinds), any(b for _, b in kinds)))
        lines.append("| " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def figure(arms: Sequence[Arm], path: str | Path) -> Path:
    """Cycles to re-convergence per run, after the change and after the undo, per arm;
    open markers are runs that had not re-converged when they ended (lower bounds)."""
    import numpy as np
    from matplotlib.lines import Line2D

    from .viz.canvas import new_figure, save_figure

    fig = new_figure(figsize=(13, 4.2), layout="constrained")
    axes = fig.subplots(1, 3, sharey=True)
    colors = {"continue": "#2166ac", "restart": "#b2182b"}
    titles = ("first learning (from uniform p)", "after the change (I1 inverted)", "after the undo (I1 repaired)")
    for ax, j, title in zip(axes, (0, 1, 2), titles):
        ticks = []
        for i, a in enumerate(arms):
            vals, cens = a.cycles(j)
            x = i + np.linspace(-0.2, 0.2, len(vals)) if len(vals) > 1 else np.full(len(vals), float(i))
            v, c = np.array(vals), np.array(cens, dtype=bool)
            color = colors.get(a.after_change, "k")
            ax.plot(x[~c], v[~c], "o", color=color, ms=4, alpha=0.8)
            ax.plot(x[c], v[c], "o", mfc="none", color=color, ms=5)
            if len(v):
                ax.hlines(np.median(v), i - 0.3, i + 0.3, color="k", lw=1.5)
            ticks.append(f"{a.part}\n{a.after_change}\nn = {len(v)}")
        ax.set_xticks(range(len(arms)), ticks, fontsize=8)
        ax.set_xlim(-0.6, len(arms) - 0.4)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", lw=0.3)
    top = max([v for a in arms for j in (0, 1, 2) for v in a.cycles(j)[0]] or [1.0])
    axes[0].set_ylim(0, 1.05 * top)     # after every panel is drawn: set_ylim stops the shared autoscale
    axes[0].set_ylabel("learning cycles to (re-)convergence")
    handles = [Line2D([], [], ls="", marker="o", color=c, label=f"after_change = {k}") for k, c in colors.items()]
    handles += [Line2D([], [], ls="", marker="o", mfc="none", color="k", label="not re-converged into the suitable set (lower bound)"),
                Line2D([], [], color="k", lw=1.5, label="median")]
    fig.legend(handles=handles, fontsize=8, loc="outside lower center", ncol=4)
    fig.suptitle("memory study (scenarios/memory_sink.toml): learning cycles per run, counted from the change's own cycle",
                 fontsize=10)
    save_figure(fig, Path(path), dpi=100)
    return Path(path)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mmb_lite.memory", description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", help="run directories")
    ap.add_argument("--study", default=None, help="a memory study's directory: print its Markdown summary")
    ap.add_argument("--figure", default=None, help="with --study: also write this figure (PNG)")
    ap.add_argument("--suitable", nargs="*", default=None,
                    help="suitable set of each phase, e.g. 2,5,6 1,7,8 2,5,6")
    args = ap.parse_args(argv)
    suitable = None if args.suitable is None else [[int(k) for k in s.split(",")] for s in args.suitable]
    if args.study:
        if suitable is None:
            ap.error("--study needs --suitable (one set per phase)")
        arms = study_arms(args.study, suitable)
        print(summary_markdown(arms), end="")
        if args.figure:
            print(f"\nwrote {figure(arms, args.figure)}")
        return 0
    if not args.runs:
        ap.error("give run directories or --study")
    for r in args.runs:
        print(json.dumps(run_phases(r, suitable)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
