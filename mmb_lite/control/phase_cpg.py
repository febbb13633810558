"""A phase-oscillator CPG of the Ijspeert kind (``mmb_lite.cpg`` plugin ``phase``).

Six phase oscillators, one per leg, on the same edges as the CNN CPG::

    phi_i' = 2 pi / cycle_s + (w / deg_i) sum_j sin(phi_j - phi_i - 2 pi (theta_j - theta_i))

with theta the gait's lags. The locked state is exactly the template. A leg swings for
the first ``swing_fraction`` of its phase. It is the simplest CPG that produces the same
interface as :class:`~mmb_lite.control.cnn_cpg.CNNCPG`, so lessons can compare them.
"""

from __future__ import annotations

import numpy as np

from ..params import Param
from .gaits import EDGES, GAITS, template


class PhaseCPG:
    PARAMS = (
        Param("coupling", float, 4.0, "coupling weight w (1/s)", low=0.0, high=1000.0),
        Param("swing_fraction", float, 0.28, "fraction of the cycle in swing", low=0.05, high=0.95),
        Param("steps_per_cycle", int, 24, "RK4 steps per leg cycle", low=8, high=100000),
    )

    STATE = ("phi", "time")   #: carried across learning cycles (mmb_lite.checkpoint)

    def __init__(self, gait: str = "tripod", cycle_s: float = 2 / 3, coupling: float = 4.0,
                 swing_fraction: float = 0.28, steps_per_cycle: int = 24):
        self.cycle_s = float(cycle_s)
        self.coupling = coupling
        self.swing_fraction = swing_fraction
        self.dt = self.cycle_s / steps_per_cycle
        self.omega = 2 * np.pi / self.cycle_s
        self._adj = np.zeros((6, 6))
        for i, j in EDGES:
            self._adj[i, j] = self._adj[j, i] = 1.0
        self._adj /= self._adj.sum(axis=1, keepdims=True)
        self.set_gait(gait)
        self.reset()

    def set_gait(self, gait: str) -> None:
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r} (gaits: {', '.join(GAITS)})")
        self.gait = gait
        th = 2 * np.pi * template(gait)
        self._offset = th[None, :] - th[:, None]   # theta_j - theta_i

    def reset(self, rng: np.random.Generator | None = None) -> None:
        self.phi = np.zeros(6) if rng is None else rng.uniform(0, 2 * np.pi, 6)
        self.time = 0.0

    def _f(self, phi: np.ndarray) -> np.ndarray:
        diff = phi[None, :] - phi[:, None] + self._offset
        return self.omega + self.coupling * np.sum(self._adj * np.sin(diff), axis=1)

    def advance(self, duration: float) -> None:
        n = max(1, int(round(duration / self.dt)))
        h = duration / n
        phi = self.phi
        for _ in range(n):
            k1 = self._f(phi)
            k2 = self._f(phi + 0.5 * h * k1)
            k3 = self._f(phi + 0.5 * h * k2)
            k4 = self._f(phi + h * k3)
            phi = phi + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        self.phi = phi % (2 * np.pi)
        self.time += duration

    def phase(self) -> np.ndarray:
        # phase increases with phi; a leg with lag theta has phi behind by 2 pi theta
        return (self.phi / (2 * np.pi)) % 1.0

    def swing(self) -> np.ndarray:
        return self.phase() < self.swing_fraction
