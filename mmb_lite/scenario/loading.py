"""Reading a scenario: a file or TOML text, with ``key.path=value`` overrides
(:func:`mmb_lite.grammar.apply_override`), into a validated :class:`~.tables.Scenario`; an
error raised by a key an override set names the override."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..errors import ScenarioError
from ..grammar import apply_override, shorten, toml_limit
from ..plugins import Registry, registry
from .limits import MAX_FILE_BYTES
from .tables import Scenario
from .validation import build


def load(path: str | Path, overrides: Sequence[str] = (), reg: Registry | None = None) -> Scenario:
    """Read and validate a scenario file; ``overrides`` are ``key.path=value`` strings."""
    from ..files import FileError, MissingFile, read_text

    path = Path(path)
    source = str(path)
    try:
        text = read_text(path, MAX_FILE_BYTES)      # a regular file only: a FIFO is refused, never waited on
    except MissingFile:
        raise ScenarioError(source, "", "no such scenario file") from None
    except FileError as exc:
        why = exc.expected
        if why.endswith(", not a file"):                # "is a folder, not a file"
            why = f"not a regular file ({why[3:-len(', not a file')]})"
        raise ScenarioError(source, "", why) from None
    return loads(text, source=source, overrides=overrides, reg=reg)


def loads(text: str, source: str = "<string>", overrides: Sequence[str] = (), reg: Registry | None = None) -> Scenario:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(source, "", f"not valid TOML ({exc})") from None
    except (RecursionError, ValueError) as exc:    # nested thousands deep; a 5000-digit integer
        raise ScenarioError(source, "", f"not a usable TOML file ({toml_limit(exc)})") from None
    return from_dict(raw, source=source, overrides=overrides, reg=reg)


def from_dict(raw: Mapping[str, Any], source: str = "<dict>", overrides: Sequence[str] = (),
              reg: Registry | None = None) -> Scenario:
    """Validate plain data (as read from TOML) into a :class:`Scenario`."""
    reg = reg or registry()
    data: dict[str, Any] = copy.deepcopy(dict(raw))
    applied: dict[str, str] = {}
    for ov in overrides:
        key = apply_override(data, ov, source)
        applied[key] = ov
    try:
        return build(data, source, reg)
    except ScenarioError as exc:
        for key, ov in applied.items():
            if exc.key == key or exc.key.startswith(key + ".") or exc.key.startswith(key + "["):
                raise type(exc)(f"{source} (--set {shorten(ov)})", exc.key, exc.expected) from None
        table = exc.key.split(".")[0].split("[")[0]
        for key, ov in applied.items():       # e.g. --set learner.plugin=lri and the file's gamma
            if key.split(".")[0].split("[")[0] == table:
                raise type(exc)(f"{source} (after --set {shorten(ov)})", exc.key, exc.expected) from None
        raise
