"""The learning phases of a study's runs compared: arms side by side, tables, tests and figures.

The finished runs of a study are grouped into *arms*, one per part and value of a
scenario key (``by``, default ``protocol.after_change``), and their phases
(:mod:`mmb_lite.study.phases`) are compared phase by phase — phase 0 the first learning,
phase j the learning after the j-th change. Per arm and phase:

* the runs that reached the phase, and how often the old winner (the instantiation the
  learner was converged on when the change came) is still in the phase's suitable set;
* the fraction of runs that (re-)converged into the phase's suitable set (Wilson 95 %);
* the cycles to it, a censored quantity: the **Kaplan-Meier median** with its 95 % interval
  (:mod:`.survival`), the range of the runs that re-converged and the runs censored — a
  phase that ended without re-converging into its set (the run's observation window
  ended, or the cap, or the next change came) is censored at the cycles it was observed,
  never dropped and never counted as a time;
* with a fixed observation window after the change (``protocol.stop_after_change_cycles``
  = W of the runs' scenario): the critic's failures in the W cycles from the change on,
  per run (mean with its bootstrap 95 % interval; median and range), the change's cost
  whatever the learner did; only runs observed for all W cycles count;
* how the old winner fared (its successes in its trials after the change) and, from the
  second change on, how often the first phase's winner was found again.

Two arms are compared (:func:`phase_comparison`, also what a study file's claims with
``phase = j`` are judged by in ``mmb-lite report``): the cycles to re-convergence by the
log-rank test with Peto's hazard ratio (> 1: the first arm re-converges sooner), the
fractions by Fisher's exact test with Newcombe's interval, the failures in the window by
the permutation test of the difference of means with its bootstrap interval; each with
the smallest effect the comparison could detect (:mod:`.verdicts`). With suitable sets the
cycles and the failures are compared again within each stratum of the old winner
(:meth:`Arm.by_old_winner`): where it is still suitable a carried-over p has nothing to
re-learn, where it is not the memory must be unlearnt first — an overall difference may
come from one stratum alone.
"""

from __future__ import annotations

import json
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..errors import ScenarioError
from .phases import Phase, RunPhases, run_phases
from .survival import KaplanMeier, kaplan_meier


@dataclass
class Arm:
    """The runs of one part and one value of the compared key."""

    part: str
    value: str
    runs: list[RunPhases] = field(default_factory=list)
    suitable: Sequence[Sequence[int] | None] | None = None     #: each phase's suitable set, if known

    def reached(self, j: int) -> list[RunPhases]:
        """The runs that reached phase ``j``."""
        return [r for r in self.runs if len(r.phases) > j]

    def phase(self, j: int) -> list[Phase]:
        """Phase ``j`` of every run that reached it."""
        return [r.phases[j] for r in self.reached(j)]

    def times(self, j: int) -> tuple[list[int], list[bool]]:
        """Per run that reached phase ``j``: its cycles to (re-)convergence and whether it
        (re-)converged then (False: censored there, the cycles it was observed)."""
        ph = self.phase(j)
        return [p.cycles for p in ph], [not p.censored for p in ph]

    def kaplan_meier(self, j: int) -> KaplanMeier:
        return kaplan_meier(*self.times(j))

    @property
    def window(self) -> int:
        """The runs' observation window after the change (0: none), if they share one."""
        ws = {r.scenario["protocol"].get("stop_after_change_cycles", 0) for r in self.runs}
        return ws.pop() if len(ws) == 1 else 0

    def failures(self, j: int) -> list[int]:
        """The failures in the window's cycles from change ``j`` on, per run observed for all of them."""
        w = self.window
        return [p.failures(w) for p in self.phase(j) if len(p.outcomes) >= w] if w and j >= 1 else []

    def old_winner_suitable(self, j: int) -> tuple[int, int]:
        """(runs whose old winner is in phase j's suitable set, runs with an old winner)."""
        sj = self.suitable[j] if self.suitable and j < len(self.suitable) else None
        if sj is None:
            return (0, 0)
        olds = [p.previous_winner for p in self.phase(j) if p.previous_winner is not None]
        return (sum(k in sj for k in olds), len(olds))

    def by_old_winner(self, j: int) -> tuple[Arm, Arm] | None:
        """The runs that reached phase ``j`` split by their old winner: (those whose old
        winner is in the phase's suitable set — nothing had to be re-learnt —, those whose
        old winner is not), each an :class:`Arm` of the same part and value; runs with no old
        winner are in neither. None without a suitable set for phase ``j``."""
        sj = self.suitable[j] if self.suitable and j < len(self.suitable) else None
        if sj is None:
            return None
        olds = [(r, r.phases[j].previous_winner) for r in self.reached(j)]
        return (Arm(self.part, self.value, [r for r, k in olds if k is not None and k in sj], self.suitable),
                Arm(self.part, self.value, [r for r, k in olds if k is not None and k not in sj], self.suitable))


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


