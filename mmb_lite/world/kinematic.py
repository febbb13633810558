"""The kinematic pursuit task: a Motor Map's world without physics.

A point robot takes one stride of ``stride_m`` per decision in the heading the behaviour
commands (with stride and heading noise), in a gaussian chemical field. It lets a
lesson, an exercise or a test check that a Motor Map learns before it is put on a robot. It is a
:class:`~mmb_lite.training.MotorMapWorld`, so :func:`mmb_lite.training.train` and
:func:`~mmb_lite.training.evaluate` run in it exactly as they run on the robot.

>>> task = KinematicPursuit(target=(2.5, 0.0), rng=np.random.default_rng(0))
>>> mm = MotorMap(n_inputs=1, rng=np.random.default_rng(1))          # doctest: +SKIP
>>> training.train(mm, task, (0.0, 0.0), inverse_intensity_reward)   # doctest: +SKIP
>>> training.evaluate(mm, task, (0.0, 0.0), max_decisions=12)        # doctest: +SKIP
>>> task.distances().min() <= 1.0                                    # doctest: +SKIP
True
"""

from __future__ import annotations

import math

import numpy as np


class KinematicPursuit:
    """Kinematic pursuit: position, one noisy stride per decision, a gaussian field.

    The reading is the intensity I at the robot; the Motor Map's input is I / peak.
    ``path`` holds the positions since the last :meth:`place`.
    """

    running = True      # a kinematic run ends only by the number of decisions

    def __init__(self, target=(2.5, 0.0), sigma: float = 1.5, peak: float = 1.0, stride_m: float = 0.27,
                 stride_noise: float = 0.05, heading_noise_deg: float = 3.0,
                 rng: np.random.Generator | None = None):
        self.target = np.asarray(target, dtype=float)
        self.sigma, self.peak, self.stride = sigma, peak, stride_m
        self.stride_noise, self.heading_noise = stride_noise, math.radians(heading_noise_deg)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.position = np.zeros(2)
        self.heading = 0.0          #: of the last stride (rad), or the start's
        self.path = [self.position]

    def place(self, start) -> None:
        start = np.asarray(start, dtype=float)
        self.position = start[:2].copy()
        self.heading = float(start[2]) if len(start) > 2 else 0.0
        self.path = [self.position]

    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading): the heading is that of the last stride (the start's before one)."""
        return float(self.position[0]), float(self.position[1]), self.heading

    def intensity(self) -> float:
        """I = peak exp(-d^2 / (2 sigma^2)) at the robot."""
        d2 = float(np.sum((self.position - self.target) ** 2))
        return self.peak * math.exp(-d2 / (2 * self.sigma ** 2))

    def sense(self) -> float:
        return self.intensity()

    def inputs(self, reading: float) -> np.ndarray:
        """The Motor Map input: intensity / peak, shape (1,)."""
        return np.array([reading / self.peak])

    def distance(self) -> float:
        return float(np.hypot(*(self.position - self.target)))

    def distances(self) -> np.ndarray:
        """Distance to the target at every position of ``path``."""
        return np.hypot(*(np.asarray(self.path) - self.target).T)

    def act(self, heading: float) -> None:
        h = heading + self.heading_noise * self.rng.standard_normal()
        length = self.stride * (1.0 + self.stride_noise * self.rng.standard_normal())
        self.position = self.position + length * np.array([math.cos(h), math.sin(h)])
        self.heading = h
        self.path.append(self.position)


def inverse_intensity_reward(intensity: float) -> float:
    """R = -(1/I)^2, instantiation (0,0,1,0) of the paper's set (I floored at 1e-3)."""
    return -1.0 / max(intensity, 1e-3) ** 2
