"""A Motor Map's world without physics: the kinematic pursuit task.

A point robot takes one stride of ``stride_m`` per decision in the heading the
behaviour commands (with stride and heading noise), in a gaussian chemical field. It is
the prototype study of FINDINGS.md in a few lines, and lets a lesson, an exercise or a
test check that a Motor Map learns before it is put on a robot.

>>> task = PursuitTask(target=(2.5, 0.0), rng=np.random.default_rng(0))
>>> mm = MotorMap(n_inputs=1, rng=np.random.default_rng(1))
>>> train(mm, task, start=(0.0, 0.0))                      # 100 epochs x 4 decisions
>>> reached(mm, task, start=(0.0, 0.0), d_threshold=1.0)   # doctest: +SKIP
True
"""

from __future__ import annotations

import math

import numpy as np

from .control.motor_map import MotorMap

__all__ = ["PursuitTask", "train", "evaluate", "reached", "MotorMap"]


class PursuitTask:
    """Kinematic pursuit: position, one noisy stride per decision, a gaussian field."""

    def __init__(self, target=(2.5, 0.0), sigma: float = 1.5, peak: float = 1.0, stride_m: float = 0.27,
                 stride_noise: float = 0.05, heading_noise_deg: float = 3.0,
                 rng: np.random.Generator | None = None):
        self.target = np.asarray(target, dtype=float)
        self.sigma, self.peak, self.stride = sigma, peak, stride_m
        self.stride_noise, self.heading_noise = stride_noise, math.radians(heading_noise_deg)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.position = np.zeros(2)

    def reset(self, start) -> None:
        self.position = np.asarray(start, dtype=float)[:2].copy()

    def intensity(self) -> float:
        d2 = float(np.sum((self.position - self.target) ** 2))
        return self.peak * math.exp(-d2 / (2 * self.sigma ** 2))

    def inputs(self) -> np.ndarray:
        """The Motor Map input: intensity / peak, shape (1,)."""
        return np.array([self.intensity() / self.peak])

    def distance(self) -> float:
        return float(np.hypot(*(self.position - self.target)))

    def step(self, heading: float) -> None:
        h = heading + self.heading_noise * self.rng.standard_normal()
        length = self.stride * (1.0 + self.stride_noise * self.rng.standard_normal())
        self.position = self.position + length * np.array([math.cos(h), math.sin(h)])


def _reward_inverse(task: PursuitTask) -> float:
    """R = -(1/I)^2: instantiation (0,0,1,0) of the paper's set."""
    return -1.0 / max(task.intensity(), 1e-3) ** 2


def train(mm, task: PursuitTask, start, epochs: int = 100, decisions: int = 4, reward=_reward_inverse) -> int:
    """The paper's training: reset the map at the start's input, then ``epochs`` epochs of
    ``decisions`` decisions, back at ``start`` before each epoch. Returns accepted moves."""
    task.reset(start)
    mm.reset(first_input=task.inputs())
    accepted = 0
    for _ in range(epochs):
        task.reset(start)
        r = reward(task)
        for _ in range(decisions):
            x = task.inputs()
            y, c = mm.act(x, explore=True)
            task.step(y)
            r_new = reward(task)
            accepted += mm.learn(x, c, y, r_new - r)
            r = r_new
    return accepted


def evaluate(mm, task: PursuitTask, start, decisions: int = 12) -> np.ndarray:
    """Greedy run from ``start``; the distances to the target after each decision."""
    task.reset(start)
    out = [task.distance()]
    for _ in range(decisions):
        y, _ = mm.act(task.inputs(), explore=False)
        task.step(y)
        out.append(task.distance())
    return np.array(out)


def reached(mm, task: PursuitTask, start, d_threshold: float = 1.0, decisions: int = 12) -> bool:
    return bool(evaluate(mm, task, start, decisions).min() <= d_threshold)
