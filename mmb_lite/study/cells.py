"""A study's cells: :class:`Cell`, one run (exactly the ``mmb-lite run`` it equals), its
id (``PART-BACKEND-SEED[-KEY=VALUE...]``, a name that tells every cell apart), its resolved
scenario and the digest by which two cells that are the same run are refused."""

from __future__ import annotations

import hashlib
import json
import re
import shlex
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import tomli_w

from ..errors import ScenarioError
from ..grammar import MAX_NAME, toml_value

if TYPE_CHECKING:
    from .spec import Part

_ID_UNSAFE = re.compile(r"[^A-Za-z0-9._=+-]+")
#: a cell id is a name (:func:`mmb_lite.grammar.check_name`) with room left for the
#: ``-<8 hex digits>`` that tells apart two cells whose grid values print alike
_MAX_ID = MAX_NAME - 9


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


def display_value(v: Any) -> str:
    """A grid value as it appears in a table cell: numbers and words plain, the rest TOML."""
    if isinstance(v, str):
        return v
    return "True" if v is True else "False" if v is False else toml_value(v)


def cell_id(part: str, backend: str, seed, grid: Iterable[tuple[str, Any]]) -> str:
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


def unique_ids(cells: list[Cell]) -> list[Cell]:
    """``cells`` with every id that occurs more than once made distinct by a hash of the cell's part and overrides."""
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


def first_cell(part: Part, text: str, grid) -> str:
    """The id of a grid point's first cell, before its scenario is known to load."""
    try:
        meta = tomllib.loads(text).get("scenario", {})
    except tomllib.TOMLDecodeError:
        meta = {}
    backends = part.backends or tuple(part.seeds_by_backend) or (meta.get("backend", "*"),)
    seeds = part.seeds_by_backend.get(backends[0], part.seeds) or (meta.get("seed", "*"),)
    return cell_id(part.name, backends[0], seeds[0], grid)


def validated(fn, cell_label: str):
    """``fn()``; its :class:`ScenarioError` re-raised naming the cell ``cell_label``."""
    try:
        return fn()
    except ScenarioError as exc:
        raise ScenarioError(f"cell {cell_label}", "", str(exc)) from None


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


def distinct(cells: Sequence[Cell]) -> None:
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
