"""Baseline behaviours: what the Motor Map's "Pursuing target" is measured against.

Each is a ``mmb_lite.behaviors`` plugin, named in a scenario's ``[behavior]`` table exactly
where the Motor Map is (``plugin = "oracle"``), so it runs in the paper's protocol, in
studies and in ``mmb-lite evaluate``. None of them learns: ``learn`` changes nothing and
returns False, so the protocol's training epochs only walk the robot, and the critic's
verdict on the evaluation is the baseline's own success. Each decision returns a heading
set-point that the robot reaches (turn, then one stride), as the Motor Map's does.

============== ================================ ===========================================
plugin         rule (one decision)              what it stands for
============== ================================ ===========================================
oracle         y = bearing of the target        an upper bound: a robot told where the
                                                target is (a map and a position fix)
fixed_heading  y = heading_deg (world frame)    a compass course: menotaxis, the fixed
                                                angle to a celestial cue a dung beetle
                                                keeps rolling its ball; what a Motor Map
                                                whose every neuron learned one heading
                                                does
random_heading y ~ U(-180, 180) deg, world      chance: a random walk of one stride per
                                                decision
klinotaxis     run: turn 0 while the reading    successive comparison by one detector
               rose since the last decision;    along the robot's own path: the run-and-
               tumble: a uniform turn within    tumble of E. coli (Berg and Brown 1972;
               +-tumble_deg when it fell        strictly klinokinesis with adaptation in
                                                Fraenkel and Gunn's terms)
tropotaxis     turn = clip(gain (L - R) /       simultaneous comparison by two detectors
               (L + R), +-max_turn_deg)         set apart across the body: a woodlouse or
                                                an ant with two antennae; Braitenberg's
                                                vehicle 2b (crossed wiring turns toward
                                                the source)
============== ================================ ===========================================

The oracle, fixed_heading and random_heading ignore their inputs (a scenario still names
one, as ``[behavior] inputs`` requires); klinotaxis reads its one input, tropotaxis its two,
``inputs = [LEFT, RIGHT]``: two detectors of one chemical placed across the body, e.g.::

    [[sensors]]
    name = "I1L"
    chemical = "I1"
    position = [0.1, 0.08]       # m, body frame: x forward, y left
    [[sensors]]
    name = "I1R"
    chemical = "I1"
    position = [0.1, -0.08]

    [behavior]
    plugin = "tropotaxis"
    inputs = ["I1L", "I1R"]

klinotaxis and tropotaxis act in the body frame (``frame = "body"``: their output is a
turn, :func:`mmb_lite.training.set_point`); the others in the world frame. Random numbers
come only from the generator the run hands the behaviour (its ``behavior`` stream): the
same seed, the same walk.

Usage outside a scenario (any :class:`~mmb_lite.training.MotorMapWorld`)::

    b = Tropotaxis(n_inputs=2, rng=np.random.default_rng(0), gain=20.0)
    training.evaluate(b, world, start)        # begin(world) is called for you
"""

from __future__ import annotations

import math

import numpy as np

from ..params import Param, with_defaults


class Baseline:
    """What every baseline shares: no learning, no weights, no state across starts."""

    NAME = "baseline"
    PARAMS: tuple[Param, ...] = ()
    N_INPUTS: int | None = None      #: inputs it reads (None: it ignores them)
    frame = "world"                  #: act's set-point is a world heading (or "body": a turn)

    def __init__(self, n_inputs: int, rng: np.random.Generator, **params):
        self.params = with_defaults(self.PARAMS, params, type(self).__name__)
        self.n_inputs = int(n_inputs)
        self.rng = rng
        self.world = None

    @classmethod
    def check_params(cls, params: dict) -> None:
        """A scenario's ``[behavior]`` names as many inputs as the rule reads (exit 2 otherwise)."""
        n = cls.N_INPUTS
        inputs = params.get("inputs", ())
        if n is not None and len(inputs) != n:
            what = "one detector" if n == 1 else "two detectors: [LEFT, RIGHT]"
            raise ValueError(f"inputs: the {cls.NAME} behaviour reads {what}, got {len(inputs)} ({', '.join(inputs)}); "
                             "set behavior.inputs")

    @classmethod
    def check_detectors(cls, inputs: tuple[str, ...], detectors: dict[str, tuple[str, tuple[float, ...]]]) -> None:
        """The detectors the inputs name fit the rule (``detectors``: name -> (chemical,
        position in the body frame)); a ``ValueError`` says why not. Most rules read anything."""

    def reset(self, first_input: np.ndarray) -> None:
        """Nothing to reset: a baseline has no weights."""

    def begin(self, world) -> None:
        """The robot was placed at a start in ``world``: forget the last path."""
        self.world = world

    def learn(self, x: np.ndarray, c: int, y: float, delta_reward: float) -> bool:
        """A baseline does not learn: nothing changes; never accepted."""
        return False

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        raise NotImplementedError


class Oracle(Baseline):
    """Steers to the true bearing of the target: the upper bound.

    ``behaviors`` plugin ``oracle``.

    y = atan2(ty - y0, tx - x0) from the robot's pose (x0, y0) to the target (tx, ty), both
    read from the world it was placed in (``world.pose()``, ``world.target``).
    """

    NAME = "oracle"

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        world = self.world
        if world is None or getattr(world, "target", None) is None:
            raise RuntimeError("the oracle steers to the target: place it in a world that knows the target "
                               "(training.RobotWorld(..., target=...), or call begin(world))")
        x0, y0, _ = world.pose()
        tx, ty = world.target
        return math.atan2(ty - y0, tx - x0), 0


