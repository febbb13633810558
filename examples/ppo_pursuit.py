"""PPO on the Pursuing-target environment, measured as the Motor Map is: in simulated time.

Proximal Policy Optimization (Stable-Baselines3, on torch's CPU build) learns the task the
paper's Motor Map learns, in the same world, through the same decisions
(``mmb_lite/PursuingTarget-v0``, docs/gym.md)::

    pip install -e ".[rl]"
    nice -n 10 python examples/ppo_pursuit.py --steps 20480 --out runs/ppo_pursuit

1. **Training.** PPO from the scenario's starts (``protocol.start`` moved within
   ``protocol.start_jitter``: the Motor Map's training configuration), rewarded by R_k of
   eq. (1) (``--reward 2``, the default: R = -(1/I1)^2 in paper_exp1, an instantiation the
   automaton converges to) or by minus the distance (``--reward distance``). Its clock is
   the simulated time the robot walked: the sum of every training step's decision time.
   PPO's action is a point (u, v) of [-1, 1]^2 and the heading set-point its direction,
   atan2(v, u): the circle has no edge, and the untrained policy's small outputs point
   anywhere. (A scalar a in [-1, 1] read as the heading pi a would start every policy at
   heading 0, due east: the very bearing of paper_exp1's target from its start, so an
   untrained policy would pass every check; and the headings near +-180 deg would lie at
   the edges of the box, where PPO's clipped gaussian piles up.)
2. **Learning curve.** Every ``--check-every`` rollouts the greedy policy is judged on ``--checks`` fixed
   episodes from the same start distribution (seeds 1,000,000 + i, never trained on) by
   the scenario's critic (the first point: before any training); the simulated training
   time at which the success rate first reaches ``--rate`` is the number to compare with
   the Motor Map's.
3. **The grid of starts.** The final greedy policy from every start of the grid of
   ``mmb-lite evaluate`` (distances x bearings x initial headings around the target,
   :class:`mmb_lite.evaluation.Grid`), written as that command writes it
   (evaluation.csv, evaluation.png, evaluation.json) beside ``ppo.json`` (the curve).

Exit codes: 0 done, 2 bad input (one ``error:`` line: a flag, the scenario, an output file
mmb-lite did not write), 1 an internal failure.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import mmb_lite
from mmb_lite.envs import PURSUING_TARGET

CHECK_SEEDS = 1_000_000        #: the learning curve's episodes: seeds CHECK_SEEDS + i
OUTPUTS = {"ppo.json": "a PPO learning curve"}


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="ppo_pursuit.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default=str(Path(__file__).resolve().parents[1] / "scenarios" / "paper_exp1.toml"))
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario override, as mmb-lite run --set")
    p.add_argument("--backend", default=None, help="planar (default: the scenario's) or dart")
    p.add_argument("--reward", default="2", help="an instantiation k (1-based) or 'distance' (default 2)")
    p.add_argument("--observe-heading", action="store_true", help="the observation includes cos and sin of the heading")
    p.add_argument("--frame", choices=("world", "body"), default="world",
                   help="the action's heading is a world heading (default) or a turn from the robot's heading")
    p.add_argument("--steps", type=int, default=20480, help="training steps (decisions), over all environments")
    p.add_argument("--envs", type=int, default=4, help="environments stepped together (one process)")
    p.add_argument("--n-steps", type=int, default=128, help="PPO's rollout length per environment")
    p.add_argument("--seed", type=int, default=0, help="PPO's seed; environment i is seeded seed + i")
    p.add_argument("--checks", type=int, default=20, help="episodes of the learning curve's success rate")
    p.add_argument("--check-every", type=int, default=2, help="judge the policy every N rollouts")
    p.add_argument("--rate", type=float, default=0.9, help="the success rate whose simulated time is reported")
    p.add_argument("--distances", default="1.5,2.5,3.5", help="the grid's distances (m)")
    p.add_argument("--bearings", type=int, default=8, help="the grid's bearings, evenly around the target")
    p.add_argument("--headings", type=int, default=4, help="the grid's initial headings off facing the target")
    p.add_argument("--out", default=None, help="write ppo.json and the grid's evaluation.* there")
    return p.parse_args(argv)


def check(a: argparse.Namespace) -> None:
    """Refuse impossible flags with one line (ValueError)."""
    for name in ("steps", "envs", "n_steps", "checks", "check_every", "bearings", "headings"):
        if getattr(a, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')}: expected a positive integer, got {getattr(a, name)}")
    if not 0.0 < a.rate <= 1.0:
        raise ValueError(f"--rate: expected a success rate in (0, 1], got {a.rate:g}")
    if a.seed < 0:
        raise ValueError(f"--seed: expected a non-negative integer, got {a.seed}")
    if a.reward != "distance":
        try:
            a.reward = int(a.reward)
        except ValueError:
            raise ValueError(f"--reward: expected an instantiation k or 'distance', got {a.reward!r}") from None
    try:
        a.distances = tuple(float(v) for v in a.distances.split(","))
    except ValueError:
        raise ValueError(f"--distances: expected numbers separated by commas, got {a.distances!r}") from None


def heading(action) -> np.ndarray:
    """The heading set-point (rad) of PPO's action (u, v): its direction atan2(v, u)."""
    u, v = np.asarray(action, dtype=float).reshape(2)
    return np.array([math.atan2(v, u)])


