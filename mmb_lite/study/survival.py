"""Times to convergence are censored: Kaplan-Meier medians and the log-rank test.

A run that stops at its cycle cap without converging has not converged *yet*: its time to
convergence is only known to exceed the cap. Dropping such runs makes a variant whose slow
seeds hit the cap look fast; counting them at the cap makes every variant look alike.
Survival analysis keeps them as what they are, right-censored observations.

**Kaplan-Meier** (Kaplan & Meier 1958). At each distinct convergence time t_j, with n_j
runs still unconverged and uncensored just before t_j (a run censored at t_j is still at
risk at t_j) and d_j of them converging at t_j,

    S(t) = prod_{t_j <= t} (1 - d_j / n_j)            the fraction not yet converged
    V(t) = sum_{t_j <= t} d_j / (n_j (n_j - d_j))     Greenwood's sum (a term with n_j = d_j is 0)

and the pointwise 95 % band is the log(-log) ("exponential Greenwood") transform,

    S(t) ^ exp(+- z sqrt(V(t)) / log S(t))            (1 where S = 1, 0 where S = 0).

The **median** is the first time at which S(t) <= 1/2 (without censoring, the lower
median of the sample); its 95 % interval is the set of times where 1/2 lies inside the
band — from the first time the band's lower edge reaches 1/2 to the first time its upper
edge does (Brookmeyer & Crowley 1982, here with the log(-log) transform of the Greenwood
variance). This is exactly what lifelines computes as
``median_survival_times(KaplanMeierFitter().fit(t, e).confidence_interval_)``; the test
suite checks the two agree. A median or a bound not reached before the last observation
is ``inf`` ("not reached").

**Log-rank** (Mantel 1966; Peto & Peto 1972). At each distinct convergence time of the two
groups pooled, with n_j at risk (n_1j in the first group) and d_j converging (d_1j),

    E_1 = sum d_j n_1j / n_j,     V = sum d_j (n_1j / n_j)(1 - n_1j / n_j)(n_j - d_j) / (n_j - 1),
    chi^2 = (O_1 - E_1)^2 / V     (1 degree of freedom),

and the one-step hazard ratio exp((O_1 - E_1) / V) with the interval exp((O_1 - E_1) / V
+- z / sqrt(V)) (Peto's estimate; > 1: the first group converges sooner). The smallest
hazard ratio such a study detects with 80 % power at alpha 0.05 is Schoenfeld's (1983),

    HR = exp((z_{1-alpha/2} + z_{0.8}) / sqrt(D pi (1 - pi))),

with D the convergences observed in both groups and pi the first group's share of runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

from .stats import Z80, Z95


@dataclass(frozen=True)
class KaplanMeier:
    """The Kaplan-Meier estimate at each distinct convergence time (tuples of one length).

    Build it with :func:`kaplan_meier`; read :attr:`median` and :meth:`at` rather than the
    tuples, which hold only the times where the estimate steps."""

    times: tuple[float, ...]          # distinct times at which some run converged
    at_risk: tuple[int, ...]          # n_j
    events: tuple[int, ...]           # d_j
    survival: tuple[float, ...]       # S(t_j), computed exactly (fractions) then rounded
    lower: tuple[float, ...]          # the band's lower edge at t_j
    upper: tuple[float, ...]
    n: int                            # runs
    censored: tuple[float, ...]       # the censoring times, sorted

    def at(self, t: float) -> float:
        """S(t): the fraction of runs not yet converged after time t."""
        s = 1.0
        for tj, sj in zip(self.times, self.survival):
            if tj > t:
                break
            s = sj
        return s

    @property
    def median(self) -> tuple[float, float, float]:
        """(median, low, high), each ``inf`` if not reached; nan for no runs."""
        if self.n == 0:
            return (math.nan, math.nan, math.nan)
        return (_first_at_or_below(self.times, self.survival), _first_at_or_below(self.times, self.lower),
                _first_at_or_below(self.times, self.upper))


def _first_at_or_below(times: Sequence[float], curve: Sequence[float], q: float = 0.5) -> float:
    return next((t for t, s in zip(times, curve) if s <= q), math.inf)


def kaplan_meier(times: Sequence[float], observed: Sequence[bool], z: float = Z95) -> KaplanMeier:
    """The Kaplan-Meier estimate of runs that converged at ``times[i]`` (``observed[i]``) or
    were censored there (not observed: stopped at the cap unconverged)."""
    if len(times) != len(observed):
        raise ValueError(f"{len(times)} times but {len(observed)} observed flags")
    pairs = sorted((float(t), bool(e)) for t, e in zip(times, observed))
    out: dict[str, list] = {k: [] for k in ("times", "at_risk", "events", "survival", "lower", "upper")}
    s, v = Fraction(1), 0.0
    at_risk = len(pairs)
    i = 0
    while i < len(pairs):
        t = pairs[i][0]
        j = i
        while j < len(pairs) and pairs[j][0] == t:
            j += 1
        d = sum(e for _, e in pairs[i:j])
        if d:
            s *= Fraction(at_risk - d, at_risk)
            if at_risk > d:
                v += d / (at_risk * (at_risk - d))
            lo, hi = _band(float(s), v, z)
            for key, val in (("times", t), ("at_risk", at_risk), ("events", d), ("survival", float(s)),
                             ("lower", lo), ("upper", hi)):
                out[key].append(val)
        at_risk -= j - i
        i = j
    return KaplanMeier(times=tuple(out["times"]), at_risk=tuple(out["at_risk"]), events=tuple(out["events"]),
                       survival=tuple(out["survival"]), lower=tuple(out["lower"]), upper=tuple(out["upper"]),
                       n=len(pairs), censored=tuple(t for t, e in pairs if not e))


def _band(s: float, v: float, z: float) -> tuple[float, float]:
    """The log(-log) pointwise interval of a survival estimate s with Greenwood sum v."""
    if s >= 1.0:
        return (1.0, 1.0)
    if s <= 0.0:
        return (0.0, 0.0)
    log_s = math.log(s)
    w = z * math.sqrt(v) / log_s                 # <= 0
    return (s ** math.exp(-w), s ** math.exp(w))


@dataclass(frozen=True)
class LogRank:
    """The log-rank comparison of a group (1) with a reference group (0)."""

    chi2: float
    p: float                          # two-sided; nan when no run of either group converged
    observed: int                     # O_1: convergences in group 1
    expected: float                   # E_1
    variance: float                   # V
    hazard_ratio: tuple[float, float, float]     # Peto's estimate and its interval

    def __bool__(self) -> bool:
        return not math.isnan(self.p)


def logrank(t1: Sequence[float], e1: Sequence[bool], t0: Sequence[float], e0: Sequence[bool],
            z: float = Z95) -> LogRank:
    """The log-rank test of group 1 (times ``t1``, converged ``e1``) against group 0."""
    g1 = [(float(t), bool(e)) for t, e in zip(t1, e1)]
    g0 = [(float(t), bool(e)) for t, e in zip(t0, e0)]
    event_times = sorted({t for t, e in g1 + g0 if e})
    o1, e_1, var = 0, 0.0, 0.0
    for t in event_times:
        n1 = sum(1 for u, _ in g1 if u >= t)
        n0 = sum(1 for u, _ in g0 if u >= t)
        d1 = sum(1 for u, e in g1 if u == t and e)
        d = d1 + sum(1 for u, e in g0 if u == t and e)
        n = n1 + n0
        o1 += d1
        e_1 += d * n1 / n
        if n > 1:
            var += d * (n1 / n) * (1 - n1 / n) * (n - d) / (n - 1)
    if var <= 0:
        return LogRank(math.nan, math.nan, o1, e_1, var, (math.nan, math.nan, math.nan))
    chi2 = (o1 - e_1) ** 2 / var
    b = (o1 - e_1) / var
    half = z / math.sqrt(var)
    return LogRank(chi2, math.erfc(math.sqrt(chi2 / 2)), o1, e_1, var,
                   (math.exp(b), math.exp(b - half), math.exp(b + half)))


def detectable_hazard_ratio(events: int, share: float = 0.5, z_alpha: float = Z95, z_power: float = Z80) -> float:
    """Schoenfeld's smallest hazard ratio (> 1; its inverse the other way) a log-rank test at
    two-sided alpha detects with the given power, from the ``events`` seen in both groups and
    the first group's ``share`` of the runs; ``inf`` with no events."""
    if events <= 0 or not 0 < share < 1:
        return math.inf
    return math.exp((z_alpha + z_power) / math.sqrt(events * share * (1 - share)))
