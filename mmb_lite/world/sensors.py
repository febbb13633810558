"""Detectors: a chemical field read where each detector sits on the body, with noise and
scheduled faults.

**Where a detector reads.** A detector has a ``position`` (x forward, y left, metres) in
the body frame of the torso; it reads its field at that point of the body, projected on
the ground: ``backend.body_point(x, y)`` where the backend has it (the planar backend
rotates the point with the torso; the 3-D one carries it with the torso's whole pose, roll
and pitch included), else the rigid planar transform of the backend's pose (x0, y0, h)::

    p = (x0 + cos h x - sin h y,  y0 + sin h x + cos h y)

A detector at (0, 0), the default, reads at the body's centre, exactly the pose's (x0, y0).
Two detectors of one chemical set apart across the body (``position = [0.1, 0.08]`` and
``[0.1, -0.08]``) tell left from right: what the ``tropotaxis`` behaviour compares.

A reading of a detector at position p, experiment time t and learning cycle c::

    z = I(p) + noise_std n1 + relative_noise I(p) n2        n1, n2 ~ N(0, 1)

then, once a fault is active (c >= start_cycle and t >= start_time_s):

* ``dead``  — z = 0;
* ``stuck`` — z holds the reading taken when the fault began;
* ``drift`` — z + value (t - t_onset);
* ``bias``  — z + value;
* ``invert`` — value - z: an exact detector reads this when the source at the target has
  become a sink in a background ``value`` (what was the highest reading is the lowest).

Each detector draws its noise from its own generator, so adding a detector leaves the
others' noise unchanged. Faults apply in the order listed.

**Faults placed relative to convergence** (for studying the automaton's memory: the
change must come after convergence on every seed, whatever cycle that is). With
``after_convergence_cycles = N`` a fault begins ``N`` cycles after the cycle c1 in which the
learner first converged (it acts from cycle c1 + N + 1); with
``end_after_reconvergence_cycles = M`` it ends ``M`` cycles after the cycle c2 in which the
learner converged again after the fault began (it acts up to cycle c2 + M; the change is
undone). The experiment tells the detectors the learner's state at the start of every
cycle (:meth:`Senses.begin_cycle`); ``start_cycle`` and ``start_time_s`` still apply.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def body_point(backend, position: Sequence[float], pose: Sequence[float] | None = None) -> tuple[float, float]:
    """The world (x, y) of the body-frame point ``position`` (x forward, y left, m).

    ``backend.body_point`` where the backend has one; otherwise the rigid planar
    transform of ``pose`` (default ``backend.pose()``). The body's centre (0, 0) is the
    pose's (x, y) itself.
    """
    px, py = position
    pose = backend.pose() if pose is None else pose
    if px == 0.0 and py == 0.0:
        return pose[0], pose[1]
    own = getattr(backend, "body_point", None)
    if own is not None:
        x, y = own(px, py)
        return float(x), float(y)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[0] + c * px - s * py, pose[1] + s * px + c * py


class Detector:
    """One chemical detector (see the module docstring for the reading model).

    ``name`` is what a behaviour's ``inputs`` call it (the chemical's name for the one
    detector of a chemical the reward units read); ``position`` its place in the body frame
    (x forward, y left, m), from ``spec.position`` (default (0, 0), the body's centre).
    """

    def __init__(self, chemical: str, field, spec, rng: np.random.Generator, name: str | None = None):
        self.chemical = chemical
        self.name = name or getattr(spec, "name", "") or chemical
        self.position = tuple(float(v) for v in getattr(spec, "position", (0.0, 0.0)))
        self.field = field
        self.noise_std = spec.noise_std
        self.relative_noise = spec.relative_noise
        self.faults = spec.faults
        self.rng = rng
        self._onset: dict[int, tuple[float, float]] = {}
        # convergence-relative faults: index -> {"first": c, "last": c or None, "left": bool}
        self._window: dict[int, dict] = {}
        self._relative = [i for i, f in enumerate(self.faults) if getattr(f, "after_convergence_cycles", -1) >= 0]

    def _acts(self, i: int, f, cycle: int, time: float) -> bool:
        if cycle < f.start_cycle or time < f.start_time_s:
            return False
        if i not in self._relative:
            return True
        w = self._window.get(i)
        return w is not None and cycle >= w["first"] and (w["last"] is None or cycle <= w["last"])

    def begin_cycle(self, cycle: int, converged: bool, first_converged: int | None) -> list[tuple[int, str]]:
        """Place the convergence-relative faults for ``cycle`` (see the module docstring).

        ``converged``: the learner's state before this cycle; ``first_converged``: the cycle
        in which it first converged (or None). Returns the (fault index, "begin" or "end")
        that happen at the start of this cycle.
        """
        events = []
        for i in self._relative:
            f = self.faults[i]
            w = self._window.get(i)
            if w is None:
                if first_converged is not None and cycle == first_converged + f.after_convergence_cycles + 1:
                    self._window[i] = {"first": cycle, "last": None, "left": False}
                    events.append((i, "begin"))
                continue
            if w["last"] is None and f.end_after_reconvergence_cycles >= 0 and cycle > w["first"]:
                if not converged:
                    w["left"] = True
                elif w["left"]:                     # converged again, in cycle - 1
                    w["last"] = cycle - 1 + f.end_after_reconvergence_cycles
            if w["last"] is not None and cycle == w["last"] + 1:
                events.append((i, "end"))
        return events

    def relative_faults_done(self, cycle: int) -> bool:
        """Every convergence-relative fault has begun, and ended before ``cycle`` if it ends."""
        for i in self._relative:
            w = self._window.get(i)
            if w is None:
                return False
            if self.faults[i].end_after_reconvergence_cycles >= 0 and (w["last"] is None or cycle <= w["last"]):
                return False
        return True

    def checkpoint(self) -> dict:
        """The onset (time, reading) of every active fault (a stuck detector's held value)
        and the windows of the convergence-relative faults."""
        return {"onset": [[i, t, z] for i, (t, z) in self._onset.items()],
                "window": [[i, w["first"], w["last"], w["left"]] for i, w in self._window.items()]}

    def restore(self, state: dict) -> None:
        self._onset = {int(i): (t, z) for i, t, z in state["onset"]}
        self._window = {int(i): {"first": first, "last": last, "left": left}
                        for i, first, last, left in state.get("window", [])}

    def true_value(self, x: float, y: float) -> float:
        return float(self.field(x, y))

    def read(self, x: float, y: float, cycle: int = 1, time: float = 0.0) -> float:
        value = self.true_value(x, y)
        z = value
        if self.noise_std or self.relative_noise:
            n1, n2 = self.rng.standard_normal(2)
            z = value + self.noise_std * n1 + self.relative_noise * value * n2
        for i, f in enumerate(self.faults):
            if not self._acts(i, f, cycle, time):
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
            elif f.kind == "invert":
                z = f.value - z
        return float(z)


class Senses:
    """All detectors of a behaviour, read together at decision points.

    ``read_on(backend, cycle, time)`` reads every detector where it sits on the body (the
    module docstring); ``read(x, y, cycle, time)`` reads all of them at one point. Both
    return the readings in detector order: ``names`` (what a behaviour's inputs name),
    ``chemicals`` (the chemical each reads).
    """

    #: carried across learning cycles (mmb_lite.checkpoint): where the learner converged
    #: and which scheduled changes happened
    STATE = ("_first_converged", "_left_since_change", "_cycle", "changes")

    def __init__(self, detectors: list[Detector]):
        self.detectors = detectors
        self.chemicals = tuple(d.chemical for d in detectors)
        self.names = tuple(d.name for d in detectors)
        self.positions = tuple(d.position for d in detectors)
        self.scales = np.array([d.field.scale for d in detectors])
        self._first_converged: int | None = None
        self._left_since_change = False
        self._cycle = 0
        self.changes: dict[int, list[str]] = {}     #: cycle -> ["I1 begin", ...]

    def read(self, x: float, y: float, cycle: int = 1, time: float = 0.0) -> np.ndarray:
        """Every detector read at the one point (x, y)."""
        return np.array([d.read(x, y, cycle, time) for d in self.detectors])

    def points(self, backend) -> list[tuple[float, float]]:
        """The world (x, y) of every detector on the body now (:func:`body_point`)."""
        pose = backend.pose()
        return [body_point(backend, d.position, pose) for d in self.detectors]

    def read_on(self, backend, cycle: int = 1, time: float = 0.0) -> np.ndarray:
        """Every detector read where it sits on the body of ``backend``'s robot now."""
        return np.array([d.read(x, y, cycle, time) for d, (x, y) in zip(self.detectors, self.points(backend))])

    def begin_cycle(self, cycle: int, converged: bool) -> list[str]:
        """Tell the detectors the learner's state before ``cycle`` (``converged``: some
        p_k > stop_probability). Returns the changes at the start of this cycle, e.g.
        ``["I1 begin"]`` when a convergence-relative fault of the I1 detector begins (also
        kept in ``changes``)."""
        self._cycle = cycle
        if converged and self._first_converged is None:
            self._first_converged = cycle - 1
        if not converged:
            self._left_since_change = True
        out = [f"{d.chemical} {what}" for d in self.detectors
               for _, what in d.begin_cycle(cycle, converged, self._first_converged)]
        if out:
            self.changes[cycle] = out
            self._left_since_change = False
        return out

    def settled(self, converged: bool, window: int = 0) -> bool:
        """After a cycle: True when there are convergence-relative faults, every one has
        begun and (if it ends) ended, and the learner has left convergence and converged
        again since the last change — nothing more will happen in this run. With ``window``
        N > 0 instead: True once N cycles have run from the last change, its own cycle
        counted, whatever the learner did (a fixed observation window after the change)."""
        if not any(d._relative for d in self.detectors) or not self.changes:
            return False
        if not all(d.relative_faults_done(self._cycle) for d in self.detectors):
            return False
        if window > 0:
            return self._cycle >= max(self.changes) + window - 1
        return self._left_since_change and converged