def study_arms(studydir: str | Path, suitable: Sequence[Sequence[int] | None] | None = None,
               by: str | None = "protocol.after_change",
               suitable_of: Mapping[str, Sequence[Sequence[int] | None]] | None = None) -> list[Arm]:
    """Every finished run of the study at ``studydir`` in its :class:`Arm`: by part, and
    within a part by the value of ``by`` (None: one arm per part), in the study's order.
    ``suitable``: each phase's suitable set for every part; ``suitable_of``: per part."""
    from .tables import read_table

    studydir = Path(studydir)
    arms: dict[tuple[str, str], Arm] = {}
    for row in read_table(studydir / "results.csv"):
        if row["status"] != "finished":
            continue
        sets = (suitable_of or {}).get(row["part"], suitable)
        r = run_phases(studydir / row["run_dir"], sets)
        value = scenario_value(r.scenario, by) if by else ""
        arms.setdefault((row["part"], value), Arm(row["part"], value, suitable=sets)).runs.append(r)
    return list(arms.values())


# --------------------------------------------------------------------------- comparisons

def phase_comparison(claim: Mapping, a: Arm | None, b: Arm | None):
    """The comparison of arm ``a`` (the claim's part) with ``b`` (its reference) in the claim's
    ``phase``: kind ``cycles`` (log-rank), ``into_suitable`` (Fisher) or ``failures`` (the
    window's failures, permutation test); None if an arm is missing or never reached the phase."""
    from .verdicts import compare_counts, compare_means, compare_times

    j = claim["phase"]
    if a is None or b is None or not a.phase(j) or not b.phase(j):
        return None
    if claim["kind"] == "cycles":
        return compare_times(claim, *a.times(j), *b.times(j))
    if claim["kind"] == "into_suitable":
        ha, hb = a.times(j)[1], b.times(j)[1]
        return compare_counts(claim, sum(ha), len(ha), sum(hb), len(hb))
    if claim["kind"] == "failures":
        return compare_means(claim, a.failures(j), b.failures(j), f"failures in {a.window} cycles")
    raise ValueError(f"a phase claim compares cycles, into_suitable or failures, not {claim['kind']!r}")


def default_pairs(arms: Sequence[Arm]) -> list[tuple[Arm, Arm]]:
    """Arms compared when no claims say which: the two values of ``by`` within a part."""
    out = []
    for part in dict.fromkeys(a.part for a in arms):
        mine = [a for a in arms if a.part == part]
        if len(mine) == 2:
            out.append((mine[0], mine[1]))
    return out


# --------------------------------------------------------------------------- tables

def _fmt_km(arm: Arm, j: int) -> str:
    from .wording import fmt_median_cell

    t, e = arm.times(j)
    return fmt_median_cell(kaplan_meier(t, e), [x for x, done in zip(t, e) if done])


def _fmt_failures(v: Sequence[int]) -> str:
    """``4.10 [3.05, 5.20]; median 4 (0–12)``: the mean with its bootstrap 95 % interval."""
    from .stats import bootstrap_mean

    if not v:
        return "–"
    mean, lo, hi = bootstrap_mean(v)
    return f"{mean:.2f} [{lo:.2f}, {hi:.2f}]; median {statistics.median(v):g} ({min(v)}–{max(v)})"


def phase_labels(arms: Sequence[Arm]) -> list[str]:
    """A name per phase: "first phase", then what changed ("I1 begin"), or "change j" when
    the runs' changes differ."""
    n = max([len(r.phases) for a in arms for r in a.runs] or [1])
    labels = ["first phase"]
    for j in range(1, n):
        seen = {" + ".join(p.change or ()) for a in arms for p in a.phase(j)}
        labels.append(seen.pop() if len(seen) == 1 else f"change {j}")
    return labels


