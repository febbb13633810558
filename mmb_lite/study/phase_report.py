"""The learning phases of a study's runs compared: arms side by side, a table and a figure.

The finished runs of a study are grouped into *arms*, one per part and value of a
scenario key (``by``, default ``protocol.after_change``: the memory study's ``continue``
against ``restart``), and their phases (:mod:`mmb_lite.study.phases`) are compared phase
by phase — phase 0 the first learning, phase j the learning after the j-th change:

* the fraction of runs that (re-)converged, into the phase's suitable set when sets are
  given (Wilson 95 %), and the median cycles to it with its bootstrap 95 % interval;
* after a change, how the old winner fared (its successes in its trials after the change);
  from the second change on, how often the first phase's winner was found again;
* for a part with two arms a and b: the median difference a - b of the cycles, unpaired,
  and the median of the differences paired by run (backend and seed: both arms of a seed
  share its first phase when they differ only from the change on).

**Censoring.** A phase that ended without converging — or that converged on an
instantiation outside its suitable set, after which the scenario moves on — is never
dropped: it counts at a lower bound, the cycles it had plus one. A median that such a bound
may have lowered is marked ``>=`` (:func:`median_is_exact`). A difference a - b computed
with bounds in it is marked as the bound it is: censored runs of arm a can only raise it
(``>=``), censored runs of arm b only lower it (``<=``); with censored runs in both arms
it has no bound, and says so (for the paired differences: censored pairs on both sides,
or one pair censored in both arms).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..errors import ScenarioError
from .phases import Phase, RunPhases, run_phases


@dataclass
class Arm:
    """The runs of one part and one value of the compared key."""

    part: str
    value: str
    runs: list[RunPhases] = field(default_factory=list)

    def reached(self, j: int) -> list[RunPhases]:
        """The runs that reached phase ``j``."""
        return [r for r in self.runs if len(r.phases) > j]

    def phase(self, j: int) -> list[Phase]:
        """Phase ``j`` of every run that reached it."""
        return [r.phases[j] for r in self.reached(j)]

    def cycles(self, j: int) -> tuple[list[float], list[bool]]:
        """Cycles to (re-)convergence *into the phase's suitable set* in phase ``j`` per run
        that reached it, and which of them are lower bounds (censored): a phase that ended
        without converging, or converged outside its suitable set, counts at the cycles it
        had plus one."""
        vals, cens = [], []
        for ph in self.phase(j):
            outside = ph.suitable is False
            vals.append(float(ph.end - ph.start + 2 if outside else ph.cycles))
            cens.append(outside or ph.censored)
        return vals, cens


def _hit(ph: Phase) -> bool:
    """The phase converged (into its suitable set, when one was given)."""
    return not ph.censored and ph.suitable is not False


def scenario_value(scenario: dict[str, Any], key: str) -> str:
    """The value of the dotted ``key`` (``protocol.after_change``, ``sensors.0.noise_std``)
    in a resolved scenario, as text."""
    v: Any = scenario
    for part in key.split("."):
        try:
            v = v[int(part)] if isinstance(v, list) else v[part]
        except (KeyError, IndexError, ValueError, TypeError):
            raise ScenarioError("--by", key, "not a key of the study's scenarios") from None
    return v if isinstance(v, str) else json.dumps(v)


def study_arms(studydir: str | Path, suitable: Sequence[Sequence[int]] | None = None,
               by: str = "protocol.after_change") -> list[Arm]:
    """Every finished run of the study at ``studydir`` in its :class:`Arm`: by part, and
    within a part by the value of ``by`` in the order the study's table lists them."""
    from .tables import read_table

    studydir = Path(studydir)
    arms: dict[tuple[str, str], Arm] = {}
    for row in read_table(studydir / "results.csv"):
        if row["status"] != "finished":
            continue
        r = run_phases(studydir / row["run_dir"], suitable)
        value = scenario_value(r.scenario, by)
        arms.setdefault((row["part"], value), Arm(row["part"], value)).runs.append(r)
    return sorted(arms.values(), key=lambda a: a.part)


