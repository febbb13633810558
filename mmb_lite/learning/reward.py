"""The reward set of eq. (1): basic reward units and their instantiations.

A behaviour has a set S of *basic reward units* r_j, each a chemical intensity
(``"I1"``) or its inverse (``"1/I1"``). An *instantiation* is a binary vector alpha_k and
induces the reward::

    R = sum_j  -alpha_j r_j^2                                        (1)

The *exclusivity rule* forbids a unit and its inverse in one instantiation; the all-zero
vector carries no signal and is excluded too. Intensities are floored at
``intensity_floor`` before r or 1/r is formed, so R stays finite when a reading
approaches (or, with noise, passes) zero.

Order of instantiations. The paper numbers them k = 1..M, and so does every method here
that takes or returns a k. A scenario may list them explicitly (the paper's files do, so
that k matches its Fig. 2). Otherwise :func:`enumerate_instantiations` orders them by
the number of active units, then by the vector read as a binary number, largest first::

    S = (I1, I2, 1/I1, 1/I2)  ->  k = 1 (1,0,0,0)  2 (0,1,0,0)  3 (0,0,1,0)  4 (0,0,0,1)
                                      5 (1,1,0,0)  6 (1,0,0,1)  7 (0,1,1,0)  8 (0,0,1,1)
"""

from __future__ import annotations

import itertools
import math
from typing import Mapping, Sequence

import numpy as np


def parse_unit(unit: str) -> tuple[str, bool]:
    """``"I1"`` -> ("I1", False); ``"1/I1"`` -> ("I1", True)."""
    if not isinstance(unit, str) or not unit.strip():
        raise ValueError(f"expected a unit like 'I1' or '1/I1', got {unit!r}")
    text = unit.replace(" ", "")
    if text.startswith("1/"):
        name, inverse = text[2:], True
    else:
        name, inverse = text, False
    if not name or "/" in name:
        raise ValueError(f"expected a unit like 'I1' or '1/I1', got {unit!r}")
    return name, inverse


def exclusivity_violation(units: Sequence[str], alpha: Sequence[int]) -> tuple[str, str] | None:
    """The first pair (r, 1/r) that ``alpha`` activates together, or None."""
    active: dict[str, str] = {}
    for unit, a in zip(units, alpha):
        if a:
            name, _ = parse_unit(unit)
            if name in active:
                return active[name], unit
            active[name] = unit
    return None


def count_instantiations(units: Sequence[str]) -> int:
    """How many instantiations ``units`` have, without enumerating them.

    A chemical with both r and 1/r among the units contributes 3 choices (neither, r or
    1/r: the exclusivity rule), one with a single unit 2; the all-zero vector is excluded::

        M = prod_c choices_c - 1          S = (I1, I2, 1/I1, 1/I2):  3 * 3 - 1 = 8
    """
    per_chemical: dict[str, int] = {}
    for unit in units:
        name, _ = parse_unit(unit)
        per_chemical[name] = per_chemical.get(name, 0) + 1
    return math.prod(n + 1 for n in per_chemical.values()) - 1


def enumerate_instantiations(units: Sequence[str]) -> list[tuple[int, ...]]:
    """Every non-zero 0/1 vector over ``units`` obeying the exclusivity rule, ordered
    by number of active units, then by binary value (largest first)."""
    n = len(units)
    valid = [a for a in itertools.product((0, 1), repeat=n)
             if any(a) and exclusivity_violation(units, a) is None]
    return sorted(valid, key=lambda a: (sum(a), [-v for v in a]))


class RewardSet:
    """The reward set R of a behaviour: its units, instantiations and eq. (1).

    ``k`` is 1-based, as in the paper: instantiation k is ``instantiations[k - 1]``.

    >>> rs = RewardSet(["I1", "I2", "1/I1", "1/I2"])
    >>> rs.M
    8
    >>> k = rs.index((0, 0, 1, 0)); k, rs.label(k), rs.formula(k)
    (3, '(0,0,1,0)', '-(1/I1)^2')
    >>> rs.reward(k, {"I1": 0.5, "I2": 2.0})
    -4.0
    """

    def __init__(self, units: Sequence[str], instantiations: Sequence[Sequence[int]] | None = None,
                 intensity_floor: float = 1e-3) -> None:
        self.units = tuple(units)
        parsed = [parse_unit(u) for u in self.units]
        self.chemicals = tuple(dict.fromkeys(name for name, _ in parsed))
        self._chem_index = np.array([self.chemicals.index(name) for name, _ in parsed])
        self._inverse = np.array([inv for _, inv in parsed])
        rows = enumerate_instantiations(self.units) if instantiations is None else instantiations
        self.instantiations = np.array([tuple(int(a) for a in r) for r in rows], dtype=int)
        for r in self.instantiations:
            if not r.any() or exclusivity_violation(self.units, r.tolist()):
                raise ValueError(f"invalid instantiation {r.tolist()}")
        self.intensity_floor = float(intensity_floor)

    @property
    def M(self) -> int:
        """Number of instantiations."""
        return len(self.instantiations)

    def index(self, alpha: Sequence[int]) -> int:
        """The k (1-based) of instantiation ``alpha``."""
        for i, r in enumerate(self.instantiations):
            if tuple(r) == tuple(alpha):
                return i + 1
        raise KeyError(f"{tuple(alpha)} is not an instantiation of this set")

    def alpha(self, k: int) -> np.ndarray:
        """alpha_k, the 0/1 vector of instantiation ``k`` (1-based), shape (len(units),)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= self.M:
            raise IndexError(f"k = {k!r} is not an instantiation: expected 1..{self.M}")
        return self.instantiations[k - 1]

    def basic_units(self, intensities: Mapping[str, float] | np.ndarray) -> np.ndarray:
        """r_j for every unit, from intensities by chemical name (or in ``chemicals`` order)."""
        if isinstance(intensities, Mapping):
            values = np.array([intensities[c] for c in self.chemicals], dtype=float)
        else:
            values = np.asarray(intensities, dtype=float)
        values = np.maximum(values, self.intensity_floor)[self._chem_index]
        return np.where(self._inverse, 1.0 / values, values)

    def reward(self, k: int, intensities: Mapping[str, float] | np.ndarray) -> float:
        """R of instantiation ``k`` (1-based): eq. (1)."""
        r = self.basic_units(intensities)
        return float(-np.dot(self.alpha(k), r * r))

    def label(self, k: int) -> str:
        """alpha_k written as the paper does: ``(0,0,1,0)``."""
        return "(" + ",".join(str(a) for a in self.alpha(k)) + ")"

    def formula(self, k: int) -> str:
        """The reward of instantiation ``k`` (1-based) written out, e.g. ``-I2^2 - (1/I1)^2``."""
        terms = [f"({u})^2" if "/" in u else f"{u}^2"
                 for u, a in zip(self.units, self.alpha(k)) if a]
        return "-" + " - ".join(terms)
