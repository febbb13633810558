"""The paper's protocol: learning the structure of the reward function (Sec. III-B).

"At each MMB reward function learning step, the reward function learning system has to:
select a reward function form; train the Motor Map with the selected reward function;
evaluate the critic signal; update reward-generation rule." One such step is a *learning
cycle*, :meth:`Experiment.run_cycle`::

    k = select()                                  alpha_k drawn from p (the winner, once converged)
    start = protocol.start + jitter               the cycle's one learning example
    train(k, start)                               Motor Map reset at the start's input; `epochs`
                                                  epochs (paper: N = 100), each from the start, of
                                                  `leg_cycles_per_epoch` decisions (paper: 4):
                                                  y = map.act(x); dR = R_k(after) - R_k(before), eq. (1);
                                                  map.learn(x, winner, y, dR)
    evaluate(start)                               the trained map from the same start, no learning,
                                                  no exploration, up to t_max
    success = critic(distance to the target)
    update(k, success)                            eq. (2) on a success, eq. (3) on a failure

:meth:`Experiment.run` repeats cycles until some p_k > ``stop_probability`` (paper: 0.9)
or ``max_cycles``. With ``continue_after_convergence`` the run goes on to ``max_cycles``:
the winner is used (no update while it succeeds, "learning stops"); its first failure
updates p by eq. (3) and learning resumes from the current probabilities (the paper's
memory) — how a sensor fault is recovered from.

This module is the protocol only. Recording a run into its directory, the progress bar and
resuming a killed run are :mod:`mmb_lite.run` (``resume`` is importable from here too);
the records a cycle and a run produce are :mod:`mmb_lite.outcome` and :mod:`mmb_lite.record`.
``k`` is 1-based (alpha_k, the paper's numbering) in everything a cycle returns and every
method takes or returns (``run_cycle(c, k=2)``, ``Experiment(..., force_k=2)``, ``select``,
``train``, ``update``, ``reward``); only inside the learner plugin is it an index into p,
k - 1.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import assembly, training
from .errors import ScenarioError, SimulationError
from .outcome import TRACE_EVERY
from .plugins import Registry, registry
from .record import Cycle
from .rng import Streams
from .run import recording, resume  # noqa: F401  (resume: mmb_lite.experiment.resume, as the CLI imports it)
from .runlog import RunWriter
from .scenario import Scenario


class Experiment:
    """One run of the protocol on one backend with one seed.

    An Experiment is one run: it owns the run's random streams and the components' state,
    so build a new one for another seed or backend. ``run(out=...)`` writes the run
    directory cycle by cycle; after a kill, :func:`resume` on that directory reaches the
    uninterrupted result. ``run_cycle(c)`` runs one learning cycle alone (lessons, tests) and
