"""Validation: plain data (as read from TOML) into the frozen tables of a
:class:`~.tables.Scenario`. Unknown keys, wrong types, out-of-range numbers, unknown
plugins and references to chemicals that do not exist raise
:class:`~mmb_lite.errors.ScenarioError` naming the file, the key path and what was
expected; a plugin's own keys are validated against its ``PARAMS``.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Iterator, Mapping

from ..errors import ScenarioError
from ..grammar import check_name
from ..params import Param, validate_table
from ..plugins import Registry
from ..robot import ROBOT_PARAMS, RobotSpec
from .limits import MAX_INSTANTIATIONS, check_limits
from .tables import (BEHAVIOR_COMMON, CHEMICAL_COMMON, CPG_COMMON, CRITIC_COMMON, FAULT_PARAMS, LEARNER_COMMON,
                     LOCOMOTION_PARAMS, PROTOCOL_PARAMS, REWARD_PARAMS, SCENARIO_PARAMS, SENSOR_PARAMS, TOP_LEVEL,
                     WORLD_PARAMS, BehaviorSpec, Chemical, CPGSpec, CriticSpec, Fault, LearnerSpec, Locomotion, Meta,
                     Protocol, RewardSpec, Scenario, Sensor, World)


def _table(raw: Mapping, key: str, source: str, required: bool = False) -> dict:
    if key not in raw:
        if required:
            raise ScenarioError(source, key, "missing table")
        return {}
    value = raw[key]
    if not isinstance(value, dict):
        raise ScenarioError(source, key, f"expected a table, got {type(value).__name__}")
    return value


def _array_tables(items: list, source: str, name: str) -> Iterator[tuple[str, dict]]:
    """(key, table) of each item of the array of tables ``name`` (key ``name[i]``); an item
    that is not a table is an error naming its key."""
    for i, table in enumerate(items):
        key = f"{name}[{i}]"
        if not isinstance(table, dict):
            raise ScenarioError(source, key, "expected a table")
        yield key, table


def _plugin_table(table: dict, common: tuple[Param, ...], group: str, source: str, key: str,
                  reg: Registry) -> tuple[dict, dict]:
    """Validate a table that names a plugin: common keys plus the plugin's own PARAMS."""
    plugin_keys = {p.name for p in common}
    head = validate_table({k: v for k, v in table.items() if k in plugin_keys}, common, source, key)
    name_key = "plugin" if "plugin" in head else "field"
    cls = reg.load(group, head[name_key], source, f"{key}.{name_key}")
    params = tuple(getattr(cls, "PARAMS", ()))
    own = validate_table({k: v for k, v in table.items() if k not in plugin_keys}, params, source, key,
                         owner=f" for {group} plugin {head[name_key]!r}")
    check = getattr(cls, "check_params", None)
    if check is not None:       # a plugin's own consistency check, e.g. "no limit cycle"
        try:
            check({**head, **own})
        except ValueError as exc:
            raise ScenarioError(source, key, str(exc)) from None
    return head, own


