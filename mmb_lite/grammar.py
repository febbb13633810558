"""The key, value and name language of the command line and of study files.

One small grammar, used by every place that reads it: ``--set KEY=VALUE`` (every command
that takes a scenario), ``--grid KEY=V1,V2,...`` (``mmb-lite sweep``), a study file's
``sets`` and ``grid``, and every name a user gives or the toolkit makes (scenario, study,
part, cell). What ``--set`` accepts, ``--grid`` accepts, spelt the same way.

**A key** is a path into a scenario's tables: table keys (letters, digits and ``_``, not
starting with a digit) joined by dots, and list indices either in brackets or as a
segment of digits. Both spellings are one key; :func:`format_key` writes the bracket one::

    key      = segment ("." segment)*
    segment  = word ("[" digits "]")*  |  digits        (digits: not the first segment)
    word     = [A-Za-z_][A-Za-z0-9_]*

**A value** is one TOML value (``0.3``, ``-1``, ``inf``, ``true``, ``"a string"``,
``[1, 2]``, ``{plugin = "lri", beta = 0.4}``) or a *bare word* of letters, digits and
``_ . + -`` that is not TOML, read as a string (``lri``, ``wave``). Nothing may follow the
value (a ``# comment`` neither). TOML dates and times are not scenario values: quote them.
**A list of values** (``--grid``) is values separated by commas outside brackets, braces
and quotes (``1,2``, ``lrp,lri``, ``[1, 0],[2, 0]``, ``"a,b","c"``); each is read as one
value exactly as ``--set`` reads it, and no value may be listed twice.

**A name** (scenario, study, part, cell) names a folder and is typed as a command-line
argument, so it is 1 to :data:`MAX_NAME` characters of letters, digits and ``_ . - + =``,
starting with a letter, a digit or ``_``: never ``-x`` (an option), ``.`` / ``..`` or a
hidden file, never a ``/``, a space or a control character.

Every error is a :class:`~mmb_lite.errors.ScenarioError`: one line naming the text.

One concept over some 300 lines: the grammar above, keys, values and names together,
because ``--set``, ``--grid`` and a study file must read them by the same rules.

>>> parse_key("world.chemicals.0.sigma") == parse_key("world.chemicals[0].sigma")
True
>>> format_key(parse_key("world.chemicals.0.sigma"))
'world.chemicals[0].sigma'
>>> parse_value("0.3"), parse_value("lri"), parse_value("[1, 2]"), parse_value('"a b"')
(0.3, 'lri', [1, 2], 'a b')
>>> parse_set("learner.beta=0.3 # why")
Traceback (most recent call last):
mmb_lite.errors.ScenarioError: --set learner.beta=0.3 # why: learner.beta: expected one value; text follows it
>>> parse_values('1,2.5,lri,[1, 0],"a,b"')
(1, 2.5, 'lri', [1, 0], 'a,b')
>>> parse_set("world.chemicals.0.sigma=2")
('world.chemicals[0].sigma', 2)
>>> parse_grid("world.chemicals.0.sigma=1,2")
('world.chemicals[0].sigma', (1, 2))
>>> override_text("learner.plugin", "lri")
'learner.plugin="lri"'
>>> check_name("paper_exp1", "f.toml", "scenario.name")
'paper_exp1'
>>> check_name("-x", "f.toml", "scenario.name")  # doctest: +ELLIPSIS
Traceback (most recent call last):
mmb_lite.errors.ScenarioError: f.toml: scenario.name: expected a name of letters, digits and _ . - + = ..., got '-x'
>>> raw = {"learner": {"beta": 0.5}}
>>> apply_override(raw, "learner.beta=0.3", "f.toml")
'learner.beta'
>>> raw
{'learner': {'beta': 0.3}}
"""

from __future__ import annotations

import datetime
import math
import re
import tomllib
from typing import Any, Mapping

import tomli_w

from .errors import ScenarioError

#: the longest name (scenario, study, part, cell): a run directory's name adds the backend
#: and the seed to a scenario's, and a cell's id grid values to a part's
MAX_NAME = 100

_WORD = r"[A-Za-z_][A-Za-z0-9_]*"
_SEGMENT = re.compile(rf"({_WORD})((?:\[[0-9]+\])*)|([0-9]+)")
_BARE_WORD = re.compile(r"[A-Za-z0-9_.+-]+")
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+=-]*")
_MAX_INDEX_DIGITS = 9

KEY_HINT = "a key like learner.beta or world.chemicals[0].sigma (or world.chemicals.0.sigma)"
NAME_RULE = (f"letters, digits and _ . - + = that starts with a letter, a digit or _, at most {MAX_NAME} "
             "characters (it names a folder and is typed as an argument)")

