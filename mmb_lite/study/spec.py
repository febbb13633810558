"""What a study is, and its cells.

A study has one or more *parts*; a part is a scenario file swept over

    seeds x backends x grid      (the product of every grid key's values)

with the same ``--set`` overrides applied to every cell. A *cell* is one run: a scenario,
its overrides, one backend and one seed — exactly the ``mmb-lite run`` it equals
(:meth:`Cell.command`).

A study file (``studies/NAME.toml``) holds a ``[study]`` table::

    [study]
    name = "noise"                            # the study column of the tables
    scenario = "../scenarios/paper_exp2.toml" # relative to the study file
    seeds = "1-20"                            # or [1, 4, 9], or {planar = "1-20", dart = "1-5"}
    backends = ["planar"]                     # default: the scenario's backend
    sets = ["protocol.max_cycles=150"]        # applied to every cell, before the grid
    suitable = [2]                            # the suitable set the report checks
    grid = { "sensors[0].noise_std" = [0.0, 0.1, 0.2] }

and optionally named parts, each inheriting the keys above and overriding some of them
(``[study.parts.exp1]``, ``[study.parts.exp2]``, ...), and claims the report checks
(``[[study.claims]]``, see :mod:`.report`). On the command line the same study is
``mmb-lite sweep SCENARIO --seeds 1-20 --grid KEY=V1,V2 --backend B1,B2 --set KEY=VALUE``.
Keys, values and names (the study's, each part's, each cell's id) are those of
:mod:`mmb_lite.grammar`, the same for ``--set``, ``--grid`` and a study file: a grid key
may be spelt ``sensors[0].noise_std`` or ``sensors.0.noise_std`` (one key, written the first way).

Seeds are :class:`Seeds` (merged ranges), so a study's cells are counted
(:meth:`Study.count`) before any is made; every cell must be a distinct run (two cells
with the same resolved scenario are refused, naming both), and ``scenario.seed`` /
``scenario.backend`` are never grid keys or sets of a sweep (it sets them per cell).
"""

from __future__ import annotations

import bisect
import hashlib
import json
import math
import os
import re
import shlex
import tomllib
from dataclasses import dataclass, field, replace
from itertools import product
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import tomli_w

from ..errors import ScenarioError
from ..grammar import (MAX_NAME, NAME_RULE, canonical_key, check_name, check_value, is_name, override_text,
                       parse_key, parse_set, toml_limit, toml_value)
from ..grammar import parse_grid as parse_grid  # noqa: F401  (``KEY=V1,V2,...``; re-exported by mmb_lite.study)

_ID_UNSAFE = re.compile(r"[^A-Za-z0-9._=+-]+")
#: a cell id is a name (:func:`mmb_lite.grammar.check_name`) with room left for the
#: ``-<8 hex digits>`` that tells apart two cells whose grid values print alike
_MAX_ID = MAX_NAME - 9

STUDY_KEYS = ("name", "title", "description", "scenario", "seeds", "backends", "sets", "grid", "suitable",
              "parts", "claims")
PART_KEYS = ("scenario", "seeds", "backends", "sets", "grid", "suitable", "description")
CLAIM_KEYS = ("text", "part", "kind", "of", "suitable", "at_least", "at_most", "reference", "equivalence_margin")
CLAIM_KINDS = ("into_suitable", "converged", "success_rate", "cycles")
#: what a claim with ``reference = PART`` may compare: counts of runs (Fisher's test) or their
#: times to convergence (log-rank), not success rates pooled over a run's many evaluations
DIFFERENCE_KINDS = ("into_suitable", "converged", "cycles")


# --------------------------------------------------------------------------- values

