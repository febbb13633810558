"""The seeds of a study: :class:`Seeds`, merged ranges counted without being expanded, and
:func:`parse_seeds` for ``--seeds 1-20`` and a study file's ``seeds``."""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Sequence
from typing import Any, Iterable

from ..errors import ScenarioError
from ..grammar import shown


class Seeds(Sequence[int]):
    """An immutable set of seeds, held as sorted, merged ranges: counted (:attr:`size`,
    ``len``), tested (``in``), indexed and printed (``"1-20,25"``) without being expanded,
    so ``--seeds 1-1000000000`` costs two integers until its cells are made.

    A sequence of ints (``index``, ``count`` and ``reversed`` come with it), iterated in
    ascending order. A :class:`Seeds` equals another with the
    same seeds, and a tuple or list of the same seeds in ascending order (``parse_seeds("4,1")
    == (1, 4)``). Every seed is checked by :func:`mmb_lite.scenario.check_seed`.
    """

    __slots__ = ("_ranges", "_size")

    def __init__(self, seeds: Iterable[int] = (), source: str = "seeds", key: str = ""):
        ranges: Iterable[tuple[int, int]]
        if isinstance(seeds, Seeds):
            ranges = seeds._ranges
        else:
            ranges = [(s, s) for s in seeds]
        self._set(ranges, source, key)

    @classmethod
    def from_ranges(cls, ranges: Iterable[tuple[int, int]], source: str = "seeds", key: str = "") -> "Seeds":
        """The seeds of inclusive ranges ``(lo, hi)``, in any order, overlapping or not."""
        out = cls.__new__(cls)
        out._set(list(ranges), source, key)
        return out

    def _set(self, ranges: Iterable[tuple[int, int]], source: str, key: str) -> None:
        from ..scenario import check_seed

        merged: list[list[int]] = []
        for lo, hi in sorted(ranges):
            check_seed(lo, source, key)
            check_seed(hi, source, key)
            if hi < lo:
                raise ScenarioError(source, key, f"the range {lo}-{hi} is empty")
            if merged and lo <= merged[-1][1] + 1:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        self._ranges = tuple((lo, hi) for lo, hi in merged)
        self._size = sum(hi - lo + 1 for lo, hi in self._ranges)

    @property
    def size(self) -> int:
        """How many seeds (a Python int: ``len`` cannot return more than ``sys.maxsize``)."""
        return self._size

    @property
    def ranges(self) -> tuple[tuple[int, int], ...]:
        """The inclusive ranges ``(lo, hi)``, ascending, neither overlapping nor adjacent."""
        return self._ranges

    def __len__(self) -> int:
        return self._size

    def __bool__(self) -> bool:
        return self._size > 0

    def __iter__(self):
        for lo, hi in self._ranges:
            yield from range(lo, hi + 1)

    def __contains__(self, seed: object) -> bool:
        if isinstance(seed, bool) or not isinstance(seed, int):
            return False
        i = bisect.bisect_right(self._ranges, (seed, math.inf)) - 1
        return i >= 0 and self._ranges[i][0] <= seed <= self._ranges[i][1]

    def __getitem__(self, index):
        if isinstance(index, slice):
            return tuple(self)[index]
        if not isinstance(index, int) or isinstance(index, bool):
            raise TypeError(f"Seeds indices must be integers, not {type(index).__name__}")
        i = index + self._size if index < 0 else index
        if not 0 <= i < self._size:
            raise IndexError("Seeds index out of range")
        for lo, hi in self._ranges:
            if i <= hi - lo:
                return lo + i
            i -= hi - lo + 1
        raise IndexError("Seeds index out of range")     # pragma: no cover

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Seeds):
            return self._ranges == other._ranges
        if isinstance(other, (tuple, list)):
            return len(other) == self._size and all(a == b for a, b in zip(self, other))
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self._ranges)

    def __str__(self) -> str:
        return ",".join(f"{lo}" if lo == hi else f"{lo}-{hi}" for lo, hi in self._ranges)

    def __repr__(self) -> str:
        return f"Seeds({str(self)!r})"


def parse_seeds(spec: Any, source: str = "--seeds", key: str = "") -> Seeds:
    """Seeds from ``"1-20"``, ``"1,4,9"``, ``"1-5,9"``, an integer or a list of integers,
    as :class:`Seeds` (counted without being expanded; iterating gives them ascending).

    Duplicates are dropped. Each seed is checked by :func:`mmb_lite.scenario.check_seed`
    (0 .. 2^63-1: what ``mmb-lite run --seed`` accepts).
    """
    from ..scenario import check_seed

    want = "expected seeds like 1-20 or 1,4,9 (non-negative integers)"
    got = shown(spec)
    ranges: list[tuple[int, int]] = []
    if isinstance(spec, bool):
        raise ScenarioError(source, key, f"{want}, got {got}")
    if isinstance(spec, int):
        ranges = [(spec, spec)]
    elif isinstance(spec, list):
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in spec):
            raise ScenarioError(source, key, f"{want}, got {got}")
        ranges = [(s, s) for s in spec]
    elif isinstance(spec, str):
        for item in spec.replace(" ", "").split(","):
            m = re.fullmatch(r"([0-9]+)(?:-([0-9]+))?", item)
            if not m:
                raise ScenarioError(source, key, f"{want}, got {got}")
            ends = []
            for digits in (m.group(1), m.group(2) or m.group(1)):
                if len(digits.lstrip("0")) > 19:        # beyond 2^63-1; int() of 5000 digits raises
                    raise ScenarioError(source, key, f"expected an integer in 0 .. 2^63-1, got "
                                        f"an integer of {len(digits.lstrip('0'))} digits")
                ends.append(check_seed(int(digits), source, key))
            lo, hi = ends
            if hi < lo:
                raise ScenarioError(source, key, f"{want}; the range {shown(item)} is empty")
            ranges.append((lo, hi))
    else:
        raise ScenarioError(source, key, f"{want}, got {got}")
    if not ranges:
        raise ScenarioError(source, key, f"{want}, got {got}")
    return Seeds.from_ranges(ranges, source, key)
