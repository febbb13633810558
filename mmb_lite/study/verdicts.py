"""A study file's claims, judged: *holds*, *does not hold*, or *not decided at this n*.

A verdict is decided by an interval or a test, never by a point estimate: 20 of 20 seeds
against "at least 0.9" is not decided (its Wilson interval [0.84, 1.00] holds 0.9), and
the verdict says how many runs would decide it. Two kinds of claim::

    [[study.claims]]                  # one part against a bound
    text = "exp. 1 selects an instantiation that maximises I1"
    part = "exp1"
    kind = "into_suitable"            # or "converged", or "success_rate" (with of = ...)
    at_least = 0.9                    # or at_most = 0.15

    [[study.claims]]                  # one part against a reference part: "they differ"
    text = "keeping the Motor Map changes how often exp. 1 converges"
    part = "map_kept"
    reference = "default"
    kind = "converged"                # or "into_suitable", or "cycles" (times to convergence)
    equivalence_margin = 0.3          # optional: a rate difference; a hazard ratio > 1 for cycles

**A bound** (:func:`fraction_verdict`): with the Wilson 95 % interval [lo, hi] of the
measured fraction, "at least b" *holds* when lo >= b, *does not hold* when hi < b, and is
*not decided* otherwise ("at most b": hi <= b, lo > b). An undecided verdict gives the
smallest n at which the Wilson interval of the observed rate, were it to stay the same,
would leave b on one side: n >= z^2 b (1 - b) / (rate - b)^2
(:func:`~.stats.runs_to_decide`). For a success rate pooled over evaluations that n counts
evaluations, and is also given in runs at the observed evaluations per run.

**A difference** (:func:`compare`): fractions of runs by Fisher's exact test with
Newcombe's interval of the difference; times to convergence by the log-rank test, censored
at the cap, with Peto's hazard ratio (:mod:`.survival`). Every comparison in one report
is one family: its p-values are Holm-adjusted over all of them. The claim *holds* when the
adjusted p < 0.05; it *does not hold* only if the study file declares an
``equivalence_margin`` and the 95 % interval of the difference lies inside it (within
+-margin, or the hazard ratio's within [1/margin, margin]); otherwise the difference is
*not detected at this n*, and the verdict gives the smallest effect the study could have
detected with 80 % power at alpha 0.05: for rates, from the exact power of Fisher's test
at the reference part's rate (:func:`~.stats.detectable_difference`); for times,
Schoenfeld's hazard ratio from the convergences observed
(:func:`~.survival.detectable_hazard_ratio`). (Power is for one test at 0.05, before
Holm's adjustment, so it is the most the study could detect.)

**A difference after a sensor change** (a claim with ``phase = j``, judged on the runs'
learning phases, :mod:`.phase_report`): the fraction of runs re-converged into the phase's
suitable set (Fisher, as above), the cycles to it (log-rank, censored where a phase ended
first), or the critic's failures in the runs' observation window after the change
(:func:`compare_means`: the difference of the mean failures per run with its bootstrap
95 % interval, the permutation test, the smallest difference detectable with 80 % power by
the normal approximation; an ``equivalence_margin`` in failures per run). They join the
report's Holm family like every other comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

from .groups import Group
from .stats import (Z95, bootstrap_mean_difference, claim_side, detectable_difference, detectable_mean_difference,
                    fisher_exact, holm, newcombe, permutation_mean_difference, runs_to_decide, wilson)
from .survival import detectable_hazard_ratio, kaplan_meier, logrank
from .wording import fmt_median, fmt_p, fmt_rate

HOLDS, FAILS, UNDECIDED = "holds", "does not hold", "not decided"
ALPHA = 0.05
POWER = 0.8


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict on one backend: ``state`` is :data:`HOLDS`, :data:`FAILS` or
    :data:`UNDECIDED`; ``label`` says it in the report ("not decided at n = 20", "not
    detected at n = 10 vs 10"); ``measured`` the numbers it rests on; ``note`` what would
    decide it, or the smallest effect the study could detect."""

    state: str
    label: str
    measured: str
    note: str = ""
    p: float = math.nan               # a comparison's own p-value
    p_adjusted: float = math.nan      # ... Holm-adjusted over the report's comparisons

    def markdown(self) -> str:
        return f"{self.measured} **{self.label}**" + (f" ({self.note})" if self.note else "")

    def plain(self) -> str:
        return f"{self.measured} {self.label}" + (f" ({self.note})" if self.note else "")