returns its :class:`~mmb_lite.record.Cycle`; ``run_cycle(c, k=K)`` tries instantiation K
(1-based) instead of drawing one, and ``force_k=K`` does so in every cycle of the run (the
automaton still updates p by the verdicts: how a lesson looks at one reward function); it is
the scenario's ``protocol.force_k``, written into the run's scenario.toml, so a resumed run
keeps it.

    >>> exp = Experiment(load("scenarios/paper_exp1.toml"), backend="planar", seed=3)  # doctest: +SKIP
    >>> summary = exp.run(out="runs/demo")                                            # doctest: +SKIP
    >>> summary = resume("runs/demo")          # after a kill: the same result     # doctest: +SKIP
    """

    def __init__(self, scenario: Scenario, backend: str | None = None, seed: int | None = None,
                 reg: Registry | None = None, force_k: int | None = None, streams: Streams | None = None):
        reg = reg or registry()
        self.scenario = scenario
        self.backend_name = backend or scenario.meta.backend
        self.seed = scenario.meta.seed if seed is None else int(seed)
        self.streams = Streams(self.seed) if streams is None else streams   # given: mmb_lite.evaluation's, one per start
        self.cosim = assembly.cosimulation(scenario, backend, reg, self.streams)
        self.senses = assembly.senses(scenario, self.streams, reg)
        self.rewards = assembly.reward_set(scenario)
        self.learner = assembly.learner(scenario, self.rewards.M, self.streams, reg)
        self.behavior = assembly.behavior(scenario, self.streams, reg)
        self.critic = assembly.critic(scenario, reg)
        self._start_rng = self.streams.generator("start")
        names = self.senses.names                  # a chemical's name is its own detector's
        self._chemical_index = {c.name: i for i, c in enumerate(scenario.world.chemicals)}
        self._inputs = np.array([names.index(c) for c in scenario.behavior.inputs])
        self._reward_chem = np.array([names.index(c) for c in self.rewards.chemicals])
        self.target = np.asarray(scenario.world.target, dtype=float)
        self._probe_fields()
        self.results: list[Cycle] = []
        if force_k is not None:                     # the run's own scenario says so (scenario.toml, resume)
            self.scenario = dataclasses.replace(scenario, protocol=dataclasses.replace(
                scenario.protocol, force_k=self._checked_k(force_k)))
        self.forced_k: int | None = self.scenario.protocol.force_k   # 1-based, or None: drawn from p
        self.mode = "learning"          # or "converged": the winner is used (update)
        self.stopped = False            # the protocol stops after this cycle (update, run_cycle)
        self.wall_before = 0.0          # wall time of the run before a resume (s)

    def resolved_scenario(self) -> Scenario:
        """The scenario with this run's seed and backend written into it (scenario.toml)."""
        return resolve(self.scenario, self.backend_name, self.seed)

    # ------------------------------------------------------------------ the protocol
    def run(self, out: str | Path | None = None, quiet: bool = True, writer: RunWriter | None = None) -> dict[str, Any]:
        """Learning cycles until the protocol stops; returns the summary (summary.json).

        With ``out`` (a path) or ``writer`` (a :class:`~mmb_lite.runlog.RunWriter`, e.g. one
        that resumes) every cycle is committed to the run directory as it completes
        (:func:`mmb_lite.run.recording`).
        """
        if writer is None and out:
            writer = RunWriter.create(out, self.resolved_scenario().to_toml())
        with recording(self, writer, quiet) as record:
            while not self.done:
                record.cycle(self.run_cycle(len(self.results) + 1))
        assert record.summary is not None              # written as the block ends
        return record.summary

    def run_cycle(self, cycle: int, k: int | None = None) -> Cycle:
        """One learning step of the reward function (Sec. III-B): "select a reward function
        form; train the Motor Map with [it]; evaluate the critic signal; update". ``k``
        (1-based; default ``forced_k``) tries that instantiation instead of selecting one."""
        wall0, sim0 = time.perf_counter(), self.cosim.time
        self.change_sensors(cycle)
        mode = self.mode
        forced = self.forced_k if k is None else self._checked_k(k)
        k = self.select() if forced is None else forced
        start = self.draw_start()                      # this cycle's one learning example
        accepted = self.train(k, start, cycle)         # Motor Map reset, then N epochs with R_k, eq. (1)
        times, poses = self.evaluate(start, cycle)     # the trained map: no learning, no exploration
        dist = np.hypot(poses[:, 0] - self.target[0], poses[:, 1] - self.target[1])
        success = bool(self.critic(times, dist))       # the critic's verdict
        self.update(k, success)                        # eqs. (2)-(3)
        self.stopped |= self.senses.settled(self.learner.converged,    # every scheduled change re-learnt,
                                            self.scenario.protocol.stop_after_change_cycles)  # or observed N cycles
        res = self._result(cycle, k, mode, success, start, accepted, times, poses, dist,
                           self.cosim.time - sim0, time.perf_counter() - wall0)
        self.results.append(res)
        return res

    def _checked_k(self, k: int) -> int:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= self.rewards.M:
            raise ValueError(f"k = {k!r} is not an instantiation: expected 1..{self.rewards.M}")
        return int(k)

    def select(self) -> int:
        """This cycle's instantiation k (1-based): drawn with Pr(k) = p_k while learning; the
        winner, argmax p, once learning has stopped (``mode`` converged)."""
        return 1 + (int(np.argmax(self.learner.p)) if self.mode == "converged" else self.learner.select())

    def update(self, k: int, success: bool) -> None:
        """Update p by the critic's verdict on instantiation k (1-based): eq. (2) on a success,
        eq. (3) on a failure. Once
        some p_k > stop_probability "the reward function learning stops and will start again
        only if a failure happens": the run stops, or with ``continue_after_convergence`` the
        winner is used, not updated while it succeeds; its first failure updates p by eq. (3)
        and learning resumes from the current p (the paper's memory)."""
        if self.mode == "learning":
            self.learner.update(k - 1, success)          # the learner's index into p
        elif not success:
            self.learner.update(k - 1, False)
            self.mode = "learning"
        if self.mode == "learning" and self.learner.converged:
            if self.scenario.protocol.continue_after_convergence:
                self.mode = "converged"
            else:
                self.stopped = True

    @property
    def done(self) -> bool:
        """The protocol has stopped (see :meth:`update`), or ``max_cycles`` cycles ran."""
        return self.stopped or len(self.results) >= self.scenario.protocol.max_cycles

    # ------------------------------------------------------------------ the steps of a cycle
    def change_sensors(self, cycle: int) -> None:
        """A sensor change placed relative to convergence that begins or ends at ``cycle``
        (:meth:`~mmb_lite.world.sensors.Senses.begin_cycle`); with ``protocol.after_change =
        "restart"`` the automaton then forgets every trial (p uniform again)."""
        if self.senses.begin_cycle(cycle, self.learner.converged) and self.scenario.protocol.after_change == "restart":
            self.learner.restart()
            self.mode = "learning"

    def draw_start(self) -> tuple[float, float, float]:
        """``protocol.start`` moved by a uniform draw within ``start_jitter`` (m, deg); heading in rad."""
        p = self.scenario.protocol
        jx, jh = p.start_jitter
        dx, dy = self._start_rng.uniform(-jx, jx, 2) if jx > 0 else (0.0, 0.0)
        dh = self._start_rng.uniform(-jh, jh) if jh > 0 else 0.0
        return (p.start[0] + dx, p.start[1] + dy, math.radians(p.start[2] + dh))

    def train(self, k: int, start: tuple[float, float, float], cycle: int) -> int:
        """Reset the Motor Map at the start's input and train it with R_k (k 1-based) for ``epochs`` epochs of
        ``leg_cycles_per_epoch`` decisions (:func:`mmb_lite.training.train`); the accepted moves."""
        p = self.scenario.protocol
        world = training.RobotWorld(self.cosim, lambda: self.read(cycle), self.inputs, target=self.target)
        return training.train(self.behavior, world, start, lambda z: self.reward(k, z),
                              p.epochs, p.leg_cycles_per_epoch)

    def evaluate(self, start: tuple[float, float, float], cycle: int) -> tuple[np.ndarray, np.ndarray]:
        """Drive the trained map from ``start``, greedy and without learning, until the critic
        sees it settled at the target or t_max: the times (n,) and poses (n, 3) of its path."""
        tx, ty = self.target

        def arrived(pose: tuple) -> bool:
            return self.critic.settled(math.hypot(pose[0] - tx, pose[1] - ty))

        world = training.RobotWorld(self.cosim, lambda: self.read(cycle), self.inputs, record=True,
                                    t_end=self.scenario.protocol.t_max_s, stop=arrived, target=self.target)
        training.evaluate(self.behavior, world, start)
        assert world.trace is not None                 # record=True: the path is kept
        return world.trace.arrays()

    # ------------------------------------------------------------------ what the robot senses
    def read(self, cycle: int) -> np.ndarray:
        """The detectors' readings, each where it sits on the body now; a non-finite one stops the run."""
        z = self.senses.read_on(self.cosim.backend, cycle, self.cosim.time)
        if not np.isfinite(z).all():
            i = next(i for i in range(len(z)) if not math.isfinite(z[i]))
            chem = self.senses.chemicals[i]
            x, y = self.senses.points(self.cosim.backend)[i]
            raise SimulationError(f"non-finite reading of world.chemicals[{self._chemical_index[chem]}] ({chem}) "
                                  f"at ({x:.3f}, {y:.3f})", self.cosim.time)
        return z

    def _probe_fields(self) -> None:
        """Refuse fields whose reading at the start or the target is not finite (exit 2)."""
        p = self.scenario.protocol
        for d in self.senses.detectors:
            i = self._chemical_index[d.chemical]
            for where, (x, y) in (("protocol.start", p.start[:2]), ("world.target", self.target)):
                with np.errstate(all="ignore"):
                    v = d.true_value(float(x), float(y))
                    scaled = v / d.field.scale if d.field.scale else math.inf
                if not (math.isfinite(v) and math.isfinite(scaled)):
                    raise ScenarioError(self.scenario.source, f"world.chemicals[{i}]",
                                        f"the field reads {v} at {where} ({x:g}, {y:g}); expected a finite intensity")

    def inputs(self, readings: np.ndarray) -> np.ndarray:
        """Motor Map input: the behaviour's chemicals divided by their fields' peaks."""
        return readings[self._inputs] / self.senses.scales[self._inputs]

    def reward(self, k: int, readings: np.ndarray) -> float:
        """R of instantiation k (1-based; eq. 1) from the detectors' readings."""
        return self.rewards.reward(k, readings[self._reward_chem])

    def _result(self, cycle: int, k: int, mode: str, success: bool, start: tuple[float, float, float], accepted: int,
                times: np.ndarray, poses: np.ndarray, dist: np.ndarray, sim_time: float, wall_time: float) -> Cycle:
        mm = self.behavior
        return Cycle(cycle=cycle, k=k, alpha=tuple(int(a) for a in self.rewards.alpha(k)), mode=mode,
                     success=success, min_distance_m=float(dist.min()), final_distance_m=float(dist[-1]),
                     eval_time_s=float(times[-1]), start=start, accepted_moves=int(accepted),
                     probabilities=tuple(float(v) for v in self.learner.p), sim_time_s=sim_time,
                     wall_time_s=wall_time, sensor_change=tuple(self.senses.changes.get(cycle) or ()),
                     path=poses[::TRACE_EVERY, :2].copy(), input_weights=_copy(getattr(mm, "input_weights", None)),
                     output_weights=_copy(getattr(mm, "output_weights", None)),
                     amplitudes=_copy(getattr(mm, "amplitudes", None)))


def resolve(sc: Scenario, backend: str | None, seed: int | None) -> Scenario:
    """``sc`` with ``backend`` and ``seed`` (where given) written into its [scenario] table."""
    meta = sc.meta
    meta = dataclasses.replace(meta, backend=backend or meta.backend, seed=meta.seed if seed is None else int(seed))
    return dataclasses.replace(sc, meta=meta)


def _copy(a: np.ndarray | None) -> np.ndarray | None:
    return None if a is None else np.array(a, copy=True)
