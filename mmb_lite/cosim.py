"""The co-simulation master: one multi-rate loop for every backend.

Three sub-models advance at their own rates and exchange signals only at fixed
communication points, every ``h`` seconds of simulated time:

* the CPG integrates itself over ``h`` with its own step;
* the locomotion mapping turns the CPG's phases and the steering into leg commands,
  which the backend holds for ``substeps`` physics steps of ``backend.dt``
  (``substeps = round(cpg.dt / dt_nominal)``; a backend with ``set_dt`` gets
  ``dt = cpg.dt / substeps``, so ``h = cpg.dt`` exactly and the CPG is sampled at the same
  phases every cycle);
* the behaviour decides at *decision points*: there the sensors are read and the
  behaviour returns a heading set-point, which :class:`HeadingSetpoint` reaches (turn in
  place, then one leg cycle of stride) before the next decision point.

:meth:`CoSimulation.reach` carries out one decision and, on request, records the pose at
every communication point into a :class:`Trace` (what the critic and the plots need); the
decisions themselves are made by :mod:`mmb_lite.training`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .control.locomotion import HeadingSetpoint, LocomotionMapping


@dataclass
class Trace:
    """What :meth:`CoSimulation.reach` and :meth:`CoSimulation.walk` recorded."""

    times: list = field(default_factory=list)    #: communication-point times (s, since run start)
    poses: list = field(default_factory=list)    #: (x, y, heading) there
    duration: float = 0.0                        #: simulated time recorded (s)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.times), np.asarray(self.poses).reshape(-1, 3)


class CoSimulation:
    """Couples a CPG, the locomotion mapping, a heading controller and a backend.

    Parameters
    ----------
    backend : a :class:`~mmb_lite.backends.base.Backend`
    cpg : a CPG plugin instance
    locomotion : the scenario's :class:`~mmb_lite.scenario.Locomotion` table
    """

    STATE = ("time",)   #: the clock carries across learning cycles (mmb_lite.checkpoint)

    def __init__(self, backend, cpg, locomotion):
        self.backend = backend
        self.cpg = cpg
        # communication step = the CPG's step = an integer number of physics steps; the
        # physics step is shortened or lengthened (by at most a third) to fit
        self.substeps = max(1, int(round(cpg.dt / backend.dt)))
        if hasattr(backend, "set_dt"):
            backend.set_dt(cpg.dt / self.substeps)
        self.h = self.substeps * backend.dt
        self.mapping = LocomotionMapping(math.radians(locomotion.stride_amplitude_deg),
                                         cpg.swing_fraction, cpg.cycle_s)
        self.heading = HeadingSetpoint(math.radians(locomotion.turn_tolerance_deg),
                                       locomotion.turn_timeout_s, locomotion.heading_gain,
                                       locomotion.max_stride_asymmetry, cpg.cycle_s)
        self.time = 0.0

    def place(self, pose: tuple[float, float, float]) -> None:
        """Put the robot at (x, y, heading rad) at rest; the CPG keeps its rhythm."""
        self.backend.reset(pose)
        self.mapping.reset()
        self.heading.mode = "idle"

    def tick(self, steer: float) -> None:
        """One communication step with steering ``steer``."""
        cpg = self.cpg
        cpg.advance(self.h)
        self.backend.apply(self.mapping(cpg.phase(), cpg.swing(), steer, self.h))
        self.backend.step(self.substeps)
        self.time += self.h

    def reach(self, heading: float, record: Trace | None = None, t_end: float = math.inf,
              stop: Callable[[tuple], bool] | None = None) -> bool:
        """Reach heading set-point ``heading`` (rad): turn, then one stride.

        Records every communication point into ``record``; returns False if the run
        was cut short by ``t_end`` (run time) or by ``stop(pose)``.
        """
        ctrl = self.heading
        ctrl.start(heading)
        backend, cpg, mapping = self.backend, self.cpg, self.mapping
        # the body of tick(), with the lookups hoisted: this loop is where runs spend their time
        advance, phase, swing, steer = cpg.advance, cpg.phase, cpg.swing, ctrl.steer
        apply, step, get_pose = backend.apply, backend.step, backend.pose
        h, n = self.h, self.substeps
        pose = get_pose()
        while ctrl.mode != "idle":
            u = steer(pose[2], h)
            advance(h)
            apply(mapping(phase(), swing(), u, h))
            step(n)
            self.time += h
            pose = get_pose()
            if record is not None:
                record.duration += self.h
                record.times.append(record.duration)
                record.poses.append(pose)
                if record.duration >= t_end - 1e-9 or (stop is not None and stop(pose)):
                    return False
        return True

    def walk(self, steer: float, duration: float, record: Trace | None = None) -> None:
        """Walk with a constant steering command for ``duration`` s (tests, lessons)."""
        n = int(round(duration / self.h))
        for _ in range(n):
            self.tick(steer)
            if record is not None:
                record.duration += self.h
                record.times.append(record.duration)
                record.poses.append(self.backend.pose())
