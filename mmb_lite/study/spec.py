"""What a study is, and its cells.

A study has one or more *parts*; a part is a scenario file swept over

    seeds x backends x grid      (the product of every grid key's values)

with the same ``--set`` overrides applied to every cell. A *cell* is one run: a scenario,
its overrides, one backend and one seed — exactly the ``mmb-lite run`` it equals
(:meth:`Cell.command`).

Seeds are :class:`Seeds` (merged ranges), so a study's cells are counted
(:meth:`Study.count`) before any is made; every cell must be a distinct run (two cells
with the same resolved scenario are refused, naming both), and ``scenario.seed`` /
``scenario.backend`` are never grid keys or sets of a sweep (it sets them per cell).

The study file is read by :mod:`.study_file`; a cell is :mod:`.cells`, its seeds
:mod:`.seeds`, a study's claims :mod:`.claims`, and the checks of grid keys and sets
:mod:`.options`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from itertools import product
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

from ..errors import ScenarioError
from ..grammar import NAME_RULE, check_name, is_name, override_text
from .cells import Cell, cell_id, distinct, first_cell, resolved_scenario, unique_ids, validated
from .options import check_command_line
from .seeds import Seeds

if TYPE_CHECKING:
    from ..plugins import Registry


@dataclass(frozen=True)
class Part:
    """A part of a study: one scenario file swept over its seeds x backends x grid, with its sets."""

    name: str
    scenario: str                                   # path of the scenario file
    seeds: Seeds | None = None                      # None: the scenario's seed
    seeds_by_backend: Mapping[str, Seeds] = field(default_factory=dict)
    backends: tuple[str, ...] | None = None         # None: the scenario's backend
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    sets: tuple[str, ...] = ()
    suitable: tuple[int, ...] | None = None
    description: str = ""

    def __post_init__(self) -> None:    # seeds given as a tuple or list become Seeds (checked)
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
                p = replace(p, seeds=Seeds(seeds), seeds_by_backend={},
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

    def cells(self, reg: Registry | None = None) -> list[Cell]:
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
                    texts[part.scenario] = read_user_text(part.scenario)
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
                label = first_cell(part, text, grid)
                sc = validated(lambda: loads(text, source=part.scenario, overrides=overrides, reg=reg), label)
                base = sc.to_dict()
                backends = part.backends if part.backends is not None else (
                    tuple(part.seeds_by_backend) or (base["scenario"]["backend"],))
                for backend in backends:
                    label = cell_id(part.name, backend, "*", grid)

                    def check_backend(backend: str = backend) -> dict[str, Any]:
                        reg.load("backends", backend, "--backend", "")
                        return sc.backend_params(backend, reg)
                    validated(check_backend, label)
                    seeds: Iterable[int] | None = part.seeds_by_backend.get(backend, part.seeds)
                    if seeds is None:
                        seeds = (base["scenario"]["seed"],)
                    template = None             # one TOML round trip per grid point and backend
                    for seed in seeds:
                        if template is None:
                            template = resolved_scenario(base, seed, backend)
                        resolved = {**template, "scenario": {**template["scenario"], "seed": int(seed)}}
                        cells.append(Cell(cell_id(part.name, backend, seed, grid), part.name, sc.name,
                                          part.scenario, text, backend, seed, grid, overrides, resolved))
        cells = unique_ids(cells)
        for c in cells:                 # part names are names; a backend's (a plugin's) may not be
            if not is_name(c.id):
                raise ScenarioError(f"cell {c.id}", "", f"the backend {c.backend!r} makes a cell id that is no "
                                    f"name (a cell id names its run directory): expected {NAME_RULE}")
        distinct(cells)
        return cells


def study_from_scenario(scenario: str | Path, seeds: Sequence[int] | None = None,
                        grid: Sequence[tuple[str, tuple]] = (), backends: Sequence[str] | None = None,
                        sets: Sequence[str] = (), name: str | None = None) -> Study:
    """The study of one scenario file, as the command line describes it (``grid`` and
    ``sets`` checked by :func:`check_command_line`)."""
    from ..scenario import load

    grid = check_command_line(grid, sets)
    label = load(scenario).name if name is None else check_name(name, "--name")   # overrides: per cell, by Study.cells
    part = Part(label, str(scenario), None if seeds is None else Seeds(seeds), {}, tuple(backends) if backends else None,
                tuple(grid), tuple(sets))
    return Study(label, (part,), source=str(scenario))


def read_user_text(path: str | Path) -> str:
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
