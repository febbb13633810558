"""The ``--set key.path=value`` language: overriding one value of a scenario's raw data.

A path is dot-separated table keys with optional list indices, e.g. ``learner.beta``,
``world.chemicals[0].sigma`` (or ``world.chemicals.0.sigma``). The value is read as a
TOML value (``0.3``, ``[1, 2]``, ``true``, ``"x"``); anything that is not valid TOML is
taken as a bare string (``learner.plugin=lri``). Missing tables are created; list
elements must exist. Errors are :class:`~mmb_lite.errors.ScenarioError` naming the
override.

>>> raw = {"learner": {"beta": 0.5}}
>>> apply_override(raw, "learner.beta=0.3", "f.toml")
'learner.beta'
>>> raw
{'learner': {'beta': 0.3}}
"""

from __future__ import annotations

import re
import tomllib
from typing import Any

from .errors import ScenarioError

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def split_key(key: str, source: str, ov: str) -> list[str | int]:
    """The path ``key`` as table keys (str) and list indices (int)."""
    parts: list[str | int] = []
    for seg in key.split("."):
        m = _SEGMENT.match(seg)
        if m:
            parts.append(m.group(1))
            parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
        elif seg.isdigit() and parts:
            parts.append(int(seg))
        else:
            raise ScenarioError(source, "", f"--set {ov}: expected key.path=value with key segments like 'learner.beta' or 'world.chemicals[0].sigma'")
    return parts


def apply_override(raw: dict, ov: str, source: str) -> str:
    """Apply ``ov`` (``key.path=value``) to ``raw`` in place; returns the path it set."""
    key, sep, text = ov.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(source, "", f"--set {ov!r}: expected key.path=value")
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()  # a bare word, e.g. learner.plugin=lri
    parts = split_key(key, source, ov)
    node: Any = raw
    path = ""
    for i, part in enumerate(parts[:-1]):
        path = _path(path, part)
        nxt = parts[i + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise ScenarioError(f"{source} (--set {ov})", path, "no such list element")
            node = node[part]
        else:
            if not isinstance(node, dict):
                raise ScenarioError(f"{source} (--set {ov})", path, "not a table")
            node = node.setdefault(part, [] if isinstance(nxt, int) else {})
    last = parts[-1]
    path = _path(path, last)
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ScenarioError(f"{source} (--set {ov})", path, "no such list element")
        node[last] = value
    else:
        if not isinstance(node, dict):
            raise ScenarioError(f"{source} (--set {ov})", path, "not a table")
        node[last] = value
    return path


def _path(path: str, part: str | int) -> str:
    if isinstance(part, int):
        return f"{path}[{part}]"
    return f"{path}.{part}" if path else part
