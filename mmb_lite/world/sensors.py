"""Detectors: a chemical field read at the robot, with noise and scheduled faults.

A reading of a detector at position p, experiment time t and learning cycle c::

    z = I(p) + noise_std n1 + relative_noise I(p) n2        n1, n2 ~ N(0, 1)

then, once a fault is active (c >= start_cycle and t >= start_time_s):

* ``dead``  — z = 0;
* ``stuck`` — z holds the reading taken when the fault began;
* ``drift`` — z + value (t - t_onset);
* ``bias``  — z + value.

Each detector draws its noise from its own generator, so adding a detector leaves the
others' noise unchanged. Faults apply in the order listed.
"""

from __future__ import annotations

import numpy as np


class Detector:
    """One chemical detector (see the module docstring for the reading model)."""

    def __init__(self, chemical: str, field, spec, rng: np.random.Generator):
        self.chemical = chemical
        self.field = field
        self.noise_std = spec.noise_std
        self.relative_noise = spec.relative_noise
        self.faults = spec.faults
        self.rng = rng
        self._onset: dict[int, tuple[float, float]] = {}

    def checkpoint(self) -> dict:
        """The onset (time, reading) of every active fault: a stuck detector's held value."""
        return {"onset": [[i, t, z] for i, (t, z) in self._onset.items()]}

    def restore(self, state: dict) -> None:
        self._onset = {int(i): (t, z) for i, t, z in state["onset"]}

    def true_value(self, x: float, y: float) -> float:
        return float(self.field(x, y))

    def read(self, x: float, y: float, cycle: int = 1, time: float = 0.0) -> float:
        value = self.true_value(x, y)
        z = value
        if self.noise_std or self.relative_noise:
            n1, n2 = self.rng.standard_normal(2)
            z = value + self.noise_std * n1 + self.relative_noise * value * n2
        for i, f in enumerate(self.faults):
            if cycle < f.start_cycle or time < f.start_time_s:
                continue
            if i not in self._onset:
                self._onset[i] = (time, z)
            t0, z0 = self._onset[i]
            if f.kind == "dead":
                z = 0.0
            elif f.kind == "stuck":
                z = z0
            elif f.kind == "drift":
                z = z + f.value * (time - t0)
            elif f.kind == "bias":
                z = z + f.value
        return float(z)


class Senses:
    """All detectors of a behaviour, read together at decision points.

    ``read(x, y, cycle, time)`` returns the readings in ``chemicals`` order.
    """

    def __init__(self, detectors: list[Detector]):
        self.detectors = detectors
        self.chemicals = tuple(d.chemical for d in detectors)
        self.scales = np.array([d.field.scale for d in detectors])

    def read(self, x: float, y: float, cycle: int = 1, time: float = 0.0) -> np.ndarray:
        return np.array([d.read(x, y, cycle, time) for d in self.detectors])
