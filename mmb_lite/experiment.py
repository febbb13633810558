"""The paper's protocol: learning the structure of the reward function.

For each learning cycle (DESIGN §3)::

    k = learner.select()                          instantiation alpha_k, eq. (1)
    new initial conditions: start pose = start + jitter
    Motor Map reset at the start's input (the "one learning example")
    repeat `epochs` times:                        paper: N = 100
        robot placed back at the start
        `leg_cycles_per_epoch` decisions, LEARNING:   paper: 4 steps per epoch
            x = inputs / peak;  y = map.act(x);  robot reaches heading y (turn + stride)
            dR = R_k(after) - R_k(before);  map.learn(x, winner, y, dR)
    evaluation from the same start, no learning, no exploration, up to t_max
    success = critic(distance to target over the evaluation)
    learner.update(k, success)                    eqs. (2)-(3)
    stop when max p_k > stop_probability (0.9), or at max_cycles

With ``continue_after_convergence`` the run goes on to ``max_cycles``: the winner is used
(no update while it succeeds, "learning stops"); its first failure updates p by eq. (3)
and learning resumes from the current probabilities (the paper's memory) — how a sensor
fault is recovered from.

This module is the protocol only. What a run writes, and how, lives with the run
directory (:mod:`mmb_lite.runlog`); what a cycle boundary must save for ``--resume``
is declared by the components themselves (:mod:`mmb_lite.checkpoint`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import assembly, checkpoint, runlog, training
from .errors import ScenarioError, SimulationError
from .plugins import Registry, registry
from .rng import Streams
from .runlog import RunWriter
from .scenario import Scenario

_TRACE_EVERY = 5     # keep every 5th communication point of evaluation paths in arrays.npz


@dataclass
class CycleResult:
    cycle: int
    k: int                      # 0-based
    success: bool
    min_distance: float
    final_distance: float
    start: tuple[float, float, float]
    path: np.ndarray            # (n, 2) evaluation path
    eval_time: float
    sim_time: float
    wall_time: float
    mode: str                   # "learning" or "converged"
    accepted: int               # accepted Motor Map moves in training
    input_weights: np.ndarray = field(repr=False, default=None)
    output_weights: np.ndarray = field(repr=False, default=None)
    alpha: tuple = ()           # the instantiation's vector
    probabilities: np.ndarray = field(repr=False, default=None)   # p after the update
    sensor_change: list | None = None   # convergence-relative faults that began/ended this cycle


class Experiment:
    """One run of the protocol on one backend with one seed.

    >>> exp = Experiment(load("scenarios/paper_exp1.toml"), backend="planar", seed=3)  # doctest: +SKIP
    >>> summary = exp.run(out="runs/demo")                                            # doctest: +SKIP
    >>> summary = resume("runs/demo")          # after a kill: the same result     # doctest: +SKIP
    """

    def __init__(self, scenario: Scenario, backend: str | None = None, seed: int | None = None,
                 reg: Registry | None = None):
        reg = reg or registry()
        self.scenario = scenario
        self.backend_name = backend or scenario.meta.backend
        self.seed = scenario.meta.seed if seed is None else int(seed)
        self.streams = Streams(self.seed)
        self.cosim = assembly.cosimulation(scenario, backend, reg, self.streams)
        self.senses = assembly.senses(scenario, self.streams, reg)
        self.rewards = assembly.reward_set(scenario)
        self.learner = assembly.learner(scenario, self.rewards.M, self.streams, reg)
        self.behavior = assembly.behavior(scenario, self.streams, reg)
        self.critic = assembly.critic(scenario, reg)
        self._start_rng = self.streams.generator("start")
        chem = self.senses.chemicals
        self._inputs = np.array([chem.index(c) for c in scenario.behavior.inputs])
        self._reward_chem = np.array([chem.index(c) for c in self.rewards.chemicals])
        self.target = np.asarray(scenario.world.target, dtype=float)
        self._probe_fields()
        self.results: list[CycleResult] = []
        self.mode = "learning"          # or "converged": exploiting the winner (run_cycle)
        self.stopped = False            # converged, and the protocol stops there
        self.wall_before = 0.0          # wall time of the run before a resume (s)
        self.run_id: str | None = None

    def resolved_scenario(self) -> Scenario:
        """The scenario with this run's seed and backend written into it (scenario.toml)."""
        return resolve(self.scenario, self.backend_name, self.seed)

    # ------------------------------------------------------------------ pieces
    def read(self, cycle: int) -> np.ndarray:
        x, y, _ = self.cosim.backend.pose()
        z = self.senses.read(x, y, cycle, self.cosim.time)
        if not np.isfinite(z).all():
            bad = [i for i, c in enumerate(self.senses.chemicals) if not math.isfinite(z[i])]
            raise SimulationError(f"non-finite reading of world.chemicals[{bad[0]}] ({self.senses.chemicals[bad[0]]}) "
                                  f"at ({x:.3f}, {y:.3f})", self.cosim.time)
        return z

    def _probe_fields(self) -> None:
        """Refuse fields whose reading at the start or the target is not finite (exit 2)."""
        p = self.scenario.protocol
        for i, d in enumerate(self.senses.detectors):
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
        """R of instantiation k (eq. 1) from the detectors' readings."""
        return self.rewards.reward(k, readings[self._reward_chem])

    def draw_start(self) -> tuple[float, float, float]:
        p = self.scenario.protocol
        jx, jh = p.start_jitter
        dx, dy = self._start_rng.uniform(-jx, jx, 2) if jx > 0 else (0.0, 0.0)
        dh = self._start_rng.uniform(-jh, jh) if jh > 0 else 0.0
        return (p.start[0] + dx, p.start[1] + dy, math.radians(p.start[2] + dh))

    def train(self, k: int, start, cycle: int) -> int:
        """Train the Motor Map with instantiation k; returns accepted moves."""
        p = self.scenario.protocol
        world = training.RobotWorld(self.cosim, lambda: self.read(cycle), self.inputs)
        return training.train(self.behavior, world, start, lambda z: self.reward(k, z),
                              p.epochs, p.leg_cycles_per_epoch)

    def evaluate(self, start, cycle: int) -> tuple[np.ndarray, np.ndarray]:
        """Drive the trained map from ``start`` for up to t_max; times and distances."""
        tx, ty = self.target

        def arrived(pose) -> bool:
            return self.critic.settled(math.hypot(pose[0] - tx, pose[1] - ty))

        world = training.RobotWorld(self.cosim, lambda: self.read(cycle), self.inputs, record=True,
                                    t_end=self.scenario.protocol.t_max_s, stop=arrived)
        training.evaluate(self.behavior, world, start)
        return world.trace.arrays()

    def run_cycle(self, cycle: int) -> CycleResult:
        """One learning cycle: select -> train -> evaluate -> critic -> update.

        The learning/exploiting state lives here and only here: while *learning*, the
        learner selects k and is updated by the verdict (eqs. 2-3); once it has converged
        the run stops, or, with ``continue_after_convergence``, *exploits*: the winner is
        used without updates until it fails, which updates p by eq. (3) and resumes
        learning from the current probabilities (the paper's memory).
        """
        wall0 = time.perf_counter()
        sim0 = self.cosim.time
        # memory studies: convergence-relative sensor faults; protocol.after_change
        if self.senses.begin_cycle(cycle, self.learner.converged) and self.scenario.protocol.after_change == "restart":
            self.learner.restart()          # forget: learning starts again from uniform p
            self.mode = "learning"
        mode = self.mode
        k = int(np.argmax(self.learner.p)) if mode == "converged" else self.learner.select()
        start = self.draw_start()
        accepted = self.train(k, start, cycle)
        times, poses = self.evaluate(start, cycle)
        dist = np.hypot(poses[:, 0] - self.target[0], poses[:, 1] - self.target[1])
        success = bool(self.critic(times, dist))
        if mode == "converged":
            if not success:             # "will start again only if a failure happens"
                self.learner.update(k, False)
                self.mode = "learning"
        else:
            self.learner.update(k, success)
        if self.mode == "learning" and self.learner.converged:
            if self.scenario.protocol.continue_after_convergence:
                self.mode = "converged"
            else:
                self.stopped = True
        if self.senses.settled(self.learner.converged):    # every scheduled change re-learnt
            self.stopped = True
        mm = self.behavior
        res = CycleResult(cycle, k, success, float(dist.min()), float(dist[-1]), start,
                          poses[::_TRACE_EVERY, :2].copy(), float(times[-1]),
                          self.cosim.time - sim0, time.perf_counter() - wall0, mode, int(accepted),
                          _copy(getattr(mm, "input_weights", None)), _copy(getattr(mm, "output_weights", None)),
                          tuple(int(a) for a in self.rewards.instantiations[k]), self.learner.p.copy(),
                          self.senses.changes.get(cycle))
        self.results.append(res)
        return res

    # ------------------------------------------------------------------ the state
    def components(self) -> dict:
        """Every component whose state may carry from one cycle to the next, by name."""
        out = {"learner": self.learner, "behavior": self.behavior, "critic": self.critic,
               "cpg": self.cosim.cpg, "cosimulation": self.cosim, "backend": self.cosim.backend,
               "senses": self.senses}
        for d in self.senses.detectors:
            out[f"detector:{d.chemical}"] = d
        return out

    def checkpoint(self) -> str:
        """The state at this cycle boundary, as JSON (see :mod:`mmb_lite.checkpoint`)."""
        return checkpoint.dumps({
            "cycle": len(self.results), "mode": self.mode, "stopped": self.stopped,
            "streams": self.streams.state(),
            "components": {n: checkpoint.capture(c) for n, c in self.components().items()},
        })

    def restore(self, state: str, results: list[CycleResult]) -> None:
        """Continue after the cycle whose end ``state`` was saved; ``results`` are the
        cycles done so far (as :func:`cycle_results` rebuilds them from a run directory)."""
        s = checkpoint.loads(state)
        self.streams.restore(s["streams"])
        comps = self.components()
        if set(s["components"]) != set(comps):
            raise ValueError(f"saved components {sorted(s['components'])} are not this run's {sorted(comps)}")
        if s["mode"] not in ("learning", "converged") or not isinstance(s["stopped"], bool):
            raise ValueError(f"saved mode {s['mode']!r} and stopped {s['stopped']!r} are not a run's")
        for name, c in comps.items():
            checkpoint.restore(c, s["components"][name])
        self.mode, self.stopped = s["mode"], s["stopped"]
        self.results = list(results)

    # ------------------------------------------------------------------ the run
    @property
    def done(self) -> bool:
        return self.stopped or len(self.results) >= self.scenario.protocol.max_cycles

    def run(self, out: str | None = None, quiet: bool = True, writer: RunWriter | None = None) -> dict:
        """Run the protocol to convergence or ``max_cycles``; returns the summary.

        With ``out`` (a path) or ``writer`` (a :class:`~mmb_lite.runlog.RunWriter`, e.g. one
        that resumes) every cycle is committed to the run directory as it completes.
        """
        from tqdm import tqdm

        sc, p = self.scenario, self.scenario.protocol
        if writer is None and out:
            writer = RunWriter.create(out, self.resolved_scenario().to_toml())
        self.run_id = writer.run_id if writer else None
        wall0 = time.perf_counter() - self.wall_before
        bar = tqdm(total=p.max_cycles, initial=len(self.results), disable=quiet, desc=sc.name,
                   unit="cycle", leave=False)
        status, error = "interrupted", None
        try:
            if writer and not self.results:
                writer.write_summary(self.summary(time.perf_counter() - wall0, "running"))
            while not self.done:
                res = self.run_cycle(len(self.results) + 1)
                if writer:
                    wall = time.perf_counter() - wall0
                    writer.commit_cycle(runlog.event_record(writer.run_id, res), runlog.cycle_arrays(res),
                                        self.checkpoint(), self.summary(wall, "running"))
                bar.update(1)
                bar.set_postfix(k=res.k + 1, ok=res.success, max_p=f"{self.learner.p.max():.2f}")
            status = "finished"
        except Exception as exc:
            status, error = "failed", f"{type(exc).__name__}: {exc}"
            raise
        finally:
            bar.close()
            if writer:
                del self.results[writer.cycles:]     # a cycle stopped while being written
            self.last_summary = self.summary(time.perf_counter() - wall0, status, error)
            if writer:
                writer.close(self.last_summary)
        return self.last_summary

    # ------------------------------------------------------------------ records
    def summary(self, wall: float, status: str, error: str | None = None) -> dict:
        """The outcome so far (summary.json; DESIGN section 6)."""
        winner = self.learner.winner
        ks = [r.k for r in self.results]
        out = {
            "scenario": self.scenario.name,
            "backend": self.backend_name,
            "seed": self.seed,
            "status": status,
            "finished": status == "finished",
            "converged": winner is not None,
            "winner": None if winner is None else winner + 1,
            "winner_alpha": None if winner is None else self.rewards.instantiations[winner].tolist(),
            "cycles": len(self.results),
            "instantiations": self.rewards.instantiations.tolist(),
            "successful": sorted({r.k + 1 for r in self.results if r.success}),
            "trials": np.bincount(ks, minlength=self.rewards.M).tolist(),
            "successes": np.bincount([r.k for r in self.results if r.success], minlength=self.rewards.M).tolist(),
            "probabilities": [float(v) for v in self.learner.p],
            "sim_time_s": sum(r.sim_time for r in self.results),
            "wall_time_s": wall,
        }
        if error:
            out["error"] = error
        return out