def summary_markdown(arms: Sequence[Arm], by: str = "protocol.after_change",
                     pairs: Sequence[tuple[Arm, Arm]] | None = None) -> str:
    """The phase tables (see the module docstring) as Markdown: one table per phase, a row
    per arm; then, per pair of arms (default :func:`default_pairs`), their comparisons."""
    from .wording import fmt_p, fmt_rate, fmt_set

    n_phases = max([len(r.phases) for a in arms for r in a.runs] or [1])
    lines: list[str] = []
    for j in range(n_phases):
        mine = [a for a in arms if a.phase(j)]
        if not mine:
            continue
        title = "First learning phase (from uniform p)" if j == 0 else f"After change {j}"
        head = ["part"] + ([by] if by else []) + ["runs", "reached it"]
        if j:
            head += ["change", "old winner still suitable", "old winner's success after it"]
        head += ["(re-)converged (into the phase's suitable set, where one is given)",
                 "cycles to it: Kaplan-Meier median [95 %] (range), censored"]
        if j and any(a.window for a in mine):
            head.append("failures in the window's cycles: mean [95 %]; median (range)")
        if j >= 2:
            head.append("the first winner re-found")
        lines += [f"**{title}.**", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for a in mine:
            ph = a.phase(j)
            sets = a.suitable[j] if a.suitable and j < len(a.suitable) else None
            cells = [a.part] + ([a.value] if by else []) + [str(len(a.runs)), str(len(ph))]
            if j:
                changes = sorted({" + ".join(p.change or ()) for p in ph})
                cells.append(", ".join(changes))
                s, n = a.old_winner_suitable(j)
                cells.append(fmt_rate(s, n) if n else "–")
                s, n = sum(p.previous_winner_successes for p in ph), sum(p.previous_winner_trials for p in ph)
                cells.append(f"{fmt_rate(s, n)} ({n} trials)" if n else "–")
            hits = sum(not p.censored for p in ph)
            cells.append(fmt_rate(hits, len(ph)) + (f" into {fmt_set(sets)}" if sets else ""))
            cells.append(_fmt_km(a, j))
            if j and any(x.window for x in mine):
                cells.append(_fmt_failures(a.failures(j)) + (f" (W = {a.window})" if a.window else ""))
            if j >= 2:
                refound = [r for r in a.reached(j) if r.phases[j].winner is not None]
                cells.append(fmt_rate(sum(r.phases[j].winner == r.phases[0].winner for r in refound), len(refound)))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    pairs = default_pairs(arms) if pairs is None else pairs
    rows = []
    for a, b in pairs:
        for j in range(1, n_phases):
            for kind in ("failures", "cycles", "into_suitable"):
                if kind == "failures" and not (a.window and b.window):
                    continue
                cmp = phase_comparison({"kind": kind, "phase": j}, a, b)
                if cmp is not None:
                    rows.append((f"{a.part} {a.value}".strip(), f"{b.part} {b.value}".strip(), j, kind, cmp))
            split_a, split_b = a.by_old_winner(j), b.by_old_winner(j)
            if split_a is None or split_b is None:
                continue
            for stratum, sa, sb in zip(("old winner is still suitable", "old winner is no longer suitable"), split_a, split_b):
                for kind in ("cycles", "failures"):
                    if kind == "failures" and not (a.window and b.window):
                        continue
                    cmp = phase_comparison({"kind": kind, "phase": j}, sa, sb)
                    if cmp is not None:
                        rows.append((f"{a.part} {a.value}".strip(), f"{b.part} {b.value}".strip(), j,
                                     f"{kind}, {stratum}", cmp))
    if rows:
        lines += ["**Comparisons** (each test on its own, unadjusted; a study's claims are Holm-adjusted in its report).",
                  "", "| arm | against | after change | measure | measured | p | the smallest effect detectable |",
                  "|---|---|---|---|---|---|---|"]
        what = {"failures": "failures in the window", "cycles": "cycles to re-convergence",
                "into_suitable": "re-converged into the suitable set"}
        for x, y, j, kind, cmp in rows:
            measure, _, stratum = kind.partition(", ")
            label = what[measure] + (f", runs whose {stratum}" if stratum else "")
            lines.append(f"| {x} | {y} | {j} | {label} | {cmp.measured} | {fmt_p(cmp.p)} | {cmp.detectable} |")
        lines.append("")
    return "\n".join(lines) + ("\n" if lines else "")


# --------------------------------------------------------------------------- figures

def figure(arms: Sequence[Arm], path: str | Path, title: str = "study", by: str = "protocol.after_change",
           pairs: Sequence[tuple[Arm, Arm]] | None = None) -> Path:
    """One panel per pair of arms and change (with no pair, one per change with every arm):
    the Kaplan-Meier curves of the runs not yet re-converged into the phase's suitable set
    against the cycles from the change (| a censored run), and, with an observation window,
    a last panel of every run's failures in it (a dot per run, the arm's mean a bar)."""
    import numpy as np
    from matplotlib.ticker import MaxNLocator

    from ..viz.canvas import new_figure, save_figure

    pairs = default_pairs(arms) if pairs is None else pairs
    n_phases = max([len(r.phases) for a in arms for r in a.runs] or [1])
    panels = [([a, b], j, f"{a.part} vs {b.part}" if a.part != b.part else f"{a.part}: {a.value} vs {b.value}")
              for a, b in pairs for j in range(1, n_phases) if a.phase(j) and b.phase(j)]
    if not panels:                       # nothing paired (yet): every arm that reached a change, per change
        panels = [([a for a in arms if a.phase(j)], j, f"after change {j}") for j in range(1, n_phases)]
    windowed: list[Arm] = []
    for arm in (x for pair in pairs for x in pair) if pairs else arms:
        if arm.window and arm.failures(1) and all(arm is not w for w in windowed):
            windowed.append(arm)
    n = len(panels) + (1 if windowed else 0)
    cols = min(4, max(1, n))
    rows = math.ceil(n / cols) if n else 1
    fig = new_figure(figsize=(max(6.0, 3.6 * cols + 0.4), 3.2 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    palette = ("#2166ac", "#b2182b", "#1b7837", "#762a83", "#e08214", "#35978f")
    for ax, (group, j, name) in zip(axes, panels):
        for i, arm in enumerate(group):
            color = palette[i % len(palette)]
            km = arm.kaplan_meier(j)
            if km.n == 0:
                continue
            end = max([*km.times, *km.censored, 1])
            ax.step([0.0, *km.times, end], [1.0, *km.survival, (km.survival or (1.0,))[-1]], where="post",
                    color=color, lw=1.4, label=f"{arm.part} {arm.value}".strip() + f" (n = {km.n}, {len(km.censored)} censored)")
            if km.censored:
                ax.plot(km.censored, [km.at(c) for c in km.censored], "|", ms=9, color=color)
        ax.axhline(0.5, color="0.6", lw=0.8, ls=":")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlim(left=0)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel(f"cycles from change {j} (its own counted)", fontsize=8)
        ax.set_ylabel("fraction not yet re-converged", fontsize=8)
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
        ax.grid(lw=0.3)
    if windowed:
        ax = axes[len(panels)]
        rng = np.random.Generator(np.random.PCG64(0))      # horizontal jitter only
        for i, arm in enumerate(windowed):
            v = np.asarray(arm.failures(1), dtype=float)
            ax.plot(i + rng.uniform(-0.18, 0.18, v.size), v, "o", ms=3, alpha=0.6,
                    color="#2166ac" if arm.value == "continue" or arm.part.endswith("continue") else "#b2182b")
            ax.hlines(v.mean(), i - 0.3, i + 0.3, color="k", lw=1.6)
        ax.set_xticks(range(len(windowed)), [f"{a.part}\n{a.value}".strip() for a in windowed], fontsize=6, rotation=90)
        ax.set_ylabel(f"failures in the {windowed[0].window} cycles after the change", fontsize=8)
        ax.set_title("the change's cost per run (bar: mean)", fontsize=9)
        ax.set_ylim(bottom=0)
        ax.grid(axis="y", lw=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{title}: re-learning after each change (Kaplan-Meier; |: censored)", fontsize=10)
    save_figure(fig, Path(path), dpi=100)
    return Path(path)