def _pairs(a: Arm, b: Arm, j: int) -> list[tuple[tuple[float, bool], tuple[float, bool]]]:
    """Per run (backend, seed) in both arms that reached phase ``j``: its (cycles, censored)
    in ``a`` and in ``b``."""
    def by_run(arm: Arm) -> dict:
        vals, cens = arm.cycles(j)
        return {(r.scenario["scenario"]["backend"], r.seed): (v, c) for r, v, c in zip(arm.reached(j), vals, cens)}
    ca, cb = by_run(a), by_run(b)
    return [(ca[s], cb[s]) for s in sorted(set(ca) & set(cb), key=lambda s: (s[0], str(s[1])))]


def paired_differences(a: Arm, b: Arm, j: int) -> list[float]:
    """Per run in both arms that reached phase ``j``: cycles in ``a`` minus cycles in ``b``."""
    return [x - y for (x, _), (y, _) in _pairs(a, b, j)]


def paired_censoring(a: Arm, b: Arm, j: int) -> list[tuple[bool, bool]]:
    """Per pair of :func:`paired_differences`: whether its cycles in ``a`` and in ``b`` are
    lower bounds."""
    return [(x, y) for (_, x), (_, y) in _pairs(a, b, j)]


def median_is_exact(vals: Sequence[float], cens: Sequence[bool]) -> bool:
    """True if no lower bound among ``vals`` can have lowered their median: every censored
    value lies above the value(s) the median is taken from (sorted with censored values
    after exact ones of the same size, it comes after position ``n // 2``). A censored
    value *at* the median could be larger, and so could the median."""
    order = sorted(zip(vals, cens))             # (v, False) before (v, True)
    return all(i > len(order) // 2 for i, (_, c) in enumerate(order) if c)


def _median_text(vals: Sequence[float], cens: Sequence[bool]) -> str:
    from .stats import bootstrap_median

    if not vals:
        return "—"
    m, lo, hi = bootstrap_median(vals)
    return f"{'' if median_is_exact(vals, cens) else '>= '}{m:g} [{lo:g}, {hi:g}]"


def _difference_text(d: float, lo: float, hi: float, raises: bool, lowers: bool) -> str:
    """A difference a - b with its interval, marked by the lower bounds in it: ``raises``
    (censored runs in a), ``lowers`` (in b)."""
    if d != d:
        return "—"
    if raises and lowers:
        return f"{d:+g} [{lo:+g}, {hi:+g}] (censored both ways: no bound)"
    mark = ">= " if raises else "<= " if lowers else ""
    return f"{mark}{d:+g} [{lo:+g}, {hi:+g}]"


def phase_labels(arms: Sequence[Arm]) -> list[str]:
    """A name per phase: "first phase", then what changed ("I1 begin"), or "change j" when
    the runs' changes differ."""
    n = max([len(r.phases) for a in arms for r in a.runs] or [1])
    labels = ["first phase"]
    for j in range(1, n):
        seen = {" + ".join(p.change or ()) for a in arms for p in a.phase(j)}
        labels.append(seen.pop() if len(seen) == 1 else f"change {j}")
    return labels


def summary_markdown(arms: Sequence[Arm], by: str = "protocol.after_change") -> str:
    """The study's tables (see the module docstring) as Markdown."""
    from .report import fmt_rate
    from .stats import bootstrap_median, bootstrap_median_difference

    labels = phase_labels(arms)
    head = ["part", by, "runs", "first phase converged", "first phase: cycles, median [95 %]"]
    for j, name in enumerate(labels[1:], start=1):
        head += [f"{name}: re-converged", f"{name}: cycles to it, median [95 %]", f"{name}: old winner's success after it"]
        head += [f"{name}: the first winner re-found"] if j >= 2 else []
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in arms:
        cells = [a.part, a.value, str(len(a.runs))]
        for j in range(len(labels)):
            ph = a.phase(j)
            cells += [fmt_rate(sum(_hit(p) for p in ph), len(ph)), _median_text(*a.cycles(j))]
            if j >= 1:
                s, n = sum(p.previous_winner_successes for p in ph), sum(p.previous_winner_trials for p in ph)
                cells.append(fmt_rate(s, n) + f" ({n} trials)" if n else "—")
            if j >= 2:
                refound = [r for r in a.reached(j) if r.phases[j].winner is not None]
                cells.append(fmt_rate(sum(r.phases[j].winner == r.phases[0].winner for r in refound), len(refound)))
        lines.append("| " + " | ".join(cells) + " |")
    pairs: dict[tuple[str, str], list[tuple[Arm, Arm]]] = {}
    for part in dict.fromkeys(a.part for a in arms):
        mine = [a for a in arms if a.part == part]
        if len(mine) == 2 and len(labels) > 1:
            pairs.setdefault((mine[0].value, mine[1].value), []).append((mine[0], mine[1]))
    later = range(1, len(labels))
    for (va, vb), rows in pairs.items():
        head = ["part"] + [f"median difference {va} - {vb}, {labels[j]} [95 %]" for j in later]
        head += [f"paired by seed: median of the differences, {labels[j]} [95 %]" for j in later]
        lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for a, b in rows:
            out = [a.part]
            for j in later:
                d, lo, hi = bootstrap_median_difference(a.cycles(j)[0], b.cycles(j)[0])
                out.append(_difference_text(d, lo, hi, not median_is_exact(*a.cycles(j)), not median_is_exact(*b.cycles(j))))
            for j in later:
                d, lo, hi = bootstrap_median(paired_differences(a, b, j))
                kinds = paired_censoring(a, b, j)
                out.append(_difference_text(d, lo, hi, any(x for x, _ in kinds), any(y for _, y in kinds)))
            lines.append("| " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def figure(arms: Sequence[Arm], path: str | Path, title: str = "study", by: str = "protocol.after_change") -> Path:
    """Cycles to (re-)convergence per run, one panel per phase, one column of points per
    arm; open markers are lower bounds (censored)."""
    import numpy as np
    from matplotlib.lines import Line2D

    from ..viz.canvas import new_figure, save_figure

    labels = phase_labels(arms)
    fig = new_figure(figsize=(4.3 * len(labels) + 0.1, 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(labels), sharey=True))
    palette = ("#2166ac", "#b2182b", "#1b7837", "#762a83", "#e08214")
    colors = {v: palette[i % len(palette)] for i, v in enumerate(dict.fromkeys(a.value for a in arms))}
    for ax, (j, name) in zip(axes, enumerate(labels)):
        ticks = []
        for i, a in enumerate(arms):
            vals, cens = a.cycles(j)
            x = i + np.linspace(-0.2, 0.2, len(vals)) if len(vals) > 1 else np.full(len(vals), float(i))
            v, c = np.array(vals), np.array(cens, dtype=bool)
            ax.plot(x[~c], v[~c], "o", color=colors[a.value], ms=4, alpha=0.8)
            ax.plot(x[c], v[c], "o", mfc="none", color=colors[a.value], ms=5)
            if len(v):
                ax.hlines(np.median(v), i - 0.3, i + 0.3, color="k", lw=1.5)
            ticks.append(f"{a.part}\n{a.value}\nn = {len(v)}")
        ax.set_xticks(range(len(arms)), ticks, fontsize=8)
        ax.set_xlim(-0.6, len(arms) - 0.4)
        ax.set_title("first learning (from uniform p)" if j == 0 else f"after {name}", fontsize=10)
        ax.grid(axis="y", lw=0.3)
    top = max([v for a in arms for j in range(len(labels)) for v in a.cycles(j)[0]] or [1.0])
    axes[0].set_ylim(0, 1.05 * top)     # after every panel is drawn: set_ylim stops the shared autoscale
    axes[0].set_ylabel("learning cycles to (re-)convergence")
    handles = [Line2D([], [], ls="", marker="o", color=c, label=f"{by} = {k}") for k, c in colors.items()]
    handles += [Line2D([], [], ls="", marker="o", mfc="none", color="k",
                       label="not (re-)converged, or outside the suitable set (lower bound)"),
                Line2D([], [], color="k", lw=1.5, label="median")]
    fig.legend(handles=handles, fontsize=8, loc="outside lower center", ncol=4)
    fig.suptitle(f"{title}: learning cycles per run, counted from the change's own cycle", fontsize=10)
    save_figure(fig, Path(path), dpi=100)
    return Path(path)