# --------------------------------------------------------------------------- what a claim measures

def claim_value(claim: Mapping, g: Group) -> tuple[int, int]:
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


def _pooled(claim: Mapping, gs: Sequence[Group]) -> tuple[int, int]:
    return sum(claim_value(claim, g)[0] for g in gs), sum(claim_value(claim, g)[1] for g in gs)


def _times(gs: Sequence[Group]) -> tuple[list[int], list[bool]]:
    t: list[int] = []
    e: list[bool] = []
    for g in gs:
        gt, ge = g.times()
        t += gt
        e += ge
    return t, e


# --------------------------------------------------------------------------- a bound

def fraction_verdict(claim: Mapping, s: int, n: int, runs: int | None = None) -> Verdict | None:
    """The verdict of a claim "rate >= at_least" (or "<= at_most") measured as s of n.
    ``runs`` (the runs behind n pooled evaluations) turns the n that would decide it into runs."""
    if n <= 0:
        return None
    at_least = "at_least" in claim
    bound = claim["at_least"] if at_least else claim["at_most"]
    side = claim_side(*wilson(s, n), bound, at_least)
    if side:
        return Verdict(HOLDS if side > 0 else FAILS, HOLDS if side > 0 else FAILS, fmt_rate(s, n))
    rate = s / n
    need = runs_to_decide(rate, bound, at_least)
    unit = "runs" if runs is None else "evaluations"
    if need is None:
        note = f"the rate is the bound {bound:g} itself: no n decides it"
    else:
        note = f"decided from n = {need} {unit} if the rate stays {rate:.2f}"
        if runs:
            note += f", about {math.ceil(need * runs / n)} runs at {n / runs:.1f} evaluations per run"
    return Verdict(UNDECIDED, f"not decided at n = {n}", fmt_rate(s, n), note)


# --------------------------------------------------------------------------- a difference

@dataclass(frozen=True)
class Comparison:
    """One part against its reference part, before Holm's adjustment of the family."""

    claim: Mapping
    measured: str
    p: float
    effect: tuple[float, float, float]     # the difference of rates, or the hazard ratio, with its 95 % interval
    sizes: str                             # "10 vs 10"
    detectable: str                        # the smallest effect detectable with 80 % power

    def verdict(self, p_adjusted: float, family: int) -> Verdict:
        c = self.claim
        measured = f"{self.measured}; p = {fmt_p(self.p)}, Holm-adjusted {fmt_p(p_adjusted)} (of {family})"
        margin = c.get("equivalence_margin")
        _, lo, hi = self.effect
        if c["kind"] == "cycles":
            inside = margin is not None and 1 / margin < lo and hi < margin
            within = f"the hazard ratio's interval lies inside [{1 / margin:.2f}, {margin:g}]" if margin else ""
        else:
            inside = margin is not None and -margin < lo and hi < margin
            within = f"the difference's interval lies inside ±{margin:g}" if margin else ""
        if math.isnan(self.p):
            return Verdict(UNDECIDED, f"not detected at n = {self.sizes}", measured, self.detectable,
                           self.p, p_adjusted)
        if p_adjusted < ALPHA:
            return Verdict(HOLDS, HOLDS, measured, within if inside else "", self.p, p_adjusted)
        if inside:
            return Verdict(FAILS, FAILS, measured, within, self.p, p_adjusted)
        note = self.detectable + (f"; not inside the equivalence margin {margin:g} either" if margin else "")
        return Verdict(UNDECIDED, f"not detected at n = {self.sizes}", measured, note, self.p, p_adjusted)


