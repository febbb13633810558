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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import assembly
from .cosim import Trace
from .plugins import Registry, registry
from .rng import Streams
from .runlog import RunDirectory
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


class Experiment:
    """One run of the protocol on one backend with one seed.

    >>> exp = Experiment(load("scenarios/paper_exp1.toml"), backend="planar", seed=3)  # doctest: +SKIP
    >>> summary = exp.run(out="runs/demo")                                            # doctest: +SKIP
    """

    def __init__(self, scenario: Scenario, backend: str | None = None, seed: int | None = None,
                 reg: Registry | None = None):
        reg = reg or registry()
        self.scenario = scenario
        self.backend_name = backend or scenario.scenario.backend
        self.seed = scenario.scenario.seed if seed is None else int(seed)
        self.streams = Streams(self.seed)
        self.cosim = assembly.cosimulation(scenario, self.backend_name, reg, self.streams)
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
        self.results: list[CycleResult] = []
        self.converged_mode = False
        self.current_k: int | None = None      # instantiation of the cycle under way (0-based)

    # ------------------------------------------------------------------ pieces
    def read(self, cycle: int) -> np.ndarray:
        x, y, _ = self.cosim.backend.pose()
        return self.senses.read(x, y, cycle, self.cosim.time)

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
        mm, cosim = self.behavior, self.cosim
        cosim.place(start)
        z = self.read(cycle)
        mm.reset(first_input=self.inputs(z))
        accepted = 0
        for _ in range(p.epochs):
            cosim.place(start)
            z = self.read(cycle)
            r = self.reward(k, z)
            for _ in range(p.leg_cycles_per_epoch):
                x = self.inputs(z)
                y, c = mm.act(x, explore=True)
                cosim.reach(y)
                z = self.read(cycle)
                r_new = self.reward(k, z)
                accepted += mm.learn(x, c, y, r_new - r)
                r = r_new
        return accepted

    def evaluate(self, start, cycle: int) -> tuple[np.ndarray, np.ndarray]:
        """Drive the trained map from ``start`` for up to t_max; times and distances."""
        cosim, mm = self.cosim, self.behavior
        t_max = self.scenario.protocol.t_max_s
        cosim.place(start)
        trace = Trace()
        trace.times.append(0.0)
        trace.poses.append(cosim.backend.pose())
        tx, ty = self.target

        def arrived(pose) -> bool:
            return self.critic.settled(math.hypot(pose[0] - tx, pose[1] - ty))

        if not arrived(trace.poses[0]):
            while True:
                y, _ = mm.act(self.inputs(self.read(cycle)), explore=False)
                if not cosim.reach(y, record=trace, t_end=t_max, stop=arrived):
                    break
        times, poses = trace.arrays()
        return times, poses

    def run_cycle(self, cycle: int) -> CycleResult:
        wall0 = time.perf_counter()
        sim0 = self.cosim.time
        # -- issue 14 (memory): convergence-relative sensor faults; protocol.after_change --
        if self.senses.begin_cycle(cycle, self.learner.converged) and self.scenario.protocol.after_change == "restart":
            self.learner.restart()
            self.converged_mode = False
        # -- end issue 14 --
        mode = "converged" if self.converged_mode else "learning"
        k = int(np.argmax(self.learner.p)) if self.converged_mode else self.learner.select()
        self.current_k = k
        start = self.draw_start()
        accepted = self.train(k, start, cycle)
        times, poses = self.evaluate(start, cycle)
        dist = np.hypot(poses[:, 0] - self.target[0], poses[:, 1] - self.target[1])
        success = self.critic(times, dist)
        if self.converged_mode:
            if not success:             # "will start again only if a failure happens"
                self.learner.update(k, False)
                self.converged_mode = False
        else:
            self.learner.update(k, success)
        mm = self.behavior
        res = CycleResult(cycle, k, bool(success), float(dist.min()), float(dist[-1]), start,
                          poses[::_TRACE_EVERY, :2].copy(), float(times[-1]),
                          self.cosim.time - sim0, time.perf_counter() - wall0, mode, int(accepted),
                          _copy(getattr(mm, "input_weights", None)), _copy(getattr(mm, "output_weights", None)))
        self.results.append(res)
        return res

    # ------------------------------------------------------------------ the run
    def run(self, out: str | None = None, quiet: bool = True) -> dict:
        """Run the protocol to convergence or ``max_cycles``; write ``out`` if given."""
        from tqdm import tqdm

        sc, p = self.scenario, self.scenario.protocol
        rd = RunDirectory(out) if out else None
        if rd:
            rd.write_scenario(sc.to_toml())
        wall0 = time.perf_counter()
        bar = tqdm(total=p.max_cycles, disable=quiet, desc=sc.name, unit="cycle", leave=False)
        try:
            for cycle in range(1, p.max_cycles + 1):
                res = self.run_cycle(cycle)
                if rd:
                    rd.add_event(self.event(res))
                bar.update(1)
                bar.set_postfix(k=res.k + 1, ok=res.success, max_p=f"{self.learner.p.max():.2f}")
                if self.learner.converged and not self.converged_mode:
                    if not p.continue_after_convergence:
                        break
                    self.converged_mode = True
                if self.senses.settled(self.learner.converged):    # issue 14: every change re-learnt
                    break
                if rd:
                    rd.write_summary(self.summary(time.perf_counter() - wall0, finished=False))
        except BaseException as exc:
            if rd:
                rd.write_summary(self.summary(time.perf_counter() - wall0, finished=False,
                                              error=f"{type(exc).__name__}: {exc}"))
                rd.write_arrays(self.arrays())
            raise
        finally:
            bar.close()
        summary = self.summary(time.perf_counter() - wall0, finished=True)
        if rd:
            rd.write_arrays(self.arrays())
            rd.write_summary(summary)
        return summary

    # ------------------------------------------------------------------ records
    def event(self, r: CycleResult) -> dict:
        return {
            "cycle": r.cycle,
            "k": r.k + 1,
            "alpha": self.rewards.instantiations[r.k].tolist(),
            "mode": r.mode,
            "success": r.success,
            "min_distance_m": round(r.min_distance, 6),
            "final_distance_m": round(r.final_distance, 6),
            "eval_time_s": round(r.eval_time, 6),
            "start": [round(v, 6) for v in r.start],
            "accepted_moves": r.accepted,
            "probabilities": [round(float(v), 12) for v in self.learner.p],
            "sim_time_s": round(r.sim_time, 6),
            "wall_time_s": round(r.wall_time, 4),
        } | ({"sensor_change": self.senses.changes[r.cycle]} if r.cycle in self.senses.changes else {})  # issue 14

    def summary(self, wall: float, finished: bool, error: str | None = None) -> dict:
        winner = self.learner.winner
        out = {
            "scenario": self.scenario.name,
            "backend": self.backend_name,
            "seed": self.seed,
            "finished": finished,
            "converged": winner is not None,
            "winner": None if winner is None else winner + 1,
            "winner_alpha": None if winner is None else self.rewards.instantiations[winner].tolist(),
            "cycles": len(self.results),
            "instantiations": self.rewards.instantiations.tolist(),
            "successful": sorted({r.k + 1 for r in self.results if r.success}),
            "trials": np.bincount([r.k for r in self.results], minlength=self.rewards.M).tolist(),
            "successes": np.bincount([r.k for r in self.results if r.success], minlength=self.rewards.M).tolist(),
            "probabilities": [float(v) for v in self.learner.p],
            "sim_time_s": sum(r.sim_time for r in self.results),
            "wall_time_s": wall,
        }
        if error:
            out["error"] = error
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        rs = self.results
        lengths = np.array([len(r.path) for r in rs], dtype=int)
        out = {
            "k": np.array([r.k + 1 for r in rs], dtype=int),
            "success": np.array([r.success for r in rs], dtype=bool),
            "start": np.array([r.start for r in rs]).reshape(-1, 3),
            "path_lengths": lengths,
            "paths": np.concatenate([r.path for r in rs]) if rs else np.zeros((0, 2)),
        }
        if rs and rs[0].input_weights is not None:
            out["input_weights"] = np.stack([r.input_weights for r in rs])
            out["output_weights"] = np.stack([r.output_weights for r in rs])
        return out


def _copy(a):
    return None if a is None else np.array(a, copy=True)
