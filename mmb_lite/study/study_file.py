"""Study files: a study file (``studies/NAME.toml``) holds a ``[study]`` table::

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
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any, Mapping

from ..errors import ScenarioError
from ..grammar import canonical_key, check_name, check_value, parse_set, shown, toml_limit, toml_value
from .claims import parse_claims
from .options import check_not_swept, oneline_short, set_value
from .seeds import parse_seeds
from .spec import Part, Study, read_user_text

STUDY_KEYS = ("name", "title", "description", "scenario", "seeds", "backends", "sets", "grid", "suitable",
              "parts", "claims")
PART_KEYS = ("scenario", "seeds", "backends", "sets", "grid", "suitable", "description")


def is_study_file(path: str | Path) -> bool:
    """Whether ``path`` is a study file (a TOML file with a ``[study]`` table)."""
    try:                                # a FIFO or a folder is no study file (and is not waited on)
        raw = tomllib.loads(read_user_text(path))
    except (OSError, ValueError, RecursionError):        # ValueError: TOMLDecodeError, a huge integer
        return False
    return isinstance(raw.get("study"), dict)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (see the module docstring for its keys)."""
    path = Path(path)
    src = str(path)
    try:
        raw = tomllib.loads(read_user_text(path))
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
    claims = parse_claims(st.get("claims", []), parts, src)
    return Study(name, tuple(parts), description, claims, src, title)


def _string(v: Any, src: str, key: str) -> str:
    """``v``, which must be a string."""
    if not isinstance(v, str):
        raise ScenarioError(src, key, f"expected a string, got {v!r}")
    return v


def _part(name: str, t: Mapping[str, Any], path: Path, key: str) -> Part:
    """The part ``name`` of the study file ``path`` from its table ``t`` (the study's keys merged in)."""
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
        raise ScenarioError(src, f"{key}.sets", f"expected a list of \"key=value\" strings, got {shown(sets)}")
    for ov in sets:
        try:
            parse_set(ov)
        except ScenarioError as exc:
            raise ScenarioError(src, f"{key}.sets", str(exc)) from None
        check_not_swept(ov.partition("=")[0], set_value(ov), src, "set", f"{key}.sets ({oneline_short(ov)})")
    grid_raw = t.get("grid", {})
    if not isinstance(grid_raw, dict):
        raise ScenarioError(src, f"{key}.grid", "expected a table of key = [values]")
    grid: dict[str, tuple[Any, ...]] = {}
    for given, vals in grid_raw.items():
        gk = canonical_key(given, f"{src}: {key}.grid")
        if gk in grid:                  # the same key spelt two ways (a[0].b, a.0.b)
            raise ScenarioError(src, f"{key}.grid.{gk}", f"given twice ({given!r} is the same key)")
        if not isinstance(vals, list) or not vals:
            raise ScenarioError(src, f"{key}.grid.{gk}", f"expected a non-empty list of values, got {shown(vals)}")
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