def compare(claim: Mapping, mine: Sequence[Group], ref: Sequence[Group]) -> Comparison:
    """The claim's part (groups ``mine``) against its reference part (``ref``), one backend."""
    if claim["kind"] == "cycles":
        return compare_times(claim, *_times(mine), *_times(ref))
    return compare_counts(claim, *_pooled(claim, mine), *_pooled(claim, ref))


def compare_counts(claim: Mapping, s1: int, n1: int, s0: int, n0: int) -> Comparison:
    """s1 of n1 against the reference's s0 of n0: Fisher's exact test, Newcombe's interval of
    the difference, the smallest difference detectable with 80 % power."""
    d, lo, hi = newcombe(s1, n1, s0, n0)
    if n1 == 0 or n0 == 0:
        return Comparison(claim, f"{fmt_rate(s1, n1)} vs {fmt_rate(s0, n0)}", math.nan, (d, lo, hi),
                          f"{n1} vs {n0}", "no runs to compare")
    down, up = detectable_difference(n1, n0, s0 / n0, POWER, ALPHA)
    p0 = s0 / n0
    ways = [f"{sign * v:+.2f} (to {p0 + sign * v:.2f})" for sign, v in ((-1, down), (1, up)) if v is not None]
    detectable = (f"80 % power (Fisher, α = {ALPHA:g}) only for a difference as large as {' or '.join(ways)} "
                  f"from the reference's {p0:.2f}" if ways else
                  f"no difference from the reference's {p0:.2f} is detected with 80 % power at this n")
    measured = (f"{fmt_rate(s1, n1)} vs {fmt_rate(s0, n0)}: difference {d:+.2f} [{lo:+.2f}, {hi:+.2f}], Fisher")
    return Comparison(claim, measured, fisher_exact(s1, n1, s0, n0), (d, lo, hi), f"{n1} vs {n0}", detectable)


def compare_times(claim: Mapping, t1, e1, t0, e0) -> Comparison:
    """Times to (re-)convergence ``t1`` (converged ``e1``, else censored there) against the
    reference's: the log-rank test, Peto's hazard ratio, Schoenfeld's detectable ratio."""
    lr = logrank(t1, e1, t0, e0)
    hr, lo, hi = lr.hazard_ratio
    events = sum(e1) + sum(e0)
    measured = (f"{fmt_median(kaplan_meier(t1, e1))} vs {fmt_median(kaplan_meier(t0, e0))}: "
                + (f"hazard ratio {hr:.2f} [{lo:.2f}, {hi:.2f}], log-rank" if lr else "log-rank"))
    share = len(t1) / (len(t1) + len(t0)) if t1 or t0 else 0.5
    h = detectable_hazard_ratio(events, share)
    detectable = (f"80 % power only for a hazard ratio of {h:.1f} or 1/{h:.1f} (Schoenfeld, {events} convergences)"
                  if lr else "no run of either part converged: nothing to compare")
    return Comparison(claim, measured, lr.p, (hr, lo, hi), f"{len(t1)} vs {len(t0)}", detectable)


def compare_means(claim: Mapping, a: Sequence[float], b: Sequence[float], what: str = "failures") -> Comparison:
    """Counts per run ``a`` (the failures in a window of cycles, say) against the reference's
    ``b``: the difference of the means with its percentile-bootstrap 95 % interval, the
    permutation test, and the smallest difference detectable with 80 % power (normal
    approximation from the two groups' spreads)."""
    d, lo, hi = bootstrap_mean_difference(a, b)
    p = permutation_mean_difference(a, b)
    least = detectable_mean_difference(a, b, ALPHA, POWER)
    mean = lambda v: f"{sum(v) / len(v):.2f}" if v else "–"          # noqa: E731
    measured = (f"mean {what} per run {mean(a)} (n = {len(a)}) vs {mean(b)} (n = {len(b)}): difference "
                + (f"{d:+.2f} [{lo:+.2f}, {hi:+.2f}], permutation test" if a and b else "–"))
    detectable = ("too few runs to compare" if least != least else
                  "the counts do not vary in either part: no power to speak of" if least == 0 else
                  f"80 % power only for a difference of ±{least:.2f} {what} per run (normal approximation)")
    return Comparison(claim, measured, p, (d, lo, hi), f"{len(a)} vs {len(b)}", detectable)