Path = tuple[str | int, ...]


# --------------------------------------------------------------------------- text for messages

def shorten(text: str, n: int = 80) -> str:
    """``text``, cut to ``n`` characters for an error line."""
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"


def shown(value: Any, n: int = 80) -> str:
    """``value`` quoted in an error line: its ``repr`` cut to ``n`` characters, a list of more
    than 20 values counted, an integer too large to print said to be one."""
    try:
        text = repr(value) if not isinstance(value, list) or len(value) <= 20 else f"a list of {len(value)} values"
    except ValueError:                  # an integer of thousands of digits
        text = f"a {type(value).__name__} too large to print"
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"


def toml_limit(exc: BaseException) -> str:
    """What a TOML text too deep or too large to read ran into, in a user's words."""
    if isinstance(exc, RecursionError):
        return "nested too deeply"
    return f"a value beyond what can be read: {str(exc).splitlines()[0][:120]}"


# --------------------------------------------------------------------------- keys

def parse_key(text: str, source: str = "--set") -> Path:
    """The key ``text`` as table keys (str) and list indices (int); spaces around it are
    ignored. ``"world.chemicals[0].sigma"`` and ``"world.chemicals.0.sigma"`` both give
    ``("world", "chemicals", 0, "sigma")``."""
    key = text.strip(" ") if isinstance(text, str) else text
    parts: list[str | int] = []
    ok = isinstance(key, str) and bool(key)
    for seg in key.split(".") if ok else ():
        m = _SEGMENT.fullmatch(seg)
        if not m or (m.group(3) is not None and not parts):
            ok = False
            break
        digits = [m.group(3)] if m.group(3) is not None else re.findall(r"\[([0-9]+)\]", m.group(2))
        if any(len(d) > _MAX_INDEX_DIGITS for d in digits):
            raise ScenarioError(source, "", f"{shorten(repr(text))}: a list index of more than "
                                f"{_MAX_INDEX_DIGITS} digits")
        if m.group(1) is not None:
            parts.append(m.group(1))
        parts.extend(int(d) for d in digits)
    if not ok:
        shown = shorten(repr(text)) if isinstance(text, str) else repr(type(text).__name__)
        raise ScenarioError(source, "", f"{shown}: expected {KEY_HINT}")
    return tuple(parts)


def format_key(path: Path) -> str:
    """The one spelling of a key: dots between table keys, list indices in brackets."""
    out = ""
    for part in path:
        out = f"{out}[{part}]" if isinstance(part, int) else f"{out}.{part}" if out else part
    return out


def canonical_key(text: str, source: str = "--grid") -> str:
    """``format_key(parse_key(text))``: the key as the tables, cell ids and messages spell it."""
    return format_key(parse_key(text, source))


# --------------------------------------------------------------------------- values

def parse_value(text: str, source: str = "--set", key: str = "", label: str = "") -> Any:
    """One value: a TOML value, or a bare word (a string); see the module docstring.
    ``source`` and ``key`` say where it was given; ``label`` (the value among others) starts
    the message of an error."""
    where = f"{label}: " if label else ""
    text = text.strip()
    if not text:
        raise ScenarioError(source, key, "expected a value after '='")
    try:
        parsed = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        if not _BARE_WORD.fullmatch(text):
            raise ScenarioError(source, key, f"{where}expected one TOML value (a number, true/false, a quoted "
                                "string, [a list] or {a = table}) or a bare word of letters, digits and "
                                "_ . + - (quote any other string)") from None
        return text                                 # a bare word, e.g. learner.plugin=lri
    except (RecursionError, ValueError) as exc:     # nested thousands deep; a 5000-digit integer
        raise ScenarioError(source, key, f"{where}not a usable value ({toml_limit(exc)})") from None
    if set(parsed) != {"v"} or not _one_value(text):
        raise ScenarioError(source, key, f"{where}expected one value; text follows it")
    check_value(parsed["v"], source, key)
    return parsed["v"]


def _one_value(text: str) -> bool:
    """True if ``text`` is one value and nothing after it (a ``# comment`` would swallow
    the closing bracket)."""
    try:
        return len(tomllib.loads(f"v = [{text}]")["v"]) == 1
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        return False


