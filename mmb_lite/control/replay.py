"""Replaying a CPG's float orbit once it has become periodic: a layer around any
autonomous, fixed-step CPG.

A CPG without sensory feedback is an *autonomous* system: its next state depends on its
present state alone. Integrated with a fixed step it is a deterministic map of a finite
set (the float64 vectors) onto itself, so its orbit is eventually periodic.
:class:`OrbitReplay` wraps such a CPG, watches its state at a checkpoint every cycle
(one dictionary look-up of the state's bytes), and when a checkpoint state comes back it
records one period — the states and the phase and swing signals read out from them —
and from then on serves them from the record. The record is made by the wrapped CPG's
own ``step`` (for the CNN CPG: its cell's definition, integrated), so these are the
numbers integration would give, bit for bit (``tests/test_cpg.py`` checks it), at the
cost of an index increment.
How soon the CNN CPG's orbit repeats: docs/performance.md.

Until then, because the future of an autonomous system is fixed by its present, the
layer integrates *ahead*: at each checkpoint the states up to the next one (one cycle),
and their phases and swing at once when they are first asked for; each step then serves
the next of them. Same states, same read-outs (each is what ``step`` and ``readout``
give, in the same order); what it saves is the per-step overhead of reading out one
state at a time.

What the wrapped CPG must provide (beyond the :class:`~mmb_lite.control.cpg.CPG`
interface), see :class:`~mmb_lite.control.cpg.FixedStepCPG`:

* ``x`` — its state, an array it never changes in place;
* ``step(x, h)`` — the pure one-step map (the state ``h`` seconds after ``x``);
* ``readout(x)`` — ``(phase, swing)`` at state ``x``, a pure function;
* ``dt``, ``cycle_s``, ``time`` — its step, its cycle and its clock.

and, if it can do them faster than one state at a time (the CNN CPG can):

* ``trajectory(x, h, n)`` — the ``n`` states after ``x``, each ``step(., h)`` of the one
  before;
* ``readouts(xs)`` — ``(phases, swings)`` of a stack of states ``xs`` (k, ...), each row
  ``readout`` of that state.

The wrapped CPG is driven through this layer (its state is set with :attr:`OrbitReplay.x`,
:meth:`~OrbitReplay.reset`, :meth:`~OrbitReplay.restore`, :meth:`~OrbitReplay.set_gait`),
since what it integrated ahead or recorded assumes the dynamics stay as they are.

Usage::

    cpg = OrbitReplay(CNNCPG(gait="tripod", cycle_s=2 / 3))
    cpg.advance(600.0)
    cpg.replaying            # True: the orbit repeated and is being replayed
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .integrate import fixed_steps

MAX_PERIOD = 32768
"""Longest period (steps) worth recording: about 20 MB of states and read-outs."""


class Orbit:
    """Detects and records a periodic float orbit of a fixed-step autonomous map.

    Parameters
    ----------
    stride : steps between checkpoints (the CPG's steps per cycle)
    max_period : longest period (steps) worth recording; 0 never records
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
        self.readouts: list[tuple] = []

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

    def record(self, x: np.ndarray, period: int, trajectory: Callable[[np.ndarray, int], list],
               readouts: Callable[[list], list]) -> bool:
        """Record one period starting at ``x`` and what ``readouts`` derives from its states.

        ``trajectory(x, n)`` gives the ``n`` states after ``x``; ``readouts(states)`` a
        ``(phase, swing)`` per state. Returns False (and records nothing) if the orbit
        does not close after ``period`` steps, which cannot happen for a deterministic step.
        """
        after = trajectory(x, period)
        if after[-1].tobytes() != x.tobytes():
            return False
        states = [x, *after[:-1]]
        outs = readouts(states)
        for arrays in zip(states, *zip(*outs)):
            for a in arrays:
                a.flags.writeable = False     # a caller cannot change what is replayed
        self.states, self.readouts = states, outs
        self.period = period
        self.index = 0
        self._checkpoints.clear()
        return True


class OrbitReplay:
    """A fixed-step CPG that replays its orbit once it repeats (same numbers, bit for bit).

    Everything not defined here (``gait``, ``swing_fraction``, ``tau``, ``state`` ...) is
    the wrapped CPG's, which is kept in step: its ``x`` and ``time`` are always current.
    While integrating, the phase and swing arrays of a step are shared by the calls of
    that step (as a replayed step's are, which are read-only).
    """

    _ahead: list[np.ndarray]                 # the states up to the next checkpoint ...
    _ahead_index: int                        # ... of which this many are served
    _ahead_readouts: list[tuple] | None      # their (phase, swing), once asked for

    def __init__(self, cpg, max_period: int = MAX_PERIOD):
        self.cpg = cpg
        self._orbit = Orbit(max(1, int(round(cpg.cycle_s / cpg.dt))), max_period)
        self._steps: tuple[float | None, int, float] = (None, 0, 0.0)   # (duration, n, h) of the last advance
        self._drop_ahead()

    def __getattr__(self, name: str):
        if name == "cpg":                    # not set yet (e.g. while unpickling)
            raise AttributeError(name)
        return getattr(self.cpg, name)

    @property
    def replaying(self) -> bool:
        """True while the periodic float orbit is replayed rather than integrated."""
        return self._orbit.period > 0

    @property
    def period(self) -> int:
        """Length (steps) of the orbit being replayed; 0 while integrating."""
        return self._orbit.period

    @property
    def x(self) -> np.ndarray:
        return self.cpg.x

    @x.setter
    def x(self, value) -> None:
        self.cpg.x = np.array(value, dtype=float).reshape(np.shape(self.cpg.x))
        self._orbit.clear()
        self._drop_ahead()

    def reset(self, rng: np.random.Generator | None = None) -> None:
        self.cpg.reset(rng)
        self._orbit.clear()
        self._drop_ahead()

    def checkpoint(self) -> dict | None:
        """The wrapped CPG's declared state (:mod:`mmb_lite.checkpoint`); the record is not saved."""
        from .. import checkpoint

        return checkpoint.capture(self.cpg)

    def restore(self, state: dict | None) -> None:
        """Put the wrapped CPG's state back; integration resumes from it, and finds the
        orbit again (the same numbers as replaying it)."""
        from .. import checkpoint

        checkpoint.restore(self.cpg, state)
        self._orbit.clear()
        self._drop_ahead()

    def set_gait(self, gait: str) -> None:
        self.cpg.set_gait(gait)
        self._orbit.clear()
        self._drop_ahead()

    def advance(self, duration: float) -> None:
        """Advance ``duration`` seconds: replayed if the orbit is known for this step."""
        cpg, orbit = self.cpg, self._orbit
        last, n, h = self._steps
        if duration != last:                 # the co-simulation always advances by the same h
            n, h = fixed_steps(duration, cpg.dt)
            self._steps = (duration, n, h)
        cpg.time += duration
        if orbit.period and h == orbit.h:
            orbit.index = i = (orbit.index + n) % orbit.period
            cpg.x = orbit.states[i]
            return
        if h != orbit.h:
            orbit.clear(h)
            self._drop_ahead()
        x, stride, count = cpg.x, orbit.stride, orbit.count
        ahead, i = self._ahead, self._ahead_index
        if i and ahead[i - 1] is not x and not self._served(x):   # not the state this layer left
            self._drop_ahead()
            ahead, i = self._ahead, 0
        for k in range(n):
            if i == len(ahead):              # integrate up to the next checkpoint
                ahead, i = self._trajectory(x, h, stride - count), 0
                self._ahead, self._ahead_index, self._ahead_readouts = ahead, 0, None
            x = ahead[i]
            i += 1
            count += 1
            if count == stride:
                count = 0                    # what checkpoint sets
                period = orbit.checkpoint(x)
                if period and orbit.record(x, period, lambda y, m: self._trajectory(y, h, m), self._readouts):
                    orbit.index = j = (n - 1 - k) % period
                    x = orbit.states[j]
                    self._drop_ahead()
                    ahead, i = self._ahead, 0
                    break
        orbit.count = count
        self._ahead_index = i
        cpg.x = x

    def phase(self) -> np.ndarray:
        """Each leg's phase in [0, 1); read-only while the orbit is replayed."""
        orbit = self._orbit
        if orbit.period:
            return orbit.readouts[orbit.index][0]
        i, x = self._ahead_index, self.cpg.x
        if i and (self._ahead[i - 1] is x or self._served(x)):
            return (self._ahead_readouts or self._read_ahead())[i - 1][0]
        return self.cpg.phase()

    def swing(self) -> np.ndarray:
        """True for legs in swing; read-only while the orbit is replayed."""
        orbit = self._orbit
        if orbit.period:
            return orbit.readouts[orbit.index][1]
        i, x = self._ahead_index, self.cpg.x
        if i and (self._ahead[i - 1] is x or self._served(x)):
            return (self._ahead_readouts or self._read_ahead())[i - 1][1]
        return self.cpg.swing()

    # -- integrating ahead ------------------------------------------------------------
    def _drop_ahead(self) -> None:
        """Forget the states integrated ahead (the state or the dynamics changed)."""
        self._ahead = []
        self._ahead_index = 0
        self._ahead_readouts = None

    def _served(self, x: np.ndarray) -> bool:
        """Whether ``x`` is the state integrated ahead that was served last (the wrapped
        CPG's state after an advance, unless it was changed behind this layer's back)."""
        i = self._ahead_index
        if not i:
            return False
        last = self._ahead[i - 1]
        return last is x or (isinstance(x, np.ndarray) and x.dtype == last.dtype and x.shape == last.shape
                             and x.tobytes() == last.tobytes())

    def _read_ahead(self) -> list[tuple]:
        """``(phase, swing)`` of every state integrated ahead, read out at once (the first
        time one of them is asked for)."""
        self._ahead_readouts = readouts = self._readouts(self._ahead)
        return readouts

    def _trajectory(self, x: np.ndarray, h: float, n: int) -> list[np.ndarray]:
        """The ``n`` states after ``x`` in steps of ``h``: the wrapped CPG's ``trajectory``,
        or its ``step`` ``n`` times."""
        cpg = self.cpg
        many = getattr(cpg, "trajectory", None)
        if many is not None:
            return many(x, h, n)
        step, states = cpg.step, []
        for _ in range(n):
            x = step(x, h)
            states.append(x)
        return states

    def _readouts(self, states: list[np.ndarray]) -> list[tuple]:
        """``(phase, swing)`` of each state: the wrapped CPG's ``readouts`` of them stacked,
        or its ``readout`` of each."""
        cpg = self.cpg
        many = getattr(cpg, "readouts", None)
        if many is None:
            return [cpg.readout(x) for x in states]
        phases, swings = many(np.array(states))
        return list(zip(phases, swings))
