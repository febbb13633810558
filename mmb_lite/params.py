"""Declared parameters: what every plugin and every scenario table accepts.

A plugin lists its parameters as a tuple of :class:`Param`; the scenario validator
checks a third-party plugin's parameters exactly as strictly as a built-in's.

>>> p = Param("beta", float, 0.5, "reward step of eq. (2)", low=0, high=1, low_open=True, high_open=True)
>>> p.check(0.25, "f.toml", "learner.beta")
0.25
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Iterable, Mapping, TypeVar

from .errors import ScenarioError

_TYPE_NAMES = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}


@dataclass(frozen=True)
class Param:
    """One declared parameter.

    ``type`` is ``float``, ``int``, ``bool`` or ``str``; ``shape`` makes it a fixed-length
    list of that type (``shape=2`` for ``[x, y]``) and ``shape=-1`` a list of any length.
    ``low``/``high`` bound numbers (inclusive unless ``low_open``/``high_open``);
    ``choices`` restricts strings. ``default=REQUIRED`` makes the key mandatory.
    """

    name: str
    type: type
    default: Any
    doc: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    shape: int | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def describe(self) -> str:
        """What is expected, in words (used in error messages and `mmb-lite plugins`)."""
        base = _TYPE_NAMES[self.type]
        if self.choices:
            base = "one of " + ", ".join(repr(c) for c in self.choices)
        elif self.low is not None or self.high is not None:
            lo = "-inf" if self.low is None else _fmt(self.low)
            hi = "inf" if self.high is None else _fmt(self.high)
            lb = "(" if (self.low_open or self.low is None) else "["
            rb = ")" if (self.high_open or self.high is None) else "]"
            base = f"{base} in {lb}{lo}, {hi}{rb}"
        if self.shape == -1:
            return f"a list of {_plural(base)}"
        if self.shape is not None:
            return f"a list of {self.shape} {_plural(base)}"
        return base

    def check(self, value: Any, source: str, key: str) -> Any:
        """Return ``value`` validated (ints widened to floats, lists to tuples)."""
        if self.shape is not None:
            if not isinstance(value, (list, tuple)) or (
                self.shape >= 0 and len(value) != self.shape
            ):
                raise ScenarioError(source, key, f"expected {self.describe()}, got {_show(value)}")
            return tuple(self._check_scalar(v, source, key, value) for v in value)
        return self._check_scalar(value, source, key, value)

    def _check_scalar(self, v: Any, source: str, key: str, whole: Any) -> Any:
        bad = ScenarioError(source, key, f"expected {self.describe()}, got {_show(whole)}")
        if self.type is bool:
            if not isinstance(v, bool):
                raise bad
            return v
        if self.type is str:
            if not isinstance(v, str) or (self.choices and v not in self.choices):
                raise bad
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise bad
        if self.type is int:
            if isinstance(v, float):
                if not v.is_integer():
                    raise bad
                v = int(v)
        else:
            v = float(v)
            if not math.isfinite(v):
                raise bad
        if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
            raise bad
        if self.high is not None and (v > self.high or (self.high_open and v == self.high)):
            raise bad
        return v


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


def with_defaults(params: Iterable[Param], given: Mapping[str, Any], owner: str) -> dict[str, Any]:
    """A plugin's keyword arguments with the defaults its ``PARAMS`` declare filled in.

    The one place a plugin's defaults come from: its constructor takes ``**params`` and
    calls this. Unknown or missing (``REQUIRED``) names raise :class:`TypeError`, as a
    Python signature would.
    """
    params = tuple(params)
    names = {p.name for p in params}
    unknown = sorted(set(given) - names)
    if unknown:
        raise TypeError(f"{owner} got unexpected parameter(s) {', '.join(unknown)} (known: {', '.join(sorted(names))})")
    out = {p.name: given.get(p.name, p.default) for p in params}
    missing = [k for k, v in out.items() if v is REQUIRED]
    if missing:
        raise TypeError(f"{owner} missing required parameter(s) {', '.join(missing)}")
    return out


def validate_table(
    table: Mapping[str, Any],
    params: Iterable[Param],
    source: str,
    prefix: str,
    owner: str = "",
) -> dict[str, Any]:
    """Check a TOML table against declared parameters; fill defaults; reject unknown keys."""
    if not isinstance(table, Mapping):
        raise ScenarioError(source, prefix, f"expected a table, got {_show(table)}")
    params = tuple(params)
    known = {p.name: p for p in params}
    for key in table:
        if key not in known:
            names = ", ".join(sorted(known)) or "none"
            raise ScenarioError(source, _join(prefix, key), f"unknown key{owner} (known keys: {names})")
    out: dict[str, Any] = {}
    for p in params:
        if p.name in table:
            out[p.name] = p.check(table[p.name], source, _join(prefix, p.name))
        elif p.required:
            raise ScenarioError(source, _join(prefix, p.name), f"missing; expected {p.describe()}")
        else:
            out[p.name] = p.default
    return out


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _fmt(x: float) -> str:
    return f"{x:g}"


def _plural(s: str) -> str:
    for art in ("a ", "an "):
        if s.startswith(art):
            word, _, rest = s[len(art):].partition(" ")
            return f"{word}s {rest}".strip()
    return s


def _show(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


class Table:
    """The base of a class :func:`table` makes: a frozen dataclass of its declared keys.

    The fields come from ``PARAMS`` when the class is made, so a type checker cannot see
    them: to it an instance's declared keys are ``Any`` and its constructor takes any
    arguments (the fields a class annotates itself are typed as written).
    """

    PARAMS: ClassVar[tuple[Param, ...]]

    if TYPE_CHECKING:
        __dataclass_fields__: ClassVar[dict[str, Any]]

        def __init__(self, *args: Any, **kwargs: Any) -> None: ...

        def __getattr__(self, name: str) -> Any: ...


T = TypeVar("T", bound=Table)


def table(params: Iterable[Param]) -> Callable[[type[T]], type[T]]:
    """Class decorator for a subclass of :class:`Table`: a frozen dataclass whose fields
    are ``params`` (in order).

    The parameters are the one declaration of a scenario table: the dataclass's fields,
    the validation (:func:`validate_table`), the TOML writing (:func:`table_values`) and
    the reference in docs/scenarios.md all come from them. Fields the class annotates
    itself (e.g. a plugin's ``params``) follow the declared ones; without such fields the
    trailing optional keys have their declared defaults.
    """
    params = tuple(params)

    def make(cls: type[T]) -> type[T]:
        own = dict(cls.__dict__.get("__annotations__", {}))
        cls.__annotations__ = {**{p.name: _annotation(p) for p in params}, **own}
        cls.PARAMS = params
        if not own:             # trailing optional keys keep their declared defaults
            for p in reversed(params):
                if p.required:
                    break
                setattr(cls, p.name, p.default)
        return dataclass(frozen=True)(cls)

    return make


def table_values(obj: Any) -> dict[str, Any]:
    """The declared values of a :func:`table` instance, by name, in declaration order."""
    return {p.name: getattr(obj, p.name) for p in type(obj).PARAMS}


def _annotation(p: Param) -> str:
    name = p.type.__name__
    return name if p.shape is None else f"tuple[{name}, ...]"
