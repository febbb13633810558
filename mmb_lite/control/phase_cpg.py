"""A phase-oscillator CPG of the Ijspeert kind (``mmb_lite.cpg`` plugin ``phase``).

Six phase oscillators, one per leg, on the same edges as the CNN CPG::

    phi_i' = 2 pi / cycle_s + (w / deg_i) sum_j sin(phi_j - phi_i - 2 pi (theta_j - theta_i))

with theta the gait's lags. The locked state is exactly the template. A leg swings for
the first ``swing_fraction`` of its phase. It is the simplest CPG that produces the same
interface as :class:`~mmb_lite.control.cnn_cpg.CNNCPG`, so lessons can compare them.
Integrated by RK4 (:func:`~mmb_lite.control.integrate.rk4_step`), each step's phases
wrapped to [0, 2 pi).
"""

from __future__ import annotations

import numpy as np

from ..params import Param, with_defaults
from .gaits import EDGES, GAITS, template
from .integrate import fixed_steps, rk4_step


def derivative(phi: np.ndarray, omega: float, coupling: float, adjacency: np.ndarray,
               offset: np.ndarray) -> np.ndarray:
    """phi' of the six oscillators, shape (6,); ``adjacency`` (6, 6) is divided by the
    degrees and ``offset[i, j] = 2 pi (theta_j - theta_i)``."""
    diff = phi[None, :] - phi[:, None] + offset
    return omega + coupling * np.sum(adjacency * np.sin(diff), axis=1)


class PhaseCPG:
    """Six coupled phase oscillators; ``x`` is their phases phi (rad), shape (6,)."""

    PARAMS = (
        Param("coupling", float, 4.0, "coupling weight w (1/s)", low=0.0, high=1000.0),
        Param("swing_fraction", float, 0.28, "fraction of the cycle in swing", low=0.05, high=0.95),
        Param("steps_per_cycle", int, 24, "RK4 steps per leg cycle", low=8, high=100000),
    )

    STATE = ("x", "time")   #: carried across learning cycles (mmb_lite.checkpoint)

    def __init__(self, gait: str = "tripod", cycle_s: float = 2 / 3, **params):
        p = with_defaults(self.PARAMS, params, "PhaseCPG")
        self.cycle_s = float(cycle_s)
        self.coupling = p["coupling"]
        self.swing_fraction = p["swing_fraction"]
        self.dt = self.cycle_s / p["steps_per_cycle"]
        self.omega = 2 * np.pi / self.cycle_s
        self.adjacency = np.zeros((6, 6))
        for i, j in EDGES:
            self.adjacency[i, j] = self.adjacency[j, i] = 1.0
        self.adjacency /= self.adjacency.sum(axis=1, keepdims=True)
        self.set_gait(gait)
        self.reset()

    def set_gait(self, gait: str) -> None:
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r} (gaits: {', '.join(GAITS)})")
        self.gait = gait
        th = 2 * np.pi * template(gait)
        self.offset = th[None, :] - th[:, None]   # theta_j - theta_i

    def reset(self, rng: np.random.Generator | None = None) -> None:
        self.x = np.zeros(6) if rng is None else rng.uniform(0, 2 * np.pi, 6)
        self.time = 0.0

    def step(self, phi: np.ndarray, h: float) -> np.ndarray:
        """The phases ``h`` seconds after ``phi`` (one RK4 step), wrapped to [0, 2 pi)."""
        f = lambda p: derivative(p, self.omega, self.coupling, self.adjacency, self.offset)  # noqa: E731
        return rk4_step(f, phi, h) % (2 * np.pi)

    def advance(self, duration: float) -> None:
        n, h = fixed_steps(duration, self.dt)
        x = self.x
        for _ in range(n):
            x = self.step(x, h)
        self.x = x
        self.time += duration

    def readout(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Phase in [0, 1) and swing at phases ``phi`` (a leg with lag theta is behind by
        2 pi theta)."""
        phase = (phi / (2 * np.pi)) % 1.0
        return phase, phase < self.swing_fraction

    def phase(self) -> np.ndarray:
        return self.readout(self.x)[0]

    def swing(self) -> np.ndarray:
        return self.readout(self.x)[1]
