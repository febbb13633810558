"""Writing a scenario: a :class:`~.tables.Scenario` back into plain TOML-able data, every
default filled in (the ``scenario.toml`` a run saves is this, through ``tomli_w``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

from ..params import Table, table_values

if TYPE_CHECKING:
    from .tables import Scenario


def _plain(v: Any) -> Any:
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items() if x is not None}
    return v


def to_dict(sc: Scenario) -> dict[str, Any]:
    """The fully resolved scenario ``sc`` as plain data: lists, tables, no ``None``."""
    def plugin_table(spec: Table) -> dict[str, Any]:       # the common keys, then the plugin's own
        return {**table_values(spec), **spec.params}

    d: dict[str, Any] = {
        "scenario": table_values(sc.meta),
        "world": {**table_values(sc.world), "chemicals": [plugin_table(c) for c in sc.world.chemicals]},
        "sensors": [{**table_values(s), "faults": [table_values(f) for f in s.faults]} for s in sc.sensors],
        "robot": table_values(sc.robot),
        "cpg": plugin_table(sc.cpg),
        "locomotion": table_values(sc.locomotion),
        "behavior": plugin_table(sc.behavior),
        "reward": table_values(sc.reward),
        "learner": plugin_table(sc.learner),
        "critic": plugin_table(sc.critic),
        "protocol": table_values(sc.protocol),
        "backend": {k: dict(v) for k, v in sc.backends.items()},
    }
    if sc.reward.instantiations is not None:
        d["reward"]["instantiations"] = [list(r) for r in sc.reward.instantiations]
    for s in d["sensors"]:
        if not s["faults"]:
            del s["faults"]
    if not d["sensors"]:
        del d["sensors"]
    if not d["backend"]:
        del d["backend"]
    return _plain(d)
