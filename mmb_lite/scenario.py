"""Scenario files: TOML in, validated frozen dataclasses out.

A scenario is the whole description of an experiment — world, sensors, robot, the
controller plugins, the reward set, the learner and the protocol — and the same file
runs on every backend. Loading is strict: an unknown key, a wrong type, a non-finite or
out-of-range number, a reference to a chemical that does not exist or an unknown plugin
name raises :class:`~mmb_lite.errors.ScenarioError` with one line naming the file, the
key path and what was expected.

>>> from mmb_lite.scenario import load
>>> sc = load("scenarios/paper_exp1.toml", overrides=["learner.beta=0.3"])  # doctest: +SKIP
>>> sc.learner.params["beta"]                                              # doctest: +SKIP
0.3
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import tomli_w

from .errors import ScenarioError
from .grammar import apply_override, check_name, shorten, toml_limit
from .params import REQUIRED, Param, table, table_values, validate_table
from .plugins import Registry, registry
from .robot import ROBOT_PARAMS, RobotSpec

# --------------------------------------------------------------------------- schemas

SCENARIO_PARAMS = (
    Param("name", str, REQUIRED, "scenario name (used for the run directory)"),
    Param("seed", int, 1, "root seed of every random stream", low=0),
    Param("backend", str, "planar", "default physics backend; --backend overrides"),
    Param("description", str, "", "one paragraph on what the scenario shows"),
)
WORLD_PARAMS = (Param("target", float, REQUIRED, "target position (m)", low=-1e4, high=1e4, shape=2),)
CHEMICAL_COMMON = (
    Param("name", str, REQUIRED, "what sensors, inputs and reward units call it"),
    Param("field", str, REQUIRED, "field plugin (group mmb_lite.fields)"),
)
SENSOR_PARAMS = (
    Param("chemical", str, REQUIRED, "the chemical this detector reads"),
    Param("noise_std", float, 0.0, "std of additive gaussian noise on each reading", low=0.0, high=1e6),
    Param("relative_noise", float, 0.0, "std of multiplicative noise (fraction of the reading)", low=0.0, high=10.0),
)
FAULT_PARAMS = (
    Param("kind", str, REQUIRED, "dead (reads 0), stuck (holds its last reading), drift (offset grows by `value` per s), bias (offset `value`), "
          "invert (reads `value` - reading: the source at the target seen as a sink)",
          choices=("dead", "stuck", "drift", "bias", "invert")),
    Param("start_cycle", int, 1, "first learning cycle (1-based) with the fault", low=1),
    Param("start_time_s", float, 0.0, "simulated experiment time from which the fault acts", low=0.0),
    Param("value", float, 0.0, "bias offset, drift rate per second, or invert's background level", low=-1e6, high=1e6),
    # faults placed relative to the learner's convergence (what the memory study needs); -1 = off
    Param("after_convergence_cycles", int, -1, "begin N cycles after the learner first converged (-1: off)", low=-1),
    Param("end_after_reconvergence_cycles", int, -1,
          "end N cycles after the learner converged again after the fault began (-1: never)", low=-1),
)
CPG_COMMON = (
    Param("plugin", str, "cnn", "CPG plugin (group mmb_lite.cpg)"),
    Param("gait", str, "tripod", "phase template", choices=("tripod", "ripple", "wave")),
    Param("cycle_s", float, 2.0 / 3.0, "leg cycle time (s)", low=0.05, high=20.0),
    Param("replay", bool, True, "replay the CPG's float orbit once it repeats (a fixed-step CPG without inputs only; the same numbers, bit for bit)"),
)
LOCOMOTION_PARAMS = (
    Param("stride_amplitude_deg", float, 25.0, "coxa protraction amplitude, +/- about lateral (deg)", low=1.0, high=60.0),
    Param("turn_tolerance_deg", float, 3.0, "turn in place until the measured heading is this close (deg)", low=0.1, high=90.0),
    Param("turn_timeout_s", float, 4.0, "longest turn in place before striding anyway (s)", low=0.0, high=60.0),
    Param("heading_gain", float, 4.0, "steering per radian of heading error while striding", low=0.0, high=100.0),
    Param("max_stride_asymmetry", float, 0.5, "largest left/right stride difference while striding (fraction)", low=0.0, high=1.0),
)
BEHAVIOR_COMMON = (
    Param("plugin", str, "motor_map", "behavior plugin (group mmb_lite.behaviors)"),
    Param("inputs", str, REQUIRED, "chemicals the behavior reads (normalised by each field's peak)", shape=-1),
)
REWARD_PARAMS = (
    Param("units", str, REQUIRED, 'basic reward units, e.g. "I1" or "1/I1"', shape=-1),
    Param("intensity_floor", float, 1e-3, "readings are floored here before r or 1/r is formed", low=0.0, high=1.0, low_open=True),
)
LEARNER_COMMON = (
    Param("plugin", str, "lrp", "learning automaton (group mmb_lite.learners)"),
    Param("stop_probability", float, 0.9, "learning stops when some p_k exceeds this", low=0.0, high=1.0, low_open=True, high_open=True),
)
CRITIC_COMMON = (Param("plugin", str, "distance", "critic (group mmb_lite.critics)"),)
PROTOCOL_PARAMS = (
    Param("epochs", int, 100, "Motor Map training epochs per learning cycle (paper: N = 100)", low=1, high=100000),
    Param("leg_cycles_per_epoch", int, 4, "decisions (turn + one stride) per epoch (paper: 4)", low=1, high=10000),
    Param("t_max_s", float, 25.0, "evaluation time of the critic (s)", low=0.0, high=1e5, low_open=True),
    Param("d_threshold_m", float, 1.0, "critic's success distance (m)", low=0.0, high=1e4, low_open=True),
    Param("max_cycles", int, 60, "cap on learning cycles", low=1, high=100000),
    Param("continue_after_convergence", bool, False, "keep running to max_cycles: the winner is used until it fails, then learning resumes"),
    Param("after_change", str, "continue", "when a sensor fault begins or ends: continue from the current p (the paper's memory) "
          "or restart from uniform p", choices=("continue", "restart")),
    Param("start", float, (0.0, 0.0, 0.0), "start x, y (m) and heading (deg)", low=-1e4, high=1e4, shape=3),
    Param("start_jitter", float, (0.0, 0.0), "new start each cycle: uniform +/- position (m), +/- heading (deg)", low=0.0, high=1e4, shape=2),
)
TOP_LEVEL = ("scenario", "world", "sensors", "robot", "cpg", "locomotion", "behavior",
             "reward", "learner", "critic", "protocol", "backend")


# --------------------------------------------------------------------------- tables

@table(SCENARIO_PARAMS)
class Meta:
    """The ``[scenario]`` table: what the scenario is called and how it runs by default."""


@table(CHEMICAL_COMMON)
class Chemical:
    """One ``[[world.chemicals]]`` table; ``params`` are the field plugin's own keys."""

    params: Mapping[str, Any]


