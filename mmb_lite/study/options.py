"""The checks of a sweep's options, wherever they are given (``--grid`` and ``--set`` on the
command line, a study file's ``grid`` and ``sets``): keys and values in the grammar of
:mod:`mmb_lite.grammar`, each grid key once, and never ``scenario.seed`` or
``scenario.backend``, which a sweep sets per cell."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from ..errors import ScenarioError
from ..grammar import canonical_key, check_value, parse_key, parse_set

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


def set_value(ov: str) -> list[Any]:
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
        check_not_swept(ov.partition("=")[0], set_value(ov), f"--set {oneline_short(ov)}", "set")
    return tuple(out)


def oneline_short(text: str, n: int = 80) -> str:
    """``text`` cut to ``n`` characters, its unprintable characters escaped: one line of a message."""
    text = text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"
    return "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in text)