def build(raw: dict, source: str, reg: Registry) -> Scenario:
    """The :class:`Scenario` of ``raw``, every table validated (see the module's docstring)."""
    for key in raw:
        if key not in TOP_LEVEL:
            raise ScenarioError(source, key, f"unknown table (known: {', '.join(TOP_LEVEL)})")

    meta = Meta(**validate_table(_table(raw, "scenario", source, required=True), SCENARIO_PARAMS, source, "scenario"))
    reg.load("backends", meta.backend, source, "scenario.backend")

    # world and chemicals
    world_raw = _table(raw, "world", source, required=True)
    world_head = validate_table({k: v for k, v in world_raw.items() if k != "chemicals"}, WORLD_PARAMS, source, "world")
    chem_raw = world_raw.get("chemicals")
    if not isinstance(chem_raw, list) or not chem_raw:
        raise ScenarioError(source, "world.chemicals", "expected at least one [[world.chemicals]] table")
    chemicals: list[Chemical] = []
    for key, chem_table in _array_tables(chem_raw, source, "world.chemicals"):
        head, own = _plugin_table(chem_table, CHEMICAL_COMMON, "fields", source, key, reg)
        if head["name"] in {c.name for c in chemicals}:
            raise ScenarioError(source, f"{key}.name", f"duplicate chemical name {head['name']!r}")
        if "/" in head["name"] or not head["name"].strip():
            raise ScenarioError(source, f"{key}.name", f"expected a name without '/', got {head['name']!r}")
        chemicals.append(Chemical(**head, params=MappingProxyType(own)))
    world = World(**world_head, chemicals=tuple(chemicals))
    names = [c.name for c in chemicals]

    def need_chemical(name: str, key: str) -> None:
        if name not in names:
            raise ScenarioError(source, key, f"expected the name of a chemical ({', '.join(names)}), got {name!r}")

    # sensors
    sensors_raw = raw.get("sensors", [])
    if not isinstance(sensors_raw, list):
        raise ScenarioError(source, "sensors", "expected [[sensors]] tables")
    sensors: list[Sensor] = []
    for key, sensor_table in _array_tables(sensors_raw, source, "sensors"):
        head = validate_table({k: v for k, v in sensor_table.items() if k != "faults"}, SENSOR_PARAMS, source, key)
        need_chemical(head["chemical"], f"{key}.chemical")
        head["name"] = head["name"] or head["chemical"]
        if head["name"] in {s.name for s in sensors}:
            if "name" in sensor_table:
                raise ScenarioError(source, f"{key}.name", f"a second detector named {head['name']!r}")
            raise ScenarioError(source, f"{key}.chemical", f"a second detector for {head['chemical']!r} "
                                                           "(give each a name of its own)")
        if head["name"] in names and head["name"] != head["chemical"]:
            raise ScenarioError(source, f"{key}.name", f"{head['name']!r} is another chemical's name; "
                                                       f"a detector of {head['chemical']!r} needs a name of its own")
        if head["name"] != head["chemical"]:
            check_name(head["name"], source, f"{key}.name")
        faults_raw = sensor_table.get("faults", [])
        if not isinstance(faults_raw, list):
            raise ScenarioError(source, f"{key}.faults", "expected a list of fault tables")
        faults = tuple(Fault(**validate_table(f, FAULT_PARAMS, source, f"{key}.faults[{j}]"))
                       for j, f in enumerate(faults_raw))
        sensors.append(Sensor(faults=faults, **head))

    robot = RobotSpec.from_table(validate_table(_table(raw, "robot", source), ROBOT_PARAMS, source, "robot"))

    head, own = _plugin_table(_table(raw, "cpg", source), CPG_COMMON, "cpg", source, "cpg", reg)
    cpg = CPGSpec(**head, params=MappingProxyType(own))

    locomotion = Locomotion(**validate_table(_table(raw, "locomotion", source), LOCOMOTION_PARAMS, source, "locomotion"))

    head, own = _plugin_table(_table(raw, "behavior", source, required=True), BEHAVIOR_COMMON, "behaviors", source, "behavior", reg)
    if not head["inputs"]:
        raise ScenarioError(source, "behavior.inputs", "expected at least one chemical name")
    detectors = names + [s.name for s in sensors if s.name not in names]
    for i, name in enumerate(head["inputs"]):
        if name not in detectors:
            raise ScenarioError(source, f"behavior.inputs[{i}]", f"expected the name of a chemical or a detector "
                                                                 f"({', '.join(detectors)}), got {name!r}")
    check = getattr(reg.load("behaviors", head["plugin"], source, "behavior.plugin"), "check_detectors", None)
    if check is not None:       # a behaviour's rule on what its inputs read, e.g. tropotaxis: one chemical, left and right
        where = {n: (n, (0.0, 0.0)) for n in names} | {s.name: (s.chemical, tuple(s.position)) for s in sensors}
        try:
            check(tuple(head["inputs"]), where)
        except ValueError as exc:
            raise ScenarioError(source, "behavior", str(exc)) from None
    behavior = BehaviorSpec(**head, params=MappingProxyType(own))

    reward = _build_reward(_table(raw, "reward", source, required=True), names, source)
    check_limits(meta, reward, source)

    head, own = _plugin_table(_table(raw, "learner", source), LEARNER_COMMON, "learners", source, "learner", reg)
    learner = LearnerSpec(**head, params=MappingProxyType(own))

    head, own = _plugin_table(_table(raw, "critic", source), CRITIC_COMMON, "critics", source, "critic", reg)
    critic = CriticSpec(**head, params=MappingProxyType(own))

    protocol = Protocol(**validate_table(_table(raw, "protocol", source), PROTOCOL_PARAMS, source, "protocol"))
    if not protocol.continue_after_convergence and any(f.after_convergence_cycles >= 0 for s in sensors for f in s.faults):
        raise ScenarioError(source, "protocol.continue_after_convergence",
                            "must be true when a fault is placed after convergence (faults[].after_convergence_cycles)")
    if protocol.stop_after_change_cycles and not any(f.after_convergence_cycles >= 0 for s in sensors for f in s.faults):
        raise ScenarioError(source, "protocol.stop_after_change_cycles",
                            "counts cycles after a fault placed after convergence (faults[].after_convergence_cycles): there is none")

    if protocol.force_k is not None:
        from ..learning.reward import count_instantiations

        m = len(reward.instantiations) if reward.instantiations is not None else count_instantiations(reward.units)
        if protocol.force_k > m:
            raise ScenarioError(source, "protocol.force_k", f"expected an instantiation k in 1..{m}, got {protocol.force_k}")

    backends = {}
    for name, backend_table in _table(raw, "backend", source).items():
        params = reg.params("backends", name, source, f"backend.{name}")
        backends[name] = MappingProxyType(validate_table(backend_table, params, source, f"backend.{name}"))

    return Scenario(meta, world, tuple(sensors), robot, cpg, locomotion, behavior, reward, learner,
                    critic, protocol, MappingProxyType(backends), source)