@table(WORLD_PARAMS)
class World:
    """The ``[world]`` table and its chemicals."""

    chemicals: tuple[Chemical, ...]


@table(FAULT_PARAMS)
class Fault:
    """One scheduled fault of a detector."""


@table(SENSOR_PARAMS)
class Sensor:
    """One ``[[sensors]]`` table."""

    faults: tuple[Fault, ...]


@table(CPG_COMMON)
class CPGSpec:
    """The ``[cpg]`` table; ``params`` are the CPG plugin's own keys."""

    params: Mapping[str, Any]


@table(LOCOMOTION_PARAMS)
class Locomotion:
    """The ``[locomotion]`` table."""


@table(BEHAVIOR_COMMON)
class BehaviorSpec:
    """The ``[behavior]`` table; ``params`` are the behaviour plugin's own keys."""

    params: Mapping[str, Any]


@table(REWARD_PARAMS)
class RewardSpec:
    """The ``[reward]`` table; ``instantiations`` is None unless the file lists them."""

    instantiations: tuple[tuple[int, ...], ...] | None


@table(LEARNER_COMMON)
class LearnerSpec:
    """The ``[learner]`` table; ``params`` are the learner plugin's own keys."""

    params: Mapping[str, Any]


@table(CRITIC_COMMON)
class CriticSpec:
    """The ``[critic]`` table; ``params`` are the critic plugin's own keys."""

    params: Mapping[str, Any]