def check_value(value: Any, source: str, key: str = "") -> Any:
    """``value`` if it is a scenario value (what :func:`toml_value` writes): no TOML date
    or time anywhere in it."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, (datetime.date, datetime.time)):     # datetime is a date
            raise ScenarioError(source, key, f"{v.isoformat()} is a TOML date or time, not a scenario value "
                                "(quote it for a string)")
        if isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, dict):
            stack.extend(v.values())
    return value


def split_values(text: str) -> list[str]:
    """``text`` cut at the commas outside brackets, braces and quoted strings."""
    items, depth, start, i, n = [], 0, 0, 0, len(text)
    while i < n:
        c = text[i]
        if c in "\"'":
            quote = c * 3 if text.startswith(c * 3, i) else c
            i += len(quote)
            while i < n and not text.startswith(quote, i):
                i += 2 if c == '"' and text[i] == "\\" else 1
            i += len(quote)
            continue
        if c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
        i += 1
    items.append(text[start:])
    return items


def parse_values(text: str, source: str = "--grid", key: str = "") -> tuple[Any, ...]:
    """Comma-separated values (``1,2``, ``lrp,lri``, ``[1, 0],[2, 0]``), each read by
    :func:`parse_value`; at least one, none listed twice (``0.5`` and ``5e-1`` are one)."""
    if not text.strip():
        raise ScenarioError(source, key, "expected at least one value after '='")
    values = []
    seen: set[str] = set()
    for item in split_values(text):
        if not item.strip():
            raise ScenarioError(source, key, "an empty value (two commas, or one at an end)")
        v = parse_value(item, source, key, shorten(repr(item.strip()), 40))
        if toml_value(v) in seen:       # the cells of both would be one run
            raise ScenarioError(source, key, f"a value is listed twice ({shorten(toml_value(v))}): every cell "
                                "must be a distinct run")
        seen.add(toml_value(v))
        values.append(v)
    return tuple(values)


def toml_value(v: Any) -> str:
    """``v`` as an inline TOML value: the text :func:`parse_value` reads back to ``v``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and math.isnan(v):
            return "nan"
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return tomli_w.dumps({"v": v})[4:].rstrip("\n")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{tomli_w.dumps({k: 0}).split(' = ')[0]} = {toml_value(x)}"
                               for k, x in v.items()) + "}"
    raise TypeError(f"not a TOML value: {v!r}")


# --------------------------------------------------------------------------- KEY=VALUE

def _assignment(text: str, flag: str, want: str) -> tuple[str, str, str]:
    """``(key, value text, source)`` of ``KEY=...``; the source names the option and its text."""
    if not isinstance(text, str):
        raise ScenarioError(flag, "", f"expected {want}, got {type(text).__name__}")
    source = f"{flag} {shorten(text)}"
    key, sep, rest = text.partition("=")
    if not sep or not key.strip(" "):
        raise ScenarioError(source, "", f"expected {want}")
    return canonical_key(key, source), rest, source


def parse_set(text: str, flag: str = "--set") -> tuple[str, Any]:
    """``KEY=VALUE`` (``--set``, a study file's ``sets``) -> (the key's one spelling, the value)."""
    key, rest, source = _assignment(text, flag, "key.path=value")
    return key, parse_value(rest, source, key)


def parse_grid(text: str, flag: str = "--grid") -> tuple[str, tuple[Any, ...]]:
    """``KEY=V1,V2,...`` (``--grid``) -> (the key's one spelling, the values)."""
    key, rest, source = _assignment(text, flag, "key.path=V1,V2,...")
    return key, parse_values(rest, source, key)


def override_text(key: str, value: Any) -> str:
    """The ``--set`` text that sets ``key`` to ``value`` (how a sweep's cell sets its grid values)."""
    return f"{key}={toml_value(value)}"


def apply_override(raw: dict, ov: str, source: str) -> str:
    """Apply ``ov`` (``key.path=value``) to the raw scenario data ``raw`` in place and return
    the key it set. Missing tables are created; list elements must exist."""
    key, value = parse_set(ov)
    parts = parse_key(key)
    where = f"{source} (--set {shorten(ov)})"
    node: Any = raw
    for i, part in enumerate(parts):
        path = format_key(parts[:i + 1])
        last = i == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise ScenarioError(where, path, "no such list element")
            if last:
                node[part] = value
            else:
                node = node[part]
        else:
            if not isinstance(node, dict):
                raise ScenarioError(where, path, "not a table")
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, [] if isinstance(parts[i + 1], int) else {})
    return key


# --------------------------------------------------------------------------- names

def is_name(text: Any) -> bool:
    """Whether ``text`` is a name (see the module docstring)."""
    return isinstance(text, str) and len(text) <= MAX_NAME and _NAME.fullmatch(text) is not None


def check_name(text: Any, source: str, key: str = "") -> str:
    """``text`` if it is a name (scenario, study, part, cell), else a :class:`ScenarioError`
    naming it: ``source`` and ``key`` say where it was given."""
    if not is_name(text):
        shown = shorten(repr(text)) if isinstance(text, str) else f"{shorten(repr(text))} ({type(text).__name__})"
        raise ScenarioError(source, key, f"expected a name of {NAME_RULE}, got {shown}")
    return text