# --------------------------------------------------------------------------- every claim of a report

def judge(claims: Sequence[Mapping], gs: Sequence[Group], backends: Sequence[str],
          phased: Callable[[Mapping, str], Comparison | None] | None = None) -> list[dict[str, Verdict]]:
    """Per claim, its verdict on each backend where its part (and reference) ran; every
    comparison of the report is one family for Holm's adjustment. A claim on a learning
    phase (``phase``) is compared by ``phased(claim, backend)``
    (:func:`mmb_lite.study.phase_report.phase_comparison`), None where a part did not run."""
    out: list[dict[str, Verdict]] = [{} for _ in claims]
    family: list[tuple[int, str, Comparison]] = []
    for i, c in enumerate(claims):
        for b in backends:
            if "phase" in c:
                cmp = phased(c, b) if phased is not None else None
                if cmp is not None:
                    family.append((i, b, cmp))
                continue
            mine = [g for g in gs if g.part == c["part"] and g.backend == b]
            if not mine:
                continue
            if "reference" in c:
                ref = [g for g in gs if g.part == c["reference"] and g.backend == b]
                if ref:
                    family.append((i, b, compare(c, mine, ref)))
                continue
            s, n = _pooled(c, mine)
            runs = sum(g.n for g in mine) if c["kind"] == "success_rate" else None
            v = fraction_verdict(c, s, n, runs)
            if v is not None:
                out[i][b] = v
    adjusted = holm([cmp.p for _, _, cmp in family])
    tested = sum(not math.isnan(cmp.p) for _, _, cmp in family)
    for (i, b, cmp), p in zip(family, adjusted):
        out[i][b] = cmp.verdict(p, tested)
    return out


def method_note(claims: Sequence[Mapping]) -> str:
    """The paragraph under a report's claims table: how its verdicts were computed."""
    txt = ("A claim with a bound **holds** when the Wilson 95 % interval of its fraction lies on the bound's side "
           "(at or above an *at least*, at or below an *at most*), **does not hold** when it lies strictly on the "
           "other side, and is **not decided** at this n otherwise; then the n that would decide it is the smallest "
           f"at which the Wilson interval of the observed rate, unchanged, would clear the bound (n >= {Z95:.2f}^2 "
           "b (1 - b) / (rate - b)^2; pooled success rates count evaluations).")
    if any("reference" in c for c in claims):
        txt += (" A claim against a reference part says the two differ: fractions of runs by Fisher's exact test "
                "(difference with Newcombe's 95 % interval), cycles to convergence by the log-rank test with runs "
                "that did not converge censored at their cap (Peto's hazard ratio, > 1: converges sooner). "
                "The p-values of every comparison in this report are Holm-adjusted together. It **holds** when the "
                f"adjusted p < {ALPHA:g}; it **does not hold** only when the study file declares an equivalence "
                "margin and the 95 % interval lies inside it; otherwise the difference is **not detected** at this n, "
                "with the smallest difference the study detects with 80 % power at α = 0.05 (exact power of Fisher's "
                "test at the reference's rate; for times Schoenfeld's hazard ratio).")
    if any("phase" in c for c in claims):
        txt += (" A claim after a sensor change (phase j) compares the runs' learning phase after the j-th change: "
                "re-converged into the phase's suitable set (Fisher), cycles to it (log-rank, a phase that ended first "
                "censored where it ended) or the critic's failures in the runs' window after the change (difference of "
                "the mean failures per run, bootstrap 95 % interval, permutation test; the smallest difference detectable "
                "with 80 % power by the normal approximation).")
    return txt + (" Medians of cycles to convergence are Kaplan-Meier medians with their Brookmeyer-Crowley 95 % "
                  "interval (log-log Greenwood), runs that did not converge censored at their last cycle.")

