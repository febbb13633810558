"""Replaying the float orbit of a CPG once it has become periodic.

A CPG network without sensory feedback is an *autonomous* system: its next state depends
on its present state alone. Integrated with a fixed step, it is a deterministic map of a
finite set (the float64 vectors) onto itself, so its orbit is eventually periodic. For
the exact piece-wise affine integrator of the locked CNN network this happens early: after
a few hundred leg cycles the states repeat bit for bit (measured at 32 steps per cycle:
tripod after 270-320 cycles with a period of 32 or 96 steps; ripple about 2800 steps; wave
608 or 27744 steps, found after 850 and 6600 cycles).

:class:`Orbit` notices the repeat from checkpoints every ``stride`` steps (one dictionary
look-up of the state's bytes per checkpoint), then records one period; from then on the
CPG serves its states, phases and swing signals from the record. These are the numbers
integration would give, bit for bit (``tests/test_cpg.py`` checks it), at the cost of an
index increment.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


MAX_PERIOD = 32768


class Orbit:
    """Detects and replays a periodic float orbit of a fixed-step autonomous map.

    Parameters
    ----------
    stride : steps between checkpoints (the CPG's steps per cycle)
    max_period : longest period (steps) worth recording (32768 steps, about 20 MB with
        what the CPG and the mapping keep per step)
    max_checkpoints : checkpoints remembered before the search starts over
    """

    def __init__(self, stride: int, max_period: int = MAX_PERIOD, max_checkpoints: int = 100_000):
        self.stride = int(stride)
        self.max_period = int(max_period)
        self.max_checkpoints = int(max_checkpoints)
        self.clear()

    def clear(self, h: float | None = None) -> None:
        """Forget everything; start watching steps of size ``h``."""
        self.h = h
        self.count = 0                     # steps since the last checkpoint
        self._checkpoints: dict[bytes, int] = {}
        self.period = 0                    # 0 = not replaying
        self.index = 0
        self.states: list[np.ndarray] = []
        self.views: list[tuple] = []

    @property
    def replaying(self) -> bool:
        return self.period > 0

    def checkpoint(self, x: np.ndarray) -> int:
        """Record the state at a checkpoint; the period (steps) if it was seen before, else 0."""
        self.count = 0
        if not self.max_period:
            return 0
        key = x.tobytes()
        n = len(self._checkpoints)
        seen = self._checkpoints.get(key)
        if seen is not None:
            period = (n - seen) * self.stride
            return period if period <= self.max_period else 0
        if n >= self.max_checkpoints:
            self._checkpoints.clear()
            n = 0
        self._checkpoints[key] = n
        return 0

    def record(self, x: np.ndarray, period: int, step: Callable[[np.ndarray], np.ndarray],
               view: Callable[[np.ndarray], tuple]) -> bool:
        """Record one period starting at ``x`` and what ``view`` derives from each state.

        Returns False (and records nothing) if the orbit does not close after ``period``
        steps, which cannot happen for a deterministic ``step``.
        """
        states = [x]
        y = x
        for _ in range(period - 1):
            y = step(y)
            states.append(y)
        if step(y).tobytes() != x.tobytes():
            return False
        views = [view(s) for s in states]
        for arrays in zip(states, *zip(*views)):
            for a in arrays:
                a.flags.writeable = False     # a caller cannot change what is replayed
        self.states, self.views = states, views
        self.period = period
        self.index = 0
        self._checkpoints.clear()
        return True
