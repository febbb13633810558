"""A study's claims (``[[study.claims]]``): what the report checks, each validated by one
rule (:func:`claim_problem`) for a study file and for the ``study.json`` a report reads."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping

from ..errors import ScenarioError
from ..grammar import shown

if TYPE_CHECKING:
    from .spec import Part

CLAIM_KEYS = ("text", "part", "kind", "of", "suitable", "at_least", "at_most", "reference", "equivalence_margin")
CLAIM_KINDS = ("into_suitable", "converged", "success_rate", "cycles")
#: what a claim with ``reference = PART`` may compare: counts of runs (Fisher's test) or their
#: times to convergence (log-rank), not success rates pooled over a run's many evaluations
DIFFERENCE_KINDS = ("into_suitable", "converged", "cycles")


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
        if c["kind"] == "into_suitable" or c.get("of") in ("suitable", "unsuitable"):
            if not suitable:
                raise ScenarioError(src, f"{key}.suitable", "this claim needs a suitable set (here or in its part)")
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
      not hold" when the difference's 95 % interval lies inside it."""
    bounds = [b for b in ("at_least", "at_most") if b in c]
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