class Seeds:
    """An immutable set of seeds, held as sorted, merged ranges: counted (:attr:`size`,
    ``len``), tested (``in``), indexed and printed (``"1-20,25"``) without being expanded,
    so ``--seeds 1-1000000000`` costs two integers until its cells are made.

    Iterating gives the seeds in ascending order. A :class:`Seeds` equals another with the
    same seeds, and a tuple or list of the same seeds in ascending order (``parse_seeds("4,1")
    == (1, 4)``). Every seed is checked by :func:`mmb_lite.scenario.check_seed`.
    """

    __slots__ = ("_ranges", "_size")

    def __init__(self, seeds: Iterable[int] = (), source: str = "seeds", key: str = ""):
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

    def _set(self, ranges: list[tuple[int, int]], source: str, key: str) -> None:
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
    shown = _shown(spec)
    ranges: list[tuple[int, int]] = []
    if isinstance(spec, bool):
        raise ScenarioError(source, key, f"{want}, got {shown}")
    if isinstance(spec, int):
        ranges = [(spec, spec)]
    elif isinstance(spec, list):
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in spec):
            raise ScenarioError(source, key, f"{want}, got {shown}")
        ranges = [(s, s) for s in spec]
    elif isinstance(spec, str):
        for item in spec.replace(" ", "").split(","):
            m = re.fullmatch(r"([0-9]+)(?:-([0-9]+))?", item)
            if not m:
                raise ScenarioError(source, key, f"{want}, got {shown}")
            ends = []
            for digits in (m.group(1), m.group(2) or m.group(1)):
                if len(digits.lstrip("0")) > 19:        # beyond 2^63-1; int() of 5000 digits raises
                    raise ScenarioError(source, key, f"expected an integer in 0 .. 2^63-1, got "
                                        f"an integer of {len(digits.lstrip('0'))} digits")
                ends.append(check_seed(int(digits), source, key))
            lo, hi = ends
            if hi < lo:
                raise ScenarioError(source, key, f"{want}; the range {_shown(item)} is empty")
            ranges.append((lo, hi))
    else:
        raise ScenarioError(source, key, f"{want}, got {shown}")
    if not ranges:
        raise ScenarioError(source, key, f"{want}, got {shown}")
    return Seeds.from_ranges(ranges, source, key)


def _shown(value: Any, n: int = 80) -> str:
    try:
        text = repr(value) if not isinstance(value, list) or len(value) <= 20 else f"a list of {len(value)} values"
    except ValueError:                  # an integer of thousands of digits
        text = f"a {type(value).__name__} too large to print"
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"


def display_value(v: Any) -> str:
    """A grid value as it appears in a table cell: numbers and words plain, the rest TOML."""
    if isinstance(v, str):
        return v
    return "True" if v is True else "False" if v is False else toml_value(v)


# --------------------------------------------------------------------------- the study

@dataclass(frozen=True)
class Cell:
    """One run of a study: ``mmb-lite run SOURCE --backend B --seed S --set ...``."""

    id: str
    part: str
    scenario: str                       # the scenario's name
    source: str                         # the scenario file
    text: str = field(repr=False)       # its contents (shipped to workers, which may lack the file)
    backend: str = "planar"
    seed: int = 1
    grid: tuple[tuple[str, Any], ...] = ()
    overrides: tuple[str, ...] = ()     # the part's sets, then one per grid key
    resolved: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def command(self) -> str:
        """The ``mmb-lite run`` command this cell equals."""
        sets = "".join(f" --set {shlex.quote(o)}" for o in self.overrides)
        return f"mmb-lite run {shlex.quote(self.source)} --backend {self.backend} --seed {self.seed}{sets}"

    @property
    def cost(self) -> float:
        """An upper bound of the run's simulated time (s), times a backend's relative cost:
        the sweep starts the longest runs first, so that no long run is left for the end."""
        p = self.resolved.get("protocol", {})
        cycle_s = self.resolved.get("cpg", {}).get("cycle_s", 2.0 / 3.0)
        turn_s = self.resolved.get("locomotion", {}).get("turn_timeout_s", 4.0)
        per_cycle = (p.get("epochs", 100) * p.get("leg_cycles_per_epoch", 4) * (cycle_s + turn_s)
                     + p.get("t_max_s", 25.0))
        return p.get("max_cycles", 60) * per_cycle * BACKEND_COST.get(self.backend, 1.0)

    def task(self, out: str | Path) -> dict:
        """What a worker needs to run the cell (plain data; no scenario object crosses)."""
        return {"id": self.id, "source": self.source, "text": self.text, "overrides": list(self.overrides),
                "backend": self.backend, "seed": self.seed, "out": str(out)}


