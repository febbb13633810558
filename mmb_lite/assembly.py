"""Build the components of a scenario from their plugins.

Each function takes a validated :class:`~mmb_lite.scenario.Scenario` and returns a
ready component; plugins are resolved through the registry, so a third-party plugin
named in a scenario is built exactly like a built-in one.
"""

from __future__ import annotations

from .control.cpg import FixedStepCPG
from .control.replay import OrbitReplay
from .cosim import CoSimulation
from .learning.reward import RewardSet
from .plugins import Registry, registry
from .rng import Streams
from .scenario import Scenario
from .world.sensors import Detector, Senses


def fields(sc: Scenario, reg: Registry | None = None) -> dict:
    """Chemical name -> field object."""
    reg = reg or registry()
    return {c.name: reg.load("fields", c.field)(**c.params) for c in sc.world.chemicals}


def senses(sc: Scenario, streams: Streams, reg: Registry | None = None) -> Senses:
    """Every detector (:meth:`Scenario.detectors <mmb_lite.scenario.Scenario.detectors>`: a
    chemical's own, then the other named ones), each with its own noise stream, keyed by its name."""
    fs = fields(sc, reg)
    return Senses([Detector(s.chemical, fs[s.chemical], s, streams.generator(f"sensor:{s.name}"), name=s.name)
                   for s in sc.detectors()])


def reward_set(sc: Scenario) -> RewardSet:
    return RewardSet(sc.reward.units, sc.reward.instantiations, sc.reward.intensity_floor)


def cpg(sc: Scenario, reg: Registry | None = None):
    """The CPG plugin; wrapped in :class:`~mmb_lite.control.replay.OrbitReplay` when
    ``[cpg] replay`` is on and the CPG is a fixed-step one."""
    reg = reg or registry()
    c = reg.load("cpg", sc.cpg.plugin)(gait=sc.cpg.gait, cycle_s=sc.cpg.cycle_s, **sc.cpg.params)
    if sc.cpg.replay and isinstance(c, FixedStepCPG):
        c = OrbitReplay(c)
    return c


def backend(sc: Scenario, name: str | None = None, reg: Registry | None = None):
    """The physics backend ``name`` (default: the scenario's), built from ``[robot]``."""
    reg = reg or registry()
    source, key = ("--backend", "") if name else (sc.source, "scenario.backend")   # blame who named it
    name = name or sc.meta.backend
    cls = reg.load("backends", name, source, key)
    return cls(sc.robot, **sc.backend_params(name, reg))


def cosimulation(sc: Scenario, backend_name: str | None = None, reg: Registry | None = None,
                 streams: Streams | None = None) -> CoSimulation:
    """Backend + CPG + locomotion, the CPG started from the ``cpg`` stream and locked."""
    streams = streams or Streams(sc.meta.seed)
    c = cpg(sc, reg)
    c.reset(streams.generator("cpg"))
    c.advance(10 * sc.cpg.cycle_s)
    return CoSimulation(backend(sc, backend_name, reg), c, sc.locomotion)


def behavior(sc: Scenario, streams: Streams, reg: Registry | None = None):
    reg = reg or registry()
    cls = reg.load("behaviors", sc.behavior.plugin)
    return cls(n_inputs=len(sc.behavior.inputs), rng=streams.generator("behavior"), **sc.behavior.params)


def learner(sc: Scenario, M: int, streams: Streams, reg: Registry | None = None):
    reg = reg or registry()
    cls = reg.load("learners", sc.learner.plugin)
    return cls(M, streams.generator("learner"), sc.learner.stop_probability, **sc.learner.params)


def critic(sc: Scenario, reg: Registry | None = None):
    reg = reg or registry()
    cls = reg.load("critics", sc.critic.plugin)
    return cls(sc.protocol.d_threshold_m, sc.protocol.t_max_s, **sc.critic.params)
