"""Random streams: one root SeedSequence, one keyed child per component.

Every component that draws random numbers gets its own ``numpy.random.Generator``
from :meth:`Streams.generator`, keyed by a stable name (``"learner"``,
``"sensor:I2"``, ...). A child's stream depends only on the root seed and its name, so
adding a component or a sensor never changes the others' numbers. Nothing in mmb-lite
touches numpy's global random state.
"""

from __future__ import annotations

import zlib

import numpy as np


class Streams:
    """Named, independent generators spawned from ``SeedSequence(seed)``."""

    def __init__(self, seed: int):
        self.seed = int(seed)
        self.root = np.random.SeedSequence(self.seed)

    def sequence(self, name: str) -> np.random.SeedSequence:
        key = zlib.crc32(name.encode("utf-8"))
        return np.random.SeedSequence(self.root.entropy, spawn_key=(*self.root.spawn_key, key))

    def generator(self, name: str) -> np.random.Generator:
        return np.random.Generator(np.random.PCG64(self.sequence(name)))