#: a rough weight of a backend's wall time per simulated second, relative to the planar
#: backend (docs/performance.md has the measured run times); only the order it gives matters
BACKEND_COST = {"planar": 1.0, "dart": 20.0}


@dataclass(frozen=True)
class Part:
    name: str
    scenario: str                                   # path of the scenario file
    seeds: Seeds | None = None                      # None: the scenario's seed
    seeds_by_backend: Mapping[str, Seeds] = field(default_factory=dict)
    backends: tuple[str, ...] | None = None         # None: the scenario's backend
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    sets: tuple[str, ...] = ()
    suitable: tuple[int, ...] | None = None
    description: str = ""

    def __post_init__(self):            # seeds given as a tuple or list become Seeds (checked)
        if self.seeds is not None and not isinstance(self.seeds, Seeds):
            object.__setattr__(self, "seeds", Seeds(self.seeds))
        if not all(isinstance(s, Seeds) for s in self.seeds_by_backend.values()):
            object.__setattr__(self, "seeds_by_backend",
                               {b: s if isinstance(s, Seeds) else Seeds(s) for b, s in self.seeds_by_backend.items()})

    def count(self) -> int:
        """The part's number of cells, counted, not enumerated (no scenario is read): the
        product of the grid's value counts times the seeds, summed over the backends (a
        part without seeds or backends runs the scenario's one seed or backend)."""
        backends = self.backends if self.backends is not None else (tuple(self.seeds_by_backend) or (None,))
        seeds = 0
        for b in backends:
            s = self.seeds_by_backend.get(b, self.seeds) if b is not None else self.seeds
            seeds += 1 if s is None else s.size
        return math.prod(len(vals) for _, vals in self.grid) * seeds