def cycle_results(rec) -> list[CycleResult]:
    """The cycles of a run directory (a :class:`~mmb_lite.runlog.RunRecord` with arrays) as
    :class:`CycleResult` records, for :meth:`Experiment.restore`."""
    a, out, offset = rec.arrays, [], 0
    for i, e in enumerate(rec.events):
        n = int(a["path_lengths"][i])
        w_in = a["input_weights"][i] if "input_weights" in a else None
        w_out = a["output_weights"][i] if "output_weights" in a else None
        out.append(CycleResult(e["cycle"], e["k"] - 1, bool(e["success"]), e["min_distance_m"],
                               e["final_distance_m"], tuple(float(v) for v in a["start"][i]),
                               a["paths"][offset:offset + n], e["eval_time_s"], float(a["sim_time"][i]),
                               e["wall_time_s"], e["mode"], e["accepted_moves"], w_in, w_out,
                               tuple(e["alpha"]), np.array(e["probabilities"])))
        offset += n
    return out


def resolve(sc: Scenario, backend: str | None, seed: int | None) -> Scenario:
    """``sc`` with ``backend`` and ``seed`` (where given) written into its [scenario] table."""
    meta = sc.meta
    meta = dataclasses.replace(meta, backend=backend or meta.backend, seed=meta.seed if seed is None else int(seed))
    return dataclasses.replace(sc, meta=meta)