def make_env(a: argparse.Namespace):
    """The environment with PPO's action (u, v) in [-1, 1]^2 (what its gaussian policy is
    tuned for) taken as the heading set-point atan2(v, u) (gymnasium's TransformAction)."""
    import gymnasium
    from gymnasium.spaces import Box
    from gymnasium.wrappers import TransformAction

    env = gymnasium.make(PURSUING_TARGET, scenario=a.scenario, backend=a.backend, reward=a.reward,
                         observe_heading=a.observe_heading, frame=a.frame, overrides=a.overrides)
    return TransformAction(env, heading, Box(-1.0, 1.0, shape=(2,), dtype=np.float32))


def episode(model, env, seed: int, start=None):
    """One greedy episode; the environment's last info and its trace (times, poses)."""
    obs, info = env.reset(seed=seed, options=None if start is None else {"start": start})
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, env.unwrapped.trace


def success_rate(model, env, n: int) -> float:
    return sum(episode(model, env, CHECK_SEEDS + i)[0]["success"] for i in range(n)) / n


def train(a: argparse.Namespace) -> tuple[object, list[dict]]:
    """PPO for ``a.steps`` steps; the learning curve, one point per rollout."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)              # a small network: one thread is fastest, and leaves the other core
    # rewards scaled by a running estimate of the return's spread (SB3's VecNormalize):
    # R_k of eq. (1) spans -1 to -10^6 (r = 1/I1 where I1 is near 0), the distance 0 to -10 m
    venv = VecNormalize(DummyVecEnv([lambda: make_env(a) for _ in range(a.envs)]), norm_obs=False, norm_reward=True)
    judge = make_env(a)
    curve: list[dict] = []

    class Clock(BaseCallback):
        """Adds up the simulated time of every training decision; judges the policy after each rollout."""

        def __init__(self):
            super().__init__()
            self.sim_time, self.episodes, self.rollouts, self.wall0 = 0.0, 0, 0, time.perf_counter()

        def _on_step(self) -> bool:
            for info, done in zip(self.locals["infos"], self.locals["dones"]):   # the environments' own infos
                self.sim_time += info["decision_time_s"]
                self.episodes += bool(done)
            return True

        # PPO updates the policy after each rollout: judged as every check_every-th rollout
        # starts (the first: the untrained policy) and once training has ended
        def _on_rollout_start(self) -> None:
            if self.rollouts % a.check_every == 0:
                self.judge()
            self.rollouts += 1

        def _on_training_end(self) -> None:
            self.judge()

        def judge(self) -> None:
            if curve and curve[-1]["steps"] == self.num_timesteps:
                return                    # judged at the last rollout's start already
            rate = success_rate(self.model, judge, a.checks)
            obs, _ = judge.reset(seed=CHECK_SEEDS)      # the first check's start: the policy's first set-point there
            first = math.degrees(heading(self.model.predict(obs, deterministic=True)[0])[0])
            curve.append({"steps": int(self.num_timesteps), "episodes": self.episodes,
                          "sim_time_s": self.sim_time, "success_rate": rate, "first_action_deg": first,
                          "wall_time_s": time.perf_counter() - self.wall0})
            print(f"steps {self.num_timesteps:>7}  episodes {self.episodes:>5}  simulated {self.sim_time:>9.0f} s  "
                  f"success {rate:.2f}  first {'heading' if a.frame == 'world' else 'turn'} {first:6.1f} deg", flush=True)

    model = PPO("MlpPolicy", venv, n_steps=a.n_steps, batch_size=64, seed=a.seed, device="cpu", verbose=0)
    model.learn(total_timesteps=a.steps, callback=Clock())
    return model, curve


def grid_evaluation(model, a: argparse.Namespace):
    """The final greedy policy from every start of the evaluation grid, as an
    :class:`mmb_lite.evaluation.Evaluation` (the table, CSV and figure of ``mmb-lite evaluate``)."""
    from mmb_lite.evaluation import Evaluation, Grid, Subject, even_angles

    env = make_env(a)
    sc = env.unwrapped.scenario
    grid = Grid(a.distances, even_angles(a.bearings), even_angles(a.headings)).check(sc.protocol.d_threshold_m)
    tx, ty = env.unwrapped.target
    d_thr, t_max = sc.protocol.d_threshold_m, sc.protocol.t_max_s
    rows = []
    for s in grid.starts(sc.world.target):
        info, (times, poses) = episode(model, env, a.seed + s["start"],
                                       (s["x_m"], s["y_m"], math.degrees(s["heading"])))
        dist = np.hypot(poses[:, 0] - tx, poses[:, 1] - ty)
        reached = np.flatnonzero((dist <= d_thr) & (times <= t_max + 1e-9))
        rows.append({"backend": env.unwrapped.backend_name, "seed": a.seed, "start": s["start"],
                     "distance_m": s["distance_m"], "bearing_deg": s["bearing_deg"],
                     "heading_offset_deg": s["heading_offset_deg"], "x_m": s["x_m"], "y_m": s["y_m"],
                     "heading_deg": math.degrees(s["heading"]), "success": bool(info["success"]),
                     "time_to_target_s": float(times[reached[0]]) if len(reached) else None,
                     "min_distance_m": float(dist.min()), "final_distance_m": float(dist[-1]),
                     "eval_time_s": float(times[-1])})
    k = env.unwrapped.k
    label = f"ppo ({'distance' if k is None else f'R{k}'}, {a.steps} steps)"
    subject = Subject(label, sc.to_toml(), sc.source)
    return Evaluation(subject, grid, env.unwrapped.backend_name, a.seed, t_max, d_thr, (float(tx), float(ty)), tuple(rows))


def first_reaching(curve: list[dict], rate: float) -> dict | None:
    """The first point of the learning curve whose success rate is at least ``rate``."""
    return next((c for c in curve if c["success_rate"] >= rate), None)


def staying(curve: list[dict], rate: float) -> dict | None:
    """The first point of the learning curve from which every later point reaches ``rate``."""
    for i, c in enumerate(curve):
        if all(d["success_rate"] >= rate for d in curve[i:]):
            return c
    return None


def main(argv=None) -> int:
    from mmb_lite.files import FileError, check_outputs, write_output

    a = parse(argv)
    try:
        check(a)
        make_env(a).close()                     # the scenario and the environment's arguments, before any work
        if a.out:
            from mmb_lite.evaluation import OUTPUTS as EVAL_OUTPUTS

            check_outputs(a.out, {**OUTPUTS, **EVAL_OUTPUTS})
    except (ValueError, FileError) as exc:      # ScenarioError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall0 = time.perf_counter()
    model, curve = train(a)
    hit, kept = first_reaching(curve, a.rate), staying(curve, a.rate)
    if hit:
        print(f"success rate {hit['success_rate']:.2f} >= {a.rate:g} after {hit['steps']} steps, "
              f"{hit['episodes']} episodes, {hit['sim_time_s']:.0f} s of simulated walking")
    if hit and kept:
        print(f"and at every check from {kept['steps']} steps on ({kept['sim_time_s']:.0f} s simulated)")
    else:
        print(f"the success rate never reached {a.rate:g} in {a.steps} steps "
              f"({curve[-1]['sim_time_s']:.0f} s of simulated walking)")
    ev = grid_evaluation(model, a)
    print(ev.table())
    summary = {"scenario": ev.subject.source, "backend": ev.backend, "reward": make_env(a).unwrapped.reward_name,
               "observe_heading": a.observe_heading, "frame": a.frame, "steps": a.steps, "envs": a.envs, "n_steps": a.n_steps,
               "seed": a.seed, "checks": a.checks, "rate": a.rate, "reached": hit, "kept": kept, "curve": curve,
               "grid_success_rate": ev.successes / ev.n, "wall_time_s": time.perf_counter() - wall0,
               "versions": _versions()}
    if a.out:
        write_output(Path(a.out) / "ppo.json", (json.dumps(summary, indent=1) + "\n").encode(), OUTPUTS["ppo.json"])
        ev.write(a.out)
        print(f"wrote {a.out}/ppo.json, evaluation.csv, evaluation.json, evaluation.png")
    return 0


def _versions() -> dict:
    import gymnasium
    import stable_baselines3
    import torch

    return {"mmb_lite": mmb_lite.__version__, "gymnasium": gymnasium.__version__,
            "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__}


if __name__ == "__main__":
    sys.exit(main())
