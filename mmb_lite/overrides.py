"""The ``--set key.path=value`` language: overriding one value of a scenario's raw data.

A path is dot-separated table keys with optional list indices, e.g. ``learner.beta``,
``world.chemicals[0].sigma`` (or ``world.chemicals.0.sigma``). The value is read as a
TOML value (``0.3``, ``[1, 2]``, ``true``, ``"x"``); a bare word that is not valid TOML
is taken as a string (``learner.plugin=lri``); anything else, or text after the value
(a ``# comment`` included), is an error. Missing tables are created; list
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
_BARE_WORD = re.compile(r"^[A-Za-z0-9_.+-]+$")


def toml_limit(exc: BaseException) -> str:
    """What a TOML text too deep or too large to read ran into, in a user's words."""
    if isinstance(exc, RecursionError):
        return "nested too deeply"
    return f"a value beyond what can be read: {str(exc).splitlines()[0][:120]}"


def shorten(text: str, n: int = 80) -> str:
    """``text``, cut to ``n`` characters for an error line."""
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"


def _one_value(text: str) -> bool:
    """True if ``text`` is one value and nothing after it (a ``# comment`` would swallow
    the closing bracket)."""
    try:
        return len(tomllib.loads(f"v = [{text}]")["v"]) == 1
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        return _BARE_WORD.match(text) is not None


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
    key = key.strip(" ")                # spaces around a key are fine, a newline or a tab is not
    if not sep or not key or not key.isprintable():
        raise ScenarioError(source, "", f"--set {ov!r}: expected key.path=value")
    text = text.strip()
    try:
        parsed = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        if not _BARE_WORD.match(text):
            raise ScenarioError(f"--set {shorten(ov)}", key, "expected one TOML value (a number, true/false, "
                                "a quoted string, [a list] or {a = table}) or a bare word") from None
        parsed = {"v": text}  # a bare word, e.g. learner.plugin=lri
    except (RecursionError, ValueError) as exc:     # nested thousands deep; a 5000-digit integer
        raise ScenarioError(f"--set {shorten(ov)}", key, f"not a usable value ({toml_limit(exc)})") from None
    if set(parsed) != {"v"} or not _one_value(text):
        raise ScenarioError(f"--set {shorten(ov)}", key, "expected one value; text follows it")
    value = parsed["v"]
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