def resume(path, quiet: bool = True, reg: Registry | None = None) -> dict:
    """Continue the interrupted or killed run at ``path`` from its last complete cycle.

    The result is the uninterrupted run's: every random stream and every component's
    declared state is restored from the last cycle file. Raises
    :class:`~mmb_lite.runlog.RunDirError` if the directory is live, finished, or damaged.
    """
    from .scenario import loads

    writer, rec = RunWriter.resume(path)
    try:
        if rec.status == "finished":
            raise runlog.RunDirError(path, "the run has finished; nothing to resume")
        sc = loads(rec.scenario_text, source=str(Path(path) / "scenario.toml"), reg=reg)
        exp = Experiment(sc, reg=reg)
        if rec.cycles:
            full = runlog.read_run(path)
            try:
                exp.restore(full.last_state, cycle_results(full))
            except (KeyError, IndexError, TypeError, ValueError, AttributeError, OverflowError) as exc:
                raise runlog.RunDirError(path, f"the state saved in cycles/{rec.cycles:06d}.npz is not a state of "
                                               f"this run ({type(exc).__name__}); it cannot be resumed") from None
        exp.wall_before = float(rec.summary.get("wall_time_s", 0.0))
    except BaseException:
        writer.release()
        raise
    return exp.run(writer=writer, quiet=quiet)


def _copy(a):
    return None if a is None else np.array(a, copy=True)
