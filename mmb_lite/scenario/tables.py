"""The tables of a scenario file: each table's keys declared once (:class:`~mmb_lite.params.Param`
tuples, from which validation, the resolved TOML and docs/scenarios.md are derived), the
frozen dataclass each table becomes, and :class:`Scenario`, the validated whole.

One concept, the scenario's schema, in one module: a table's keys and its dataclass are the
same declaration (``@table(PARAMS)``), so they stay side by side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import tomli_w

from ..params import REQUIRED, Param, Table, table, validate_table
from ..plugins import Registry, registry
from ..robot import RobotSpec

# --------------------------------------------------------------------------- the keys of each table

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
    Param("name", str, "", "what [behavior] inputs call it (default: its chemical's name, the detector the reward units "
          "read); a second detector of a chemical needs a name of its own"),
    Param("position", float, (0.0, 0.0), "where it sits on the body (m, body frame: x forward, y left); the field is "
          "read there", low=-10.0, high=10.0, shape=2),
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
    Param("stop_after_change_cycles", int, 0, "with faults placed after convergence: stop N cycles after the last change, its own cycle "
          "counted, re-learnt or not (0: stop once the learner has left convergence and converged again after it)", low=0, high=100000),
    Param("force_k", int, None, "instantiation k (1-based) tried in every cycle instead of one drawn from p; the learner "
          "still updates p by the verdicts (unset: drawn)", low=1),
    Param("start", float, (0.0, 0.0, 0.0), "start x, y (m) and heading (deg)", low=-1e4, high=1e4, shape=3),
    Param("start_jitter", float, (0.0, 0.0), "new start each cycle: uniform +/- position (m), +/- heading (deg)", low=0.0, high=1e4, shape=2),
)
TOP_LEVEL = ("scenario", "world", "sensors", "robot", "cpg", "locomotion", "behavior",
             "reward", "learner", "critic", "protocol", "backend")


# --------------------------------------------------------------------------- the tables

@table(SCENARIO_PARAMS)
class Meta(Table):
    """The ``[scenario]`` table: what the scenario is called and how it runs by default."""


@table(CHEMICAL_COMMON)
class Chemical(Table):
    """One ``[[world.chemicals]]`` table; ``params`` are the field plugin's own keys."""

    params: Mapping[str, Any]


@table(WORLD_PARAMS)
class World(Table):
    """The ``[world]`` table and its chemicals."""

    chemicals: tuple[Chemical, ...]


@table(FAULT_PARAMS)
class Fault(Table):
    """One scheduled fault of a detector."""


@table(SENSOR_PARAMS[:3])
class Sensor(Table):
    """One ``[[sensors]]`` table: a detector (:mod:`mmb_lite.world.sensors`).

    ``name`` and ``position`` come after ``faults`` among the fields, with their declared
    defaults, so ``Sensor(chemical, noise_std, relative_noise, faults)`` is a detector at the
    body's centre under its chemical's name; ``PARAMS`` is every key of the table."""

    faults: tuple[Fault, ...]
    name: str = SENSOR_PARAMS[3].default
    position: tuple[float, ...] = SENSOR_PARAMS[4].default


setattr(Sensor, "PARAMS", SENSOR_PARAMS)      # every key of the table (the fields: see the docstring)


@table(CPG_COMMON)
class CPGSpec(Table):
    """The ``[cpg]`` table; ``params`` are the CPG plugin's own keys."""

    params: Mapping[str, Any]


@table(LOCOMOTION_PARAMS)
class Locomotion(Table):
    """The ``[locomotion]`` table."""


@table(BEHAVIOR_COMMON)
class BehaviorSpec(Table):
    """The ``[behavior]`` table; ``params`` are the behaviour plugin's own keys."""

    params: Mapping[str, Any]


@table(REWARD_PARAMS)
class RewardSpec(Table):
    """The ``[reward]`` table; ``instantiations`` is None unless the file lists them."""

    instantiations: tuple[tuple[int, ...], ...] | None


@table(LEARNER_COMMON)
class LearnerSpec(Table):
    """The ``[learner]`` table; ``params`` are the learner plugin's own keys."""

    params: Mapping[str, Any]


@table(CRITIC_COMMON)
class CriticSpec(Table):
    """The ``[critic]`` table; ``params`` are the critic plugin's own keys."""

    params: Mapping[str, Any]


@table(PROTOCOL_PARAMS)
class Protocol(Table):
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
        """The detector of ``chemical`` the reward units read, named after it (an exact,
        fault-free one at the body's centre if none is declared)."""
        for s in self.sensors:
            if s.name == chemical:
                return s
        return Sensor(chemical, 0.0, 0.0, (), name=chemical)

    def detectors(self) -> list[Sensor]:
        """Every detector, in the order the readings come in: each chemical's own
        (:meth:`sensor`), in the chemicals' order, then the other named ones as declared."""
        chemicals = [c.name for c in self.world.chemicals]
        return [self.sensor(c) for c in chemicals] + [s for s in self.sensors if s.name not in chemicals]

    def backend_params(self, name: str, reg: Registry | None = None) -> dict[str, Any]:
        """The validated ``[backend.NAME]`` table, defaults filled in."""
        if name in self.backends:
            return dict(self.backends[name])
        reg = reg or registry()
        return validate_table({}, reg.params("backends", name, self.source, "backend"), self.source, f"backend.{name}")

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scenario as plain TOML-able data (defaults included)."""
        from .writing import to_dict

        return to_dict(self)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def replace(self, overrides: Sequence[str], reg: Registry | None = None) -> "Scenario":
        """A new scenario with ``key.path=value`` overrides applied and validated."""
        from .loading import from_dict

        return from_dict(self.to_dict(), source=self.source, overrides=overrides, reg=reg)