@dataclass(frozen=True)
class Study:
    """A validated study; :meth:`cells` expands and validates its runs."""

    name: str
    parts: tuple[Part, ...]
    description: str = ""
    claims: tuple[Mapping[str, Any], ...] = ()
    source: str = "<command line>"
    title: str = ""                     # the report's heading (default: "Study `NAME`")

    @property
    def grid_keys(self) -> list[str]:
        """Every grid key of every part, in order of first appearance (the tables' columns)."""
        keys: list[str] = []
        for p in self.parts:
            keys += [k for k, _ in p.grid if k not in keys]
        return keys

    def part(self, name: str) -> Part:
        return next(p for p in self.parts if p.name == name)

    def count(self) -> int:
        """The number of cells (runs) :meth:`cells` would make, summed over the parts,
        computed from the counts alone: no cell is made and no scenario is read, so a study
        of 10^9 seeds or a grid of 10^6 points is measured before any work."""
        return sum(p.count() for p in self.parts)

    def with_options(self, seeds: Sequence[int] | None = None, backends: Sequence[str] | None = None,
                     grid: Sequence[tuple[str, tuple]] = (), sets: Sequence[str] = (),
                     parts: Sequence[str] | None = None) -> "Study":
        """The study with command-line options applied: ``--seeds`` replaces every part's
        seeds, ``--backend`` keeps only those backends, ``--grid`` adds (or replaces) a grid
        key, ``--set`` is appended to every part's overrides, ``--part`` keeps those parts.
        A key given twice in ``grid``, a grid over or a ``--set`` of ``scenario.seed`` or
        ``scenario.backend`` (which a sweep sets per cell) is a :class:`ScenarioError`."""
        grid = check_command_line(grid, sets)
        chosen = list(self.parts)
        if parts is not None:
            names = [p.name for p in self.parts]
            for n in parts:
                if n not in names:
                    raise ScenarioError("--part", "", f"unknown part {n!r} (parts of {self.name}: {', '.join(names)})")
            chosen = [p for p in chosen if p.name in parts]
        out = []
        for p in chosen:
            if seeds is not None:           # the same seeds on each of the part's backends
                p = replace(p, seeds=seeds, seeds_by_backend={},
                            backends=p.backends or tuple(p.seeds_by_backend) or None)
            if backends is not None:
                have = p.backends or tuple(p.seeds_by_backend) or None
                keep = tuple(backends) if have is None else tuple(b for b in backends if b in have)
                if not keep:
                    continue
                p = replace(p, backends=keep)
            g = dict(p.grid)
            g.update(dict(grid))
            p = replace(p, grid=tuple(g.items()), sets=p.sets + tuple(sets))
            out.append(p)
        if not out:
            raise ScenarioError("--backend", "", f"no part of {self.name} runs on {', '.join(backends or ())}")
        claims = tuple(c for c in self.claims if c["part"] in {p.name for p in out})
        return replace(self, parts=tuple(out), claims=claims)

    def cells(self, reg=None) -> list[Cell]:
        """Every cell, each validated (scenario, overrides, backend and its table).

        Raises :class:`ScenarioError` naming the first bad cell; nothing has run then.
        """
        from ..plugins import registry
        from ..scenario import loads

        reg = reg or registry()
        cells: list[Cell] = []
        texts: dict[str, str] = {}
        for part in self.parts:
            if part.scenario not in texts:
                try:
                    texts[part.scenario] = _read_text(part.scenario)
                except FileNotFoundError:
                    raise ScenarioError(self.source, f"part {part.name}: scenario",
                                        f"no such scenario file {part.scenario}") from None
                except (OSError, UnicodeDecodeError) as exc:
                    raise ScenarioError(part.scenario, "", f"cannot read the file ({exc})") from None
            text = texts[part.scenario]
            keys = [k for k, _ in part.grid]
            for combo in product(*[vals for _, vals in part.grid]):
                grid = tuple(zip(keys, combo))
                overrides = part.sets + tuple(override_text(k, v) for k, v in grid)
                label = _first_cell(part, text, grid)
                sc = _validated(lambda: loads(text, source=part.scenario, overrides=overrides, reg=reg), label)
                base = sc.to_dict()
                backends = part.backends if part.backends is not None else (
                    tuple(part.seeds_by_backend) or (base["scenario"]["backend"],))
                for backend in backends:
                    label = _cell_id(part.name, backend, "*", grid)

                    def check_backend(backend=backend):
                        reg.load("backends", backend, "--backend", "")
                        return sc.backend_params(backend, reg)
                    _validated(check_backend, label)
                    seeds = part.seeds_by_backend.get(backend, part.seeds)
                    if seeds is None:
                        seeds = (base["scenario"]["seed"],)
                    template = None             # one TOML round trip per grid point and backend
                    for seed in seeds:
                        if template is None:
                            template = resolved_scenario(base, seed, backend)
                        resolved = {**template, "scenario": {**template["scenario"], "seed": int(seed)}}
                        cells.append(Cell(_cell_id(part.name, backend, seed, grid), part.name, sc.name,
                                          part.scenario, text, backend, seed, grid, overrides, resolved))
        cells = _unique_ids(cells)
        for c in cells:                 # part names are names; a backend's (a plugin's) may not be
            if not is_name(c.id):
                raise ScenarioError(f"cell {c.id}", "", f"the backend {c.backend!r} makes a cell id that is no "
                                    f"name (a cell id names its run directory): expected {NAME_RULE}")
        _distinct(cells)
        return cells


