"""The Motor Map's protocol loops, written once: training and the greedy evaluation.

The paper trains a Motor Map on "one learning example": from one start configuration,
``epochs`` epochs (paper: N = 100) of ``decisions`` decisions (paper: 4), the robot put
back at the start before each epoch; then the trained map is evaluated from the same
start without exploration and without learning. Per decision::

    x = inputs(z)                     z: the sensors' reading at the robot
    y, c = map.act(x)                 heading set-point: winner's output + exploration
    the world carries out y           (turn toward y, then one stride)
    dR = R(z_after) - R(z_before)     the reward increase, eq. (1)
    map.learn(x, c, y, dR)

Both loops run in any :class:`MotorMapWorld`: the robot's co-simulation seen through its
sensors (:class:`RobotWorld`) or the kinematic pursuit task
(:class:`~mmb_lite.world.kinematic.KinematicPursuit`), and with any behaviour plugin — the
Motor Map or a baseline (:mod:`mmb_lite.control.baselines`). Two optional members of a
behaviour are honoured here, so every caller of the loops gets them:

* ``frame`` — ``"world"`` (default): ``act`` returns a heading set-point in the world
  frame; ``"body"``: a turn relative to the body's heading at the decision, and the world
  is asked for ``wrap(heading + turn)`` (:func:`set_point`). ``learn`` gets the action as
  ``act`` returned it (the turn).
* ``begin(world)`` — called each time the robot has been placed at a start: the behaviour
  forgets its last path (klinotaxis) and may read ``world.pose()`` and ``world.target``
  during the run (the oracle).

>>> from mmb_lite.world.kinematic import KinematicPursuit, inverse_intensity_reward
>>> task = KinematicPursuit(target=(2.5, 0.0), rng=np.random.default_rng(0))
>>> mm = MotorMap(n_inputs=1, rng=np.random.default_rng(1))                # doctest: +SKIP
>>> train(mm, task, (0.0, 0.0), inverse_intensity_reward)                  # doctest: +SKIP
>>> evaluate(mm, task, (0.0, 0.0), max_decisions=12); task.distances()     # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import Callable, Protocol, Sequence

import numpy as np

from .angles import wrap_angle
from .cosim import CoSimulation, Trace

Reward = Callable[[np.ndarray], float]


class MotorMapWorld(Protocol):
    """What a Motor Map acts in."""

    running: bool       #: False once the run has ended (e.g. the evaluation time is up)

    def place(self, start) -> None:
        """Put the robot at the start configuration (x, y[, heading]) at rest."""

    def sense(self) -> np.ndarray:
        """One reading of the sensors at the robot (may be noisy: read once per state)."""

    def inputs(self, reading: np.ndarray) -> np.ndarray:
        """The Motor Map's input x from a reading."""

    def act(self, heading: float) -> None:
        """Carry out one decision: reach heading set-point ``heading`` (rad, world frame)."""

    def pose(self) -> tuple[float, float, float]:
        """The robot's (x, y, heading) now (what body-frame behaviours and the oracle need)."""

    target: tuple[float, float] | None   #: the target's (x, y), for the oracle (None: unknown)


class Behavior(Protocol):
    """The part of a behaviour plugin the loops use (the Motor Map's); a behaviour may also
    have ``frame`` and ``begin(world)`` (the module docstring)."""

    def reset(self, first_input: np.ndarray) -> None: ...
    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]: ...
    def learn(self, x: np.ndarray, c: int, y: float, delta_reward: float) -> bool: ...


def set_point(behavior: object, world: MotorMapWorld, action: float) -> float:
    """The world-frame heading set-point of ``action``: itself for a behaviour in the world
    frame (the default), ``wrap(heading + action)`` for one in the body frame (``behavior``:
    anything with that ``frame`` attribute, e.g. a Gymnasium agent's environment)."""
    if getattr(behavior, "frame", "world") == "body":
        return float(wrap_angle(world.pose()[2] + action))
    return action