class FixedHeading(Baseline):
    """Keeps one world heading, ``heading_deg``, at every decision: a compass course.

    ``behaviors`` plugin ``fixed_heading``.
    """

    NAME = "fixed_heading"
    PARAMS = (Param("heading_deg", float, 0.0, "the world heading kept (deg; 0 = +x)", low=-360.0, high=360.0),)

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        return math.radians(self.params["heading_deg"]), 0


class RandomHeading(Baseline):
    """A new world heading drawn uniformly at every decision: a random walk, chance.

    ``behaviors`` plugin ``random_heading``; the heading is U(-180, 180) deg.
    """

    NAME = "random_heading"

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        return float(self.rng.uniform(-math.pi, math.pi)), 0


class Klinotaxis(Baseline):
    """Run and tumble on the change of its one reading along its own path.

    ``behaviors`` plugin ``klinotaxis``.
    With z_n its input at decision n and z_{n-1} the one at the decision before (since the
    robot was placed)::

        run     turn = 0                       if n = 0 or z_n >= z_{n-1} (1 - threshold)
        tumble  turn ~ U(-tumble_deg, +tumble_deg)     otherwise

    ``threshold`` is the relative fall that is ignored (0: any fall tumbles; a noisy
    detector wants more).
    """

    NAME = "klinotaxis"
    N_INPUTS = 1
    frame = "body"
    PARAMS = (
        Param("tumble_deg", float, 180.0, "a tumble turns by a uniform angle within +-this (deg)", low=0.0, high=180.0, low_open=True),
        Param("threshold", float, 0.0, "relative fall of the reading that still counts as no fall", low=0.0, high=1.0),
    )

    def __init__(self, n_inputs: int, rng: np.random.Generator, **params):
        super().__init__(n_inputs, rng, **params)
        self.last: float | None = None       #: the reading at the last decision since the robot was placed

    def begin(self, world) -> None:
        super().begin(world)
        self.last = None

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        z = float(x[0])
        fell = self.last is not None and z < self.last * (1.0 - self.params["threshold"])
        self.last = z
        if not fell:
            return 0.0, 0
        a = math.radians(self.params["tumble_deg"])
        return float(self.rng.uniform(-a, a)), 0


class Tropotaxis(Baseline):
    """Turns toward the stronger of two detectors set apart across the body.

    ``behaviors`` plugin ``tropotaxis``; ``inputs = [LEFT, RIGHT]``.

    With L, R the two inputs (a positive turn is to the left, counter-clockwise)::

        turn = clip(gain (L - R) / (L + R), -max_turn, +max_turn)      (0 if L + R = 0)

    The relative difference makes it indifferent to the field's units. Two detectors
    0.16 m apart in the paper's gaussian (sigma 1.5 m) at 2.5 m from the source differ by
    about 9 % sin(phi) (phi: the target's angle off the heading), so ``gain`` 20 turns
    by up to about 100 deg: saturated at 90 deg when the target is abeam.
    """

    NAME = "tropotaxis"
    N_INPUTS = 2
    frame = "body"
    PARAMS = (
        Param("gain", float, 20.0, "turn (rad) per unit relative difference (L - R) / (L + R)", low=0.0, high=1e6, low_open=True),
        Param("max_turn_deg", float, 90.0, "largest turn of one decision (deg)", low=0.0, high=180.0, low_open=True),
    )

    @classmethod
    def check_detectors(cls, inputs: tuple[str, ...], detectors: dict[str, tuple[str, tuple[float, ...]]]) -> None:
        """The rule compares one chemical at two points across the body: ``inputs = [LEFT,
        RIGHT]`` must be two detectors of the same chemical with LEFT further left (larger
        body-frame y) than RIGHT. Two chemicals (the paper's ``[I1, I2]``), one detector twice
        or two detectors side by side are refused: (L - R) / (L + R) would then say nothing
        about the side the source is on."""
        (left, (chem_l, pos_l)), (right, (chem_r, pos_r)) = ((name, detectors[name]) for name in inputs)
        fix = ("place two [[sensors]] of one chemical across the body, e.g. name = \"I1L\", chemical = \"I1\", "
               "position = [0.1, 0.08] and name = \"I1R\", position = [0.1, -0.08], and set inputs = [\"I1L\", \"I1R\"]")
        if chem_l != chem_r:
            raise ValueError(f"inputs: the tropotaxis behaviour compares two detectors of one chemical across the body, "
                             f"got {left} (of {chem_l}) and {right} (of {chem_r}); {fix}")
        if not pos_l[1] > pos_r[1]:
            where = "the same detector twice" if left == right else (
                f"{left} at y = {pos_l[1]:g} m, not to the left of {right} at y = {pos_r[1]:g} m")
            raise ValueError(f"inputs: the tropotaxis behaviour reads [LEFT, RIGHT] across the body, got {where}; {fix}")

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        left, right = float(x[0]), float(x[1])
        total = left + right
        if total == 0.0:
            return 0.0, 0
        cap = math.radians(self.params["max_turn_deg"])
        return float(np.clip(self.params["gain"] * (left - right) / total, -cap, cap)), 0


__all__ = ["Baseline", "FixedHeading", "Klinotaxis", "Oracle", "RandomHeading", "Tropotaxis"]
