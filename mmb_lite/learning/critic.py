"""The critic: did the behaviour do its job?

The critic of the Pursuing Motor Map (``critics`` plugin ``distance``) watches the
evaluation run — the trained map driving the robot from the learning example's start,
without learning or exploration, for up to ``t_max_s`` — and says *success* when

* ``rule = "any_time"`` (default): the robot's distance to the target is at most
  ``d_threshold_m`` at some sample time t <= t_max_s. Nothing makes the robot stop at
  the target, so it may walk past it; reaching it is what counts.
* ``rule = "at_end"``: the distance at the last sample (t = t_max_s) is at most
  ``d_threshold_m``. (With a robot that never stops this fails for every instantiation;
  kept so students can see why.)

Distances are sampled at every communication step of the co-simulation.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import Param, with_defaults


class DistanceCritic:
    PARAMS: ClassVar[tuple[Param, ...]] = (Param("rule", str, "any_time", "when the distance counts", choices=("any_time", "at_end")),)

    def __init__(self, d_threshold_m: float, t_max_s: float, **params: Any) -> None:
        self.d_threshold = float(d_threshold_m)
        self.t_max = float(t_max_s)
        self.rule = with_defaults(self.PARAMS, params, "DistanceCritic")["rule"]

    def settled(self, distance: float) -> bool:
        """True once the verdict cannot change (the evaluation may stop early)."""
        return self.rule == "any_time" and distance <= self.d_threshold

    def __call__(self, times: np.ndarray, distances: np.ndarray) -> bool:
        """The verdict on an evaluation: samples ``distances`` (m) at ``times`` (s)."""
        times = np.asarray(times)
        distances = np.asarray(distances)
        inside = times <= self.t_max + 1e-9
        if not inside.any():
            return False
        if self.rule == "any_time":
            return bool(np.min(distances[inside]) <= self.d_threshold)
        return bool(distances[inside][-1] <= self.d_threshold)