@table(PROTOCOL_PARAMS)
class Protocol:
    """The ``[protocol]`` table."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build it with :func:`load`, :func:`loads` or :func:`from_dict`."""

    meta: Meta
    world: World
    sensors: tuple[Sensor, ...]
    robot: RobotSpec
    cpg: CPGSpec
    locomotion: Locomotion
    behavior: BehaviorSpec
    reward: RewardSpec
    learner: LearnerSpec
    critic: CriticSpec
    protocol: Protocol
    backends: Mapping[str, Mapping[str, Any]]
    source: str = "<dict>"

    @property
    def name(self) -> str:
        return self.meta.name

    def sensor(self, chemical: str) -> Sensor:
        """The detector of ``chemical`` (an exact, fault-free one if none is declared)."""
        for s in self.sensors:
            if s.chemical == chemical:
                return s
        return Sensor(chemical, 0.0, 0.0, ())

    def backend_params(self, name: str, reg: Registry | None = None) -> dict[str, Any]:
        """The validated ``[backend.NAME]`` table, defaults filled in."""
        if name in self.backends:
            return dict(self.backends[name])
        reg = reg or registry()
        return validate_table({}, reg.params("backends", name, self.source, "backend"), self.source, f"backend.{name}")

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scenario as plain TOML-able data (defaults included)."""
        return _to_dict(self)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def replace(self, overrides: Sequence[str], reg: Registry | None = None) -> "Scenario":
        """A new scenario with ``key.path=value`` overrides applied and validated."""
        return from_dict(self.to_dict(), source=self.source, overrides=overrides, reg=reg)


# --------------------------------------------------------------------------- loading

def load(path: str | Path, overrides: Sequence[str] = (), reg: Registry | None = None) -> Scenario:
    """Read and validate a scenario file; ``overrides`` are ``key.path=value`` strings."""
    from .files import FileError, MissingFile, read_text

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
    raw = copy.deepcopy(dict(raw))
    applied: dict[str, str] = {}
    for ov in overrides:
        key = apply_override(raw, ov, source)
        applied[key] = ov
    try:
        return _build(raw, source, reg)
    except ScenarioError as exc:
        for key, ov in applied.items():
            if exc.key == key or exc.key.startswith(key + ".") or exc.key.startswith(key + "["):
                raise type(exc)(f"{source} (--set {shorten(ov)})", exc.key, exc.expected) from None
        table = exc.key.split(".")[0].split("[")[0]
        for key, ov in applied.items():       # e.g. --set learner.plugin=lri and the file's gamma
            if key.split(".")[0].split("[")[0] == table:
                raise type(exc)(f"{source} (after --set {shorten(ov)})", exc.key, exc.expected) from None
        raise


# --------------------------------------------------------------------------- limits

MAX_FILE_BYTES = 16 * 2**20        # a scenario or study file (they are a few kB)
MAX_SEED = 2**63 - 1
MAX_INSTANTIATIONS = 10_000


def check_seed(seed: Any, source: str, key: str = "") -> int:
    """The one check of a root seed, wherever it comes from: ``mmb-lite run --seed``, a
    scenario's ``scenario.seed`` and every seed of a sweep (``--seeds``, a study file's
    ``seeds``): an integer in 0 .. ``MAX_SEED``, so that every run a sweep makes can be made
    again with ``mmb-lite run`` and its seed fits the TOML integers of ``scenario.toml``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        if isinstance(seed, int) and not isinstance(seed, bool) and abs(seed).bit_length() > 128:
            got = f"an integer of {abs(seed).bit_length()} bits"
        else:
            got = shorten(repr(seed) if not isinstance(seed, int) else str(seed))
        raise ScenarioError(source, key, f"expected an integer in 0 .. 2^63-1, got {got}")
    return seed