def resolved_scenario(d: Mapping[str, Any], seed: int, backend: str) -> dict[str, Any]:
    """The resolved scenario of a run: the scenario's data with the run's seed and backend."""
    out = dict(d)
    out["scenario"] = {**d["scenario"], "seed": int(seed), "backend": backend}
    return tomllib.loads(tomli_w.dumps(out))          # as a run directory's scenario.toml reads back


def scenario_digest(resolved: Mapping[str, Any]) -> str:
    """A canonical digest of a resolved scenario (SHA-256 of its data as sorted JSON): two
    cells with the same digest are the same run (the resolved scenario holds the seed and
    the backend)."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=repr)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _distinct(cells: Sequence[Cell]) -> None:
    """Refuse two cells that are the same run (the same resolved scenario, seed and
    backend): each would count once more in the tables, and they share nothing else."""
    seen: dict[str, str] = {}
    for c in cells:
        d = scenario_digest(c.resolved)
        if d in seen:
            other = seen[d]
            what = (f"cell {other} is listed twice" if other == c.id else
                    f"cells {other} and {c.id} are the same run (the same resolved scenario, seed and backend)")
            raise ScenarioError(f"cell {c.id}", "", f"{what}: every cell of a study must be a distinct run; "
                                "drop the repeated grid value, part or backend")
        seen[d] = c.id


#: the scenario keys a sweep sets in each cell itself, and where to choose them instead
SWEPT_KEYS = {"seed": "with --seeds (or a study file's seeds)",
              "backend": "with --backend (or a study file's backends)"}


def check_not_swept(key: str, values: Sequence[Any], source: str, what: str, skey: str = "") -> None:
    """Refuse ``what`` (``"grid"``: a grid key, ``"set"``: a ``--set``) over ``scenario.seed`` or
    ``scenario.backend`` (or a ``scenario`` table holding them): a sweep gives every cell
    its seed and backend, so such a value would be silently replaced and its cells repeat
    one run. ``values`` are the values set (to see inside a ``scenario = {...}`` table)."""
    try:
        path = parse_key(key, source)
    except ScenarioError:
        return                          # not a key: the cell's validation names it
    if not path or path[0] != "scenario":
        return
    if len(path) >= 2 and path[1] in SWEPT_KEYS:
        swept = [path[1]]
    elif len(path) == 1:
        swept = [k for k in SWEPT_KEYS if any(isinstance(v, Mapping) and k in v for v in values)]
    else:
        swept = []
    if swept:
        k = swept[0]
        what = ("a grid over it would repeat one run" if what == "grid" else
                "a --set of it would be silently replaced")
        raise ScenarioError(source, skey or key.strip(), f"sets scenario.{k}, but a sweep sets each cell's "
                            f"{k} itself ({what}): choose the {k}s {SWEPT_KEYS[k]}")


def _set_value(ov: str) -> list[Any]:
    """The value of ``--set KEY=VALUE`` (none if it does not read: the cell's validation names it)."""
    try:
        return [parse_set(ov)[1]]
    except ScenarioError:
        return []


def check_command_line(grid: Sequence[tuple[str, Sequence[Any]]],
                       sets: Sequence[str]) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """The checks of a sweep's ``--grid`` and ``--set`` options: every key and value in the
    grammar of :mod:`mmb_lite.grammar`, each grid key once (however it is spelt), and
    neither over ``scenario.seed`` nor ``scenario.backend`` (:func:`check_not_swept`).
    Returns the grid with each key spelt one way (:func:`mmb_lite.grammar.canonical_key`)."""
    seen: set[str] = set()
    out = []
    for k, vals in grid:
        k = canonical_key(k, "--grid")
        if k in seen:
            raise ScenarioError("--grid", k, "given twice: give a grid key once, with all its values "
                                "(--grid KEY=V1,V2,...)")
        seen.add(k)
        vals = tuple(check_value(v, "--grid", k) for v in vals)
        check_not_swept(k, vals, "--grid", "grid")
        out.append((k, vals))
    for ov in sets:
        check_not_swept(ov.partition("=")[0], _set_value(ov), f"--set {_oneline_short(ov)}", "set")
    return tuple(out)


def _oneline_short(text: str, n: int = 80) -> str:
    text = text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"
    return "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in text)


def _first_cell(part: Part, text: str, grid) -> str:
    """The id of a grid point's first cell, before its scenario is known to load."""
    try:
        meta = tomllib.loads(text).get("scenario", {})
    except tomllib.TOMLDecodeError:
        meta = {}
    backends = part.backends or tuple(part.seeds_by_backend) or (meta.get("backend", "*"),)
    seeds = part.seeds_by_backend.get(backends[0], part.seeds) or (meta.get("seed", "*"),)
    return _cell_id(part.name, backends[0], seeds[0], grid)


def _validated(fn, cell_label: str):
    try:
        return fn()
    except ScenarioError as exc:
        raise ScenarioError(f"cell {cell_label}", "", str(exc)) from None


def _cell_id(part: str, backend: str, seed, grid: Iterable[tuple[str, Any]]) -> str:
    """``PART-BACKEND-SEED[-KEY=VALUE...]``, at most ``_MAX_ID`` characters: a grid suffix too
    long becomes ``grid`` and a hash of it, and an id still too long (a long part name) keeps
    its start and a hash of the whole."""
    base = f"{part}-{backend}-{seed}"
    grid = list(grid)
    cid = base
    if grid:
        suffix = _ID_UNSAFE.sub("_", "-".join(f"{k}={display_value(v)}" for k, v in grid))
        if len(base) + 1 + len(suffix) > _MAX_ID:
            suffix = "grid" + hashlib.sha1(suffix.encode()).hexdigest()[:10]
        cid = f"{base}-{suffix}"
    if len(cid) > _MAX_ID:
        cid = cid[:_MAX_ID - 11] + "-" + hashlib.sha1(f"{base}-{grid!r}".encode()).hexdigest()[:10]
    return cid


def _unique_ids(cells: list[Cell]) -> list[Cell]:
    seen: dict[str, int] = {}
    for c in cells:
        seen[c.id] = seen.get(c.id, 0) + 1
    if all(n == 1 for n in seen.values()):
        return cells
    out = []
    for c in cells:
        if seen[c.id] > 1:
            h = hashlib.sha1(repr((c.part, c.overrides)).encode()).hexdigest()[:8]
            c = replace(c, id=f"{c.id}-{h}")
        out.append(c)
    return out


# --------------------------------------------------------------------------- construction

def study_from_scenario(scenario: str | Path, seeds: Sequence[int] | None = None,
                        grid: Sequence[tuple[str, tuple]] = (), backends: Sequence[str] | None = None,
                        sets: Sequence[str] = (), name: str | None = None) -> Study:
    """The study of one scenario file, as the command line describes it (``grid`` and
    ``sets`` checked by :func:`check_command_line`)."""
    from ..scenario import load

    grid = check_command_line(grid, sets)
    label = load(scenario).name if name is None else check_name(name, "--name")   # overrides: per cell, by Study.cells
    part = Part(label, str(scenario), seeds, {}, tuple(backends) if backends else None,
                tuple(grid), tuple(sets))
    return Study(label, (part,), source=str(scenario))


def _read_text(path: str | Path) -> str:
    """A file the user names (a study file, a part's scenario) through
    :func:`mmb_lite.files.read_text`: a regular file, bounded; a FIFO or a folder is refused,
    never waited on. FileNotFoundError if it is missing, OSError saying why otherwise."""
    from ..files import FileError, MissingFile, read_text
    from ..scenario import MAX_FILE_BYTES

    try:
        return read_text(path, MAX_FILE_BYTES)
    except MissingFile:
        raise FileNotFoundError(2, "no such file", str(path)) from None
    except FileError as exc:
        raise OSError(exc.expected) from None


def is_study_file(path: str | Path) -> bool:
    """Whether ``path`` is a study file (a TOML file with a ``[study]`` table)."""
    try:                                # a FIFO or a folder is no study file (and is not waited on)
        raw = tomllib.loads(_read_text(path))
    except (OSError, ValueError, RecursionError):        # ValueError: TOMLDecodeError, a huge integer
        return False
    return isinstance(raw.get("study"), dict)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (see the module docstring for its keys)."""
    path = Path(path)
    src = str(path)
    try:
        raw = tomllib.loads(_read_text(path))
    except FileNotFoundError:
        raise ScenarioError(src, "", "no such study file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(src, "", f"cannot read the file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(src, "", f"not valid TOML ({exc})") from None
    except (RecursionError, ValueError) as exc:         # nested thousands deep; a 5000-digit integer
        raise ScenarioError(src, "", f"not a usable TOML file ({toml_limit(exc)})") from None
    for key in raw:
        if key != "study":
            raise ScenarioError(src, key, "unknown table (a study file has one [study] table)")
    st = raw.get("study")
    if not isinstance(st, dict):
        raise ScenarioError(src, "study", "expected a [study] table")
    for key in st:
        if key not in STUDY_KEYS:
            raise ScenarioError(src, f"study.{key}", f"unknown key (known: {', '.join(STUDY_KEYS)})")
    name = check_name(st.get("name", path.stem), src, "study.name" if "name" in st else
                      "study.name (by default the file's name)")
    description = _string(st.get("description", ""), src, "study.description")
    title = _string(st.get("title", ""), src, "study.title")
    defaults = {k: st[k] for k in PART_KEYS if k in st and k != "description"}
    parts_raw = st.get("parts")
    if parts_raw is None:
        parts = [_part(name, defaults, path, "study")]
    else:
        if not isinstance(parts_raw, dict) or not parts_raw:
            raise ScenarioError(src, "study.parts", "expected tables [study.parts.NAME]")
        parts = []
        for pname, table in parts_raw.items():
            key = f"study.parts.{pname}"
            check_name(pname, src, key)
            if not isinstance(table, dict):
                raise ScenarioError(src, key, "expected a table")
            for k in table:
                if k not in PART_KEYS:
                    raise ScenarioError(src, f"{key}.{k}", f"unknown key (known: {', '.join(PART_KEYS)})")
            parts.append(_part(pname, {**defaults, **table}, path, key))
    claims = _claims(st.get("claims", []), parts, src)
    return Study(name, tuple(parts), description, claims, src, title)


def _string(v: Any, src: str, key: str) -> str:
    if not isinstance(v, str):
        raise ScenarioError(src, key, f"expected a string, got {v!r}")
    return v


def _part(name: str, t: Mapping[str, Any], path: Path, key: str) -> Part:
    src = str(path)
    if "scenario" not in t:
        raise ScenarioError(src, f"{key}.scenario", "required: the scenario file (relative to the study file)")
    scen = _string(t["scenario"], src, f"{key}.scenario")
    scen_path = Path(scen) if Path(scen).is_absolute() else path.parent / scen
    scen_path = Path(os.path.normpath(scen_path))
    try:
        scen_path = scen_path.relative_to(Path.cwd()) if scen_path.is_absolute() else scen_path
    except ValueError:
        pass
    seeds, by_backend = None, {}
    if "seeds" in t:
        if isinstance(t["seeds"], dict):
            by_backend = {b: parse_seeds(s, src, f"{key}.seeds.{b}") for b, s in t["seeds"].items()}
            if not by_backend:
                raise ScenarioError(src, f"{key}.seeds", "expected at least one backend's seeds")
        else:
            seeds = parse_seeds(t["seeds"], src, f"{key}.seeds")
    backends = None
    if "backends" in t:
        b = t["backends"]
        if isinstance(b, str):
            b = [b]
        if not isinstance(b, list) or not b or not all(isinstance(x, str) and x for x in b):
            raise ScenarioError(src, f"{key}.backends", f"expected a list of backend names, got {t['backends']!r}")
        backends = tuple(dict.fromkeys(b))
        missing = [x for x in backends if by_backend and x not in by_backend]
        if missing:
            raise ScenarioError(src, f"{key}.seeds", f"no seeds for backend {missing[0]!r}")
    sets = t.get("sets", [])
    if not isinstance(sets, list) or not all(isinstance(s, str) and "=" in s for s in sets):
        raise ScenarioError(src, f"{key}.sets", f"expected a list of \"key=value\" strings, got {_shown(sets)}")
    for ov in sets:
        try:
            parse_set(ov)
        except ScenarioError as exc:
            raise ScenarioError(src, f"{key}.sets", str(exc)) from None
        check_not_swept(ov.partition("=")[0], _set_value(ov), src, "set", f"{key}.sets ({_oneline_short(ov)})")
    grid_raw = t.get("grid", {})
    if not isinstance(grid_raw, dict):
        raise ScenarioError(src, f"{key}.grid", "expected a table of key = [values]")
    grid: dict[str, tuple[Any, ...]] = {}
    for given, vals in grid_raw.items():
        gk = canonical_key(given, f"{src}: {key}.grid")
        if gk in grid:                  # the same key spelt two ways (a[0].b, a.0.b)
            raise ScenarioError(src, f"{key}.grid.{gk}", f"given twice ({given!r} is the same key)")
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(src, f"{key}.grid.{gk}", f"expected a non-empty list of values, got {_shown(vals)}")
        for v in vals:
            check_value(v, src, f"{key}.grid.{gk}")
        if len({toml_value(v) for v in vals}) != len(vals):
            raise ScenarioError(src, f"{key}.grid.{gk}", "a value is listed twice")
        check_not_swept(gk, vals, src, "grid", f"{key}.grid.{gk}")
        grid[gk] = tuple(vals)
    suitable = t.get("suitable")
    if suitable is not None:
        if not isinstance(suitable, list) or not suitable or not all(
                isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in suitable):
            raise ScenarioError(src, f"{key}.suitable", f"expected a list of instantiation numbers k >= 1, got {suitable!r}")
        suitable = tuple(sorted(set(suitable)))
    return Part(name, str(scen_path), seeds, by_backend, backends, tuple(grid.items()), tuple(sets), suitable,
                _string(t.get("description", ""), src, f"{key}.description"))


def _claims(raw: Any, parts: list[Part], src: str) -> tuple[Mapping[str, Any], ...]:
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
        return (".reference", f"expected the name of the part compared with, got {_shown(ref)}")
    if ref == c["part"]:
        return (".reference", f"a part is not compared with itself ({_shown(ref)})")
    if c["kind"] not in DIFFERENCE_KINDS:
        return (".kind", f"a difference (reference = {_shown(ref)}) compares one of {', '.join(DIFFERENCE_KINDS)}, "
                         f"not {_shown(c['kind'])}")
    if bounds:
        return (f".{bounds[0]}", "a difference (a claim with a reference part) has no bound: it says the parts differ")
    if "equivalence_margin" in c:
        m = c["equivalence_margin"]
        ok = _real(m) and 1 < m <= 1000 if c["kind"] == "cycles" else _fraction(m, low_open=True)
        if not ok:
            return (".equivalence_margin", f"expected a hazard ratio > 1 (at most 1000; kind cycles), got {_shown(m)}"
                    if c["kind"] == "cycles" else f"expected a difference of rates in (0, 1], got {_shown(m)}")
    return None
