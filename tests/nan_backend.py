"""A deliberately broken backend for the tests: its physics turns to NaN after 30 s."""

import math

from mmb_lite.backends.planar import PlanarBackend


class NaNBackend(PlanarBackend):
    """Planar physics that produces a non-finite state after ``fail_after_s``."""

    PARAMS = PlanarBackend.PARAMS
    fail_after_s = 30.0

    def step(self, n: int = 1) -> None:
        if self.time + n * self.dt > self.fail_after_s:
            self.torso.position = (math.nan, 0.0)
        super().step(n)
