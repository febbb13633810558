"""A study's claims (``[[study.claims]]``): what the report checks, each validated by one
rule (:func:`claim_problem`) for a study file and for the ``study.json`` a report reads."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping

from ..errors import ScenarioError
from ..grammar import shown

if TYPE_CHECKING:
    from .spec import Part

CLAIM_KEYS = ("text", "part", "kind", "of", "suitable", "at_least", "at_most", "reference", "equivalence_margin",
              "phase")
CLAIM_KINDS = ("into_suitable", "converged", "success_rate", "cycles", "failures")
#: what a claim with ``reference = PART`` may compare: counts of runs (Fisher's test) or their
#: times to convergence (log-rank), not success rates pooled over a run's many evaluations
DIFFERENCE_KINDS = ("into_suitable", "converged", "cycles")
#: what a claim on the learning phase after the j-th sensor change (``phase = j``,
#: :mod:`mmb_lite.study.phase_report`) compares: the runs re-converged into the phase's
#: suitable set (Fisher), the cycles to it (log-rank), the critic's failures in the runs'
#: observation window after the change (permutation test of the means)
PHASE_KINDS = ("into_suitable", "cycles", "failures")


def parse_claims(raw: Any, parts: list[Part], src: str) -> tuple[Mapping[str, Any], ...]:
    """The validated claims of a study file's ``study.claims`` (``src``), on its ``parts``."""
    if not isinstance(raw, list):
        raise ScenarioError(src, "study.claims", "expected [[study.claims]] tables")
    names = {p.name: p for p in parts}
    out = []
    for i, c in enumerate(raw):
        key = f"study.claims[{i}]"
        if not isinstance(c, dict):
            raise ScenarioError(src, key, "expected a table")
        for k in c:
            if k not in CLAIM_KEYS:
                raise ScenarioError(src, f"{key}.{k}", f"unknown key (known: {', '.join(CLAIM_KEYS)})")
        for k in ("text", "part", "kind"):
            if not isinstance(c.get(k), str):
                raise ScenarioError(src, f"{key}.{k}", "required: a string")
        if c["part"] not in names:
            raise ScenarioError(src, f"{key}.part", f"unknown part {c['part']!r} (parts: {', '.join(names)})")
        if c["kind"] not in CLAIM_KINDS:
            raise ScenarioError(src, f"{key}.kind", f"expected one of {', '.join(CLAIM_KINDS)}, got {c['kind']!r}")
        suitable = c.get("suitable", names[c["part"]].suitable)
        if c["kind"] in ("into_suitable", "cycles") and "phase" in c or c["kind"] == "into_suitable" or c.get(
                "of") in ("suitable", "unsuitable"):
            if not suitable:
                raise ScenarioError(src, f"{key}.suitable", "this claim needs a suitable set (here or in its part)"
                                    + ("; for a phase claim, the phase's" if "phase" in c else ""))
        of = c.get("of", "all")
        if not (of in ("all", "suitable", "unsuitable") or (isinstance(of, list) and of and all(
                isinstance(k, int) and k >= 1 for k in of))):
            raise ScenarioError(src, f"{key}.of", f"expected all, suitable, unsuitable or a list of k, got {of!r}")
        problem = claim_problem(c)
        if problem:
            raise ScenarioError(src, key + problem[0], problem[1])
        if "reference" in c and c["reference"] not in names:
            raise ScenarioError(src, f"{key}.reference", f"unknown part {c['reference']!r} (parts: {', '.join(names)})")
        out.append({**c, "suitable": list(suitable) if suitable else None, "of": of})
    return tuple(out)


def _real(v: Any) -> bool:
    """An int or a finite float, not a bool (an int of any size: no conversion to float)."""
    return isinstance(v, int) and not isinstance(v, bool) or isinstance(v, float) and math.isfinite(v)


def _fraction(v: Any, low_open: bool = False) -> bool:
    """A real number in [0, 1] (in (0, 1] if ``low_open``)."""
    return _real(v) and (0 < v if low_open else 0 <= v) and v <= 1