def check_limits(meta: "Meta", reward: "RewardSpec", source: str) -> None:
    """What makes a run misplaced or explode, refused before any work:
    ``scenario.name`` is a name (:func:`mmb_lite.grammar.check_name`: it names the run
    directory and is typed on command lines, so ``-x`` is refused at load), the seed
    fits TOML's integers, and the reward set is not larger than ``MAX_INSTANTIATIONS``
    (counted, not enumerated)."""
    from .learning.reward import count_instantiations, parse_unit

    check_name(meta.name, source, "scenario.name")
    check_seed(meta.seed, source, "scenario.seed")
    if reward.instantiations is None:
        m = count_instantiations(reward.units)
    else:
        m = len(reward.instantiations)
    if m > MAX_INSTANTIATIONS:
        chems = ", ".join(dict.fromkeys(parse_unit(u)[0] for u in reward.units))
        raise ScenarioError(source, "reward.units", f"{m} instantiations of units ({', '.join(reward.units)}) "
                            f"over chemicals ({chems}): more than {MAX_INSTANTIATIONS}; use fewer units "
                            "or list the instantiations to try")


def _table(raw: Mapping, key: str, source: str, required: bool = False) -> dict:
    if key not in raw:
        if required:
            raise ScenarioError(source, key, "missing table")
        return {}
    value = raw[key]
    if not isinstance(value, dict):
        raise ScenarioError(source, key, f"expected a table, got {type(value).__name__}")
    return value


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


def _build(raw: dict, source: str, reg: Registry) -> Scenario:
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
    chemicals = []
    for i, chem_table in enumerate(chem_raw):
        key = f"world.chemicals[{i}]"
        if not isinstance(chem_table, dict):
            raise ScenarioError(source, key, "expected a table")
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
    sensors = []
    for i, sensor_table in enumerate(sensors_raw):
        key = f"sensors[{i}]"
        if not isinstance(sensor_table, dict):
            raise ScenarioError(source, key, "expected a table")
        head = validate_table({k: v for k, v in sensor_table.items() if k != "faults"}, SENSOR_PARAMS, source, key)
        need_chemical(head["chemical"], f"{key}.chemical")
        if head["chemical"] in {s.chemical for s in sensors}:
            raise ScenarioError(source, f"{key}.chemical", f"a second detector for {head['chemical']!r}")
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
    for i, name in enumerate(head["inputs"]):
        need_chemical(name, f"behavior.inputs[{i}]")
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

    backends = {}
    for name, backend_table in _table(raw, "backend", source).items():
        params = reg.params("backends", name, source, f"backend.{name}")
        backends[name] = MappingProxyType(validate_table(backend_table, params, source, f"backend.{name}"))

    return Scenario(meta, world, tuple(sensors), robot, cpg, locomotion, behavior, reward, learner,
                    critic, protocol, MappingProxyType(backends), source)


def _build_reward(table: dict, chemicals: list[str], source: str) -> RewardSpec:
    from .learning.reward import exclusivity_violation, parse_unit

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
        out = []
        for i, row in enumerate(rows):
            key = f"reward.instantiations[{i}]"
            if (not isinstance(row, list) or len(row) != len(units)
                    or any(isinstance(a, bool) or a not in (0, 1) for a in row)):
                raise ScenarioError(source, key, f"expected a list of {len(units)} zeros and ones (one per unit), got {row!r}")
            row = tuple(int(a) for a in row)
            if not any(row):
                raise ScenarioError(source, key, "the all-zero instantiation carries no reward signal")
            clash = exclusivity_violation(units, row)
            if clash:
                raise ScenarioError(source, key, f"violates the exclusivity rule: {clash[0]!r} and {clash[1]!r} together")
            if row in out:
                raise ScenarioError(source, key, f"duplicate instantiation {list(row)}")
            out.append(row)
        inst = tuple(out)
    return RewardSpec(**head, instantiations=inst)


# --------------------------------------------------------------------------- writing

def _plain(v: Any) -> Any:
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items() if x is not None}
    return v


def _to_dict(sc: Scenario) -> dict[str, Any]:
    def plugin_table(spec) -> dict[str, Any]:       # the common keys, then the plugin's own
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