def _build_reward(table: dict, chemicals: list[str], source: str) -> RewardSpec:
    from ..learning.reward import exclusivity_violation, parse_unit

    head = validate_table({k: v for k, v in table.items() if k != "instantiations"}, REWARD_PARAMS, source, "reward")
    units = head["units"]
    if not units:
        raise ScenarioError(source, "reward.units", "expected at least one basic reward unit")
    for i, unit in enumerate(units):
        key = f"reward.units[{i}]"
        try:
            chem, _ = parse_unit(unit)
        except ValueError as exc:
            raise ScenarioError(source, key, str(exc)) from None
        if chem not in chemicals:
            raise ScenarioError(source, key, f"unit {unit!r} names no chemical (chemicals: {', '.join(chemicals)})")
    if len(set(units)) != len(units):
        raise ScenarioError(source, "reward.units", "expected distinct units")
    inst = None
    if "instantiations" in table:
        rows = table["instantiations"]
        if not isinstance(rows, list) or not rows:
            raise ScenarioError(source, "reward.instantiations", "expected a non-empty list of 0/1 vectors")
        if len(rows) > MAX_INSTANTIATIONS:
            raise ScenarioError(source, "reward.instantiations", f"{len(rows)} vectors: more than {MAX_INSTANTIATIONS}")
        out: list[tuple[int, ...]] = []
        for i, row in enumerate(rows):
            key = f"reward.instantiations[{i}]"
            if (not isinstance(row, list) or len(row) != len(units)
                    or any(isinstance(a, bool) or a not in (0, 1) for a in row)):
                raise ScenarioError(source, key, f"instantiation k = {i + 1}: expected a list of {len(units)} zeros and ones "
                                                 f"(one per unit), got {row!r}")
            row = tuple(int(a) for a in row)
            if not any(row):
                raise ScenarioError(source, key, f"the all-zero instantiation (k = {i + 1}) carries no reward signal")
            clash = exclusivity_violation(units, row)
            if clash:
                raise ScenarioError(source, key, f"instantiation k = {i + 1} violates the exclusivity rule: {clash[0]!r} and "
                                                 f"{clash[1]!r} together")
            if row in out:
                raise ScenarioError(source, key, f"duplicate instantiation {list(row)}: k = {i + 1} is k = {out.index(row) + 1}")
            out.append(row)
        inst = tuple(out)
    return RewardSpec(**head, instantiations=inst)
