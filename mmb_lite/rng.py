"""Random streams: one root SeedSequence, one keyed child per component.

Every component that draws random numbers gets its own ``numpy.random.Generator``
from :meth:`Streams.generator`, keyed by a stable name (``"learner"``,
``"sensor:I2"``, ...). A child's stream depends only on the root seed and its name, so
adding a component or a sensor never changes the others' numbers. Nothing in mmb-lite
touches numpy's global random state.

:class:`Streams` remembers every generator it handed out, so the state of all of them
can be saved at a cycle boundary and put back (:meth:`state`, :meth:`restore`) — how a
resumed run draws exactly the numbers the uninterrupted one would.
"""

from __future__ import annotations

import zlib

import numpy as np


class Streams:
    """Named, independent generators spawned from ``SeedSequence(seed)``.

    ``spawn_key`` makes the root the child ``SeedSequence(seed, spawn_key=spawn_key)``: one
    seed, many independent sets of streams (:mod:`mmb_lite.evaluation` gives each start of its
    grid its own, so a start draws the same numbers whichever worker runs it).
    """

    def __init__(self, seed: int, spawn_key: tuple[int, ...] = ()):
        self.seed = int(seed)
        self.root = np.random.SeedSequence(self.seed, spawn_key=tuple(int(k) for k in spawn_key))
        self.handed_out: list[tuple[str, np.random.Generator]] = []

    def sequence(self, name: str) -> np.random.SeedSequence:
        key = zlib.crc32(name.encode("utf-8"))
        return np.random.SeedSequence(self.root.entropy, spawn_key=(*self.root.spawn_key, key))

    def generator(self, name: str) -> np.random.Generator:
        g = np.random.Generator(np.random.PCG64(self.sequence(name)))
        self.handed_out.append((name, g))
        return g

    def state(self) -> list:
        """``[name, bit_generator.state]`` of every generator handed out, in order."""
        return [[name, g.bit_generator.state] for name, g in self.handed_out]

    def restore(self, state: list) -> None:
        """Put back the states :meth:`state` returned (the same generators, in the same order)."""
        names = [n for n, _ in self.handed_out]
        if [n for n, _ in state] != names:
            raise ValueError(f"saved streams {[n for n, _ in state]} are not this run's {names}")
        for (_, g), (_, s) in zip(self.handed_out, state):
            g.bit_generator.state = s
