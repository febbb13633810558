"""How a report writes its numbers: rates with their intervals, Kaplan-Meier medians with
their censored runs, p-values, sets of instantiations. One place, so that a table cell, a
claim's verdict and the line ``mmb-lite report`` prints say a number the same way."""

from __future__ import annotations

import math
from typing import Sequence

from .stats import wilson
from .survival import KaplanMeier


def fmt_rate(s: int, n: int, digits: int = 2) -> str:
    """``s/n = 0.90 [0.70, 0.97]`` (Wilson 95 %)."""
    if n == 0:
        return "–"
    lo, hi = wilson(s, n)
    return f"{s}/{n} = {s / n:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def fmt_num(v: float | None) -> str:
    """An integer as such, else one decimal (none from 100 on); "–" for nothing, "not
    reached" for an infinite median or bound."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if math.isinf(v):
        return "not reached"
    return f"{v:.0f}" if abs(v - round(v)) < 1e-9 or abs(v) >= 100 else f"{v:.1f}"


def fmt_p(p: float) -> str:
    """A p-value: two decimals from 0.1, two significant digits below, ``< 0.001`` below that."""
    if math.isnan(p):
        return "–"
    return "< 0.001" if p < 0.001 else f"{p:.2f}" if p >= 0.1 else f"{p:.2g}"


def fmt_set(ks: Sequence[int] | None) -> str:
    return "{" + ", ".join(str(k) for k in ks or []) + "}"


def fmt_censored(km: KaplanMeier) -> str:
    """``4 of 10 censored at 60`` (``at 40–60`` when the caps differ)."""
    c = km.censored
    if not c:
        return f"0 of {km.n} censored"
    at = fmt_num(c[0]) if c[0] == c[-1] else f"{fmt_num(c[0])}–{fmt_num(c[-1])}"
    return f"{len(c)} of {km.n} censored at {at}"


def fmt_median(km: KaplanMeier) -> str:
    """``median 13 (95 % CI 9–20), 4 of 10 censored at 60`` — the Kaplan-Meier median."""
    if km.n == 0:
        return "no finished run"
    med, lo, hi = km.median
    if math.isinf(med):
        return f"median not reached (95 % CI from {fmt_num(lo)}), {fmt_censored(km)}"
    return f"median {fmt_num(med)} (95 % CI {fmt_num(lo)}–{fmt_num(hi)}), {fmt_censored(km)}"


def fmt_median_cell(km: KaplanMeier, converged: Sequence[float]) -> str:
    """A table cell: ``13 [9, 20] (4–53), 4 of 10 censored at 60`` — the Kaplan-Meier median,
    its 95 % interval, the range of the converged runs and the censored ones."""
    if km.n == 0:
        return "–"
    med, lo, hi = km.median
    rng = f" ({fmt_num(min(converged))}–{fmt_num(max(converged))})" if converged else ""
    return f"{fmt_num(med)} [{fmt_num(lo)}, {fmt_num(hi)}]{rng}, {fmt_censored(km)}"
