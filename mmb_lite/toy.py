"""Deprecated: the kinematic task moved to :mod:`mmb_lite.world.kinematic` and its loops
to :mod:`mmb_lite.training`. This module keeps the old names working until the lessons
and the grader use the new ones."""

from __future__ import annotations

import numpy as np

from . import training
from .control.motor_map import MotorMap
from .world.kinematic import KinematicPursuit, inverse_intensity_reward

__all__ = ["PursuitTask", "train", "evaluate", "reached", "MotorMap"]


class PursuitTask(KinematicPursuit):
    """:class:`~mmb_lite.world.kinematic.KinematicPursuit` under its old method names."""

    def reset(self, start) -> None:
        self.place(start)

    def step(self, heading: float) -> None:
        self.act(heading)

    def inputs(self, reading: float | None = None) -> np.ndarray:
        return super().inputs(self.intensity() if reading is None else reading)


def train(mm, task: KinematicPursuit, start, epochs: int = 100, decisions: int = 4, reward=None) -> int:
    """:func:`mmb_lite.training.train` with ``reward(task)`` (default R = -(1/I)^2)."""
    if reward is None:
        return training.train(mm, task, start, inverse_intensity_reward, epochs, decisions)
    return training.train(mm, task, start, lambda _reading: reward(task), epochs, decisions)


def evaluate(mm, task: KinematicPursuit, start, decisions: int = 12) -> np.ndarray:
    """Greedy run from ``start``; the distances to the target after each decision."""
    training.evaluate(mm, task, start, max_decisions=decisions)
    return task.distances()


def reached(mm, task: KinematicPursuit, start, d_threshold: float = 1.0, decisions: int = 12) -> bool:
    return bool(evaluate(mm, task, start, decisions).min() <= d_threshold)