def claim_problem(c: Mapping[str, Any]) -> tuple[str, str] | None:
    """What is wrong with a claim's bound, reference or margin, as (``.key`` or "", message);
    None if nothing. The one rule for a study file and for the study.json a report reads:

    * a claim on one part has exactly one of ``at_least`` / ``at_most``, a fraction in
      [0, 1], and any kind but ``cycles``;
    * a claim with ``reference = "PART"`` says its part *differs* from that part, in the
      fraction converging (into the suitable set) or in cycles to convergence (kind
      ``cycles``); it has no bound, and an optional ``equivalence_margin``: a difference of
      rates in (0, 1], or for ``cycles`` a hazard ratio in (1, 1000]; with a margin the claim "does
      not hold" when the difference's 95 % interval lies inside it;
    * a claim with ``phase = j`` (an integer >= 1) compares the learning phase after the j-th
      sensor change of its part's runs with its reference part's: kind ``into_suitable``
      (re-converged into the phase's suitable set, the claim's ``suitable``), ``cycles``
      (to that re-convergence) or ``failures`` (in the runs' observation window after the
      change; its margin a number of failures per run > 0)."""
    bounds = [b for b in ("at_least", "at_most") if b in c]
    if "phase" in c:
        j = c["phase"]
        if not (isinstance(j, int) and not isinstance(j, bool) and 1 <= j <= 1000):
            return (".phase", f"expected the number of a sensor change, an integer in 1..1000, got {shown(j)}")
        if c["kind"] not in PHASE_KINDS:
            return (".kind", f"a phase claim compares one of {', '.join(PHASE_KINDS)}, not {shown(c['kind'])}")
        if "reference" not in c:
            return (".reference", "a phase claim compares two parts: give its reference part (reference = \"PART\")")
    elif c["kind"] == "failures":
        return (".phase", "a failures claim counts the failures after a sensor change: give its phase (phase = 1, ...)")
    if c["kind"] == "failures":
        m = c.get("equivalence_margin")
        if m is not None and not (_real(m) and 0 < m <= 1e6):
            return (".equivalence_margin", f"expected a number of failures per run > 0, got {shown(m)}")
        if bounds:
            return (f".{bounds[0]}", "a difference (a claim with a reference part) has no bound: it says the parts differ")
        ref = c["reference"]
        if not isinstance(ref, str) or not ref or ref == c["part"]:
            return (".reference", f"expected the name of another part, got {shown(ref)}")
        return None
    if "reference" not in c:
        if "equivalence_margin" in c:
            return (".equivalence_margin",
                    "only a claim with a reference part (a difference) has an equivalence margin")
        if c["kind"] == "cycles":
            return (".kind", "a cycles claim compares two parts: give its reference part (reference = \"PART\")")
        if len(bounds) != 1 or not _fraction(c[bounds[0]]):
            return ("", "expected exactly one of at_least / at_most, a fraction in [0, 1]")
        return None
    ref = c["reference"]
    if not isinstance(ref, str) or not ref:
        return (".reference", f"expected the name of the part compared with, got {shown(ref)}")
    if ref == c["part"]:
        return (".reference", f"a part is not compared with itself ({shown(ref)})")
    if c["kind"] not in DIFFERENCE_KINDS:
        return (".kind", f"a difference (reference = {shown(ref)}) compares one of {', '.join(DIFFERENCE_KINDS)}, "
                         f"not {shown(c['kind'])}")
    if bounds:
        return (f".{bounds[0]}", "a difference (a claim with a reference part) has no bound: it says the parts differ")
    if "equivalence_margin" in c:
        m = c["equivalence_margin"]
        ok = _real(m) and 1 < m <= 1000 if c["kind"] == "cycles" else _fraction(m, low_open=True)
        if not ok:
            return (".equivalence_margin", f"expected a hazard ratio > 1 (at most 1000; kind cycles), got {shown(m)}"
                    if c["kind"] == "cycles" else f"expected a difference of rates in (0, 1], got {shown(m)}")
    return None
