"""Plugin registry over entry-point groups.

Every component that a scenario names by a string — backend, CPG, behavior, learner,
chemical field, critic — is a plugin found through an entry point of one of
:data:`GROUPS`. The built-ins are declared in mmb-lite's own ``pyproject.toml`` exactly as
a third-party package declares its own, e.g.::

    [project.entry-points."mmb_lite.backends"]
    mybackend = "my_package.backend:MyBackend"

A plugin is a class with a ``PARAMS`` tuple of :class:`mmb_lite.params.Param` (what its
scenario table accepts) and a one-line docstring. Loading is lazy: nothing is imported
until a name is resolved, so a planar run never imports dartpy.

To try a plugin without packaging it (a test's fake backend, a notebook's new field),
:func:`registered` adds it to the process-wide registry for the length of a ``with`` block.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from importlib import metadata
from typing import Any, Iterable, Iterator

from .errors import UnknownPluginError
from .params import Param

GROUPS = ("backends", "cpg", "behaviors", "learners", "fields", "critics")
"""Group short names; the entry-point group is ``mmb_lite.<name>``."""


@dataclass(frozen=True)
class PluginInfo:
    group: str
    name: str
    target: str          # "module:attr"
    distribution: str    # which installed distribution provides it


class Registry:
    """The plugins of every group.

    Parameters
    ----------
    entry_points : iterable of importlib.metadata.EntryPoint, optional
        Use exactly these (tests hand in fake ones); by default the installed
        distributions' entry points are read.
    """

    def __init__(self, entry_points: Iterable[metadata.EntryPoint] | None = None):
        if entry_points is None:           # every distribution's entry points read once, not once per group
            installed = metadata.entry_points()
            entry_points = [ep for g in GROUPS for ep in installed.select(group=f"mmb_lite.{g}")]
        self._eps: dict[str, dict[str, metadata.EntryPoint]] = {g: {} for g in GROUPS}
        for ep in entry_points:
            group = ep.group.removeprefix("mmb_lite.")
            if group in self._eps:
                self._eps[group].setdefault(ep.name, ep)
        self._loaded: dict[tuple[str, str], Any] = {}

    def names(self, group: str) -> list[str]:
        """The plugin names of ``group``, sorted."""
        return sorted(self._eps[group])

    def info(self, group: str, name: str) -> PluginInfo:
        ep = self._entry(group, name)
        d = getattr(ep, "dist", None)
        dist = d.name if d is not None else "?"
        return PluginInfo(group, name, ep.value, dist)

    def load(self, group: str, name: str, source: str = "<plugins>", key: str = "") -> Any:
        """The plugin class ``name`` of ``group``; imported on first use.

        Raises :class:`UnknownPluginError` naming ``source`` and ``key`` and listing the
        names available in the group.
        """
        ep = self._entry(group, name, source, key)
        if (group, name) not in self._loaded:
            self._loaded[(group, name)] = ep.load()
        return self._loaded[(group, name)]

    def params(self, group: str, name: str, source: str = "<plugins>", key: str = "") -> tuple[Param, ...]:
        return tuple(getattr(self.load(group, name, source, key), "PARAMS", ()))

    def _entry(self, group: str, name: str, source: str = "<plugins>", key: str = "") -> metadata.EntryPoint:
        if group not in self._eps:
            raise UnknownPluginError(source, key, f"unknown plugin group {group!r} (groups: {', '.join(GROUPS)})")
        try:
            return self._eps[group][name]
        except (KeyError, TypeError):
            avail = ", ".join(self.names(group)) or "none installed"
            raise UnknownPluginError(
                source, key, f"unknown {group} plugin {name!r} (available: {avail})"
            ) from None


_default: Registry | None = None


def registry() -> Registry:
    """The process-wide registry of installed plugins (built on first use)."""
    global _default
    if _default is None:
        _default = Registry()
    return _default


@contextlib.contextmanager
def registered(group: str, name: str, target: str) -> Iterator[PluginInfo]:
    """Within the ``with`` block, ``name`` is a plugin of ``group`` (a short name of
    :data:`GROUPS`) whose class is ``target`` (``"module:attr"``, importable), exactly as if
    an installed package declared that entry point; on leaving the block the process-wide
    registry is again what it was (the plugin is unregistered)::

        with plugins.registered("backends", "nanbot", "nan_backend:NaNBackend"):
            cli.main(["run", "scenarios/paper_exp1.toml", "--backend", "nanbot", "--out", "nan"])

    A process forked inside the block (the workers of ``mmb-lite sweep --jobs N``) has the
    plugin too. Raises :class:`UnknownPluginError` for a group that does not exist and
    :class:`ValueError` for a name the group already has (an installed plugin is never
    shadowed).
    """
    global _default
    before = _default
    current = registry()
    if group not in GROUPS:
        raise UnknownPluginError("plugins.registered", "",
                                 f"unknown plugin group {group!r} (groups: {', '.join(GROUPS)})")
    if name in current.names(group):
        raise ValueError(f"{group} plugin {name!r} is already registered ({current.info(group, name).target})")
    extra = metadata.EntryPoint(name=name, value=target, group=f"mmb_lite.{group}")
    _default = Registry([ep for g in GROUPS for ep in current._eps[g].values()] + [extra])
    try:
        yield _default.info(group, name)
    finally:
        _default = before