def begin(behavior: Behavior, world: MotorMapWorld) -> None:
    """Tell ``behavior`` (if it asks, by a ``begin`` method) that the robot was placed at a start."""
    hook = getattr(behavior, "begin", None)
    if hook is not None:
        hook(world)


def train(behavior: Behavior, world: MotorMapWorld, start, reward: Reward, epochs: int = 100,
          decisions: int = 4, observe: Callable[[np.ndarray, int, float, float, bool], None] | None = None) -> int:
    """The paper's training on one learning example; returns the accepted moves.

    The map is reset at the start's input, then ``epochs`` epochs of ``decisions``
    decisions, each epoch from ``start``. ``reward(reading)`` is R of eq. (1).
    ``observe(x, winner, action, delta_reward, accepted)``, if given, is called after each
    learning step (to log how the map learns; it must not act on the world).
    """
    world.place(start)
    behavior.reset(first_input=world.inputs(world.sense()))
    accepted = 0
    for _ in range(epochs):
        world.place(start)
        begin(behavior, world)
        z = world.sense()
        r = reward(z)
        for _ in range(decisions):
            x = world.inputs(z)
            y, c = behavior.act(x, explore=True)
            world.act(set_point(behavior, world, y))
            z = world.sense()
            r_new = reward(z)
            ok = behavior.learn(x, c, y, r_new - r)
            if observe is not None:
                observe(x, c, y, r_new - r, ok)
            accepted += ok
            r = r_new
    return accepted


def evaluate(behavior: Behavior, world: MotorMapWorld, start, max_decisions: int | None = None) -> int:
    """The greedy run from ``start``: no exploration, no learning, until the world stops
    running (or after ``max_decisions``). Returns the number of decisions taken; what
    happened is recorded by the world."""
    world.place(start)
    begin(behavior, world)
    n = 0
    while world.running and (max_decisions is None or n < max_decisions):
        y, _ = behavior.act(world.inputs(world.sense()), explore=False)
        world.act(set_point(behavior, world, y))
        n += 1
    return n


class RobotWorld:
    """The co-simulated robot as a :class:`MotorMapWorld`.

    Parameters
    ----------
    cosim : the :class:`~mmb_lite.cosim.CoSimulation` (backend, CPG, locomotion)
    sense : reads the sensors at the robot's present pose
    inputs : the Motor Map input from a reading
    record : keep a :class:`~mmb_lite.cosim.Trace` of every communication point
        (``trace``) from each :meth:`place` on
    t_end : with ``record``, the run ends after this much simulated time (s)
    stop : with ``record``, the run ends at the first pose (x, y, heading) where this is
        true (also the start pose)
    target : the target's (x, y), for a behaviour that is told it (the oracle)
    """

    def __init__(self, cosim: CoSimulation, sense: Callable[[], np.ndarray],
                 inputs: Callable[[np.ndarray], np.ndarray], record: bool = False,
                 t_end: float = math.inf, stop: Callable[[tuple], bool] | None = None,
                 target: Sequence[float] | np.ndarray | None = None):
        self.cosim = cosim
        self.target = None if target is None else (float(target[0]), float(target[1]))
        self.sense = sense
        self.inputs = inputs
        self.record = record
        self.t_end = t_end
        self.stop = stop
        self.trace: Trace | None = None
        self.running = True

    def place(self, start) -> None:
        self.cosim.place(start)
        self.running = True
        if self.record:
            pose = self.cosim.backend.pose()
            self.trace = Trace(times=[0.0], poses=[pose])
            self.running = not (self.stop is not None and self.stop(pose))

    def pose(self) -> tuple[float, float, float]:
        return self.cosim.backend.pose()

    def act(self, heading: float) -> None:
        if self.trace is None:
            self.cosim.reach(heading)
        else:
            self.running = self.cosim.reach(heading, record=self.trace, t_end=self.t_end, stop=self.stop)
