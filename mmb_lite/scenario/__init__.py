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

The package: :mod:`.tables` (each table's keys and dataclass, and :class:`Scenario`),
:mod:`.validation` (plain data into the tables), :mod:`.limits` (what a scenario may not
exceed), :mod:`.loading` (a file or text with overrides) and :mod:`.writing` (back to
plain data and TOML).
"""

from ..errors import ScenarioError
from .limits import MAX_FILE_BYTES, MAX_INSTANTIATIONS, MAX_SEED, check_limits, check_seed
from .loading import from_dict, load, loads
from .tables import (BEHAVIOR_COMMON, CHEMICAL_COMMON, CPG_COMMON, CRITIC_COMMON, FAULT_PARAMS, LEARNER_COMMON,
                     LOCOMOTION_PARAMS, PROTOCOL_PARAMS, REWARD_PARAMS, SCENARIO_PARAMS, SENSOR_PARAMS, TOP_LEVEL,
                     WORLD_PARAMS, BehaviorSpec, Chemical, CPGSpec, CriticSpec, Fault, LearnerSpec, Locomotion, Meta,
                     Protocol, RewardSpec, Scenario, Sensor, World)

__all__ = [
    "Scenario", "ScenarioError", "load", "loads", "from_dict", "check_seed", "check_limits",
    "MAX_FILE_BYTES", "MAX_SEED", "MAX_INSTANTIATIONS",
    "Meta", "World", "Chemical", "Sensor", "Fault", "CPGSpec", "Locomotion", "BehaviorSpec", "RewardSpec",
    "LearnerSpec", "CriticSpec", "Protocol",
    "SCENARIO_PARAMS", "WORLD_PARAMS", "CHEMICAL_COMMON", "SENSOR_PARAMS", "FAULT_PARAMS", "CPG_COMMON",
    "LOCOMOTION_PARAMS", "BEHAVIOR_COMMON", "REWARD_PARAMS", "LEARNER_COMMON", "CRITIC_COMMON",
    "PROTOCOL_PARAMS", "TOP_LEVEL",
]
