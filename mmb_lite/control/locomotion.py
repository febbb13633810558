"""Locomotion mapping: CPG rhythm + steering -> backend-neutral leg commands.

Every backend receives the same :class:`~mmb_lite.backends.base.LegCommands`: per leg
(L1 L2 L3 R1 R2 R3) a coxa *protraction* angle, stance or swing, and the horizon by which
the angles should be reached (the next communication point: the commands are the CPG's
values there).

Protraction follows each leg's CPG phase p in [0, 1) (0 at swing onset) as a triangle::

    swing  (p <  b):  q(p) = -1 + 2 p / b              foot swings forward
    stance (p >= b):  q(p) =  1 - 2 (p - b) / (1 - b)   foot sweeps back at constant rate

    protraction_i = A * g_side(i) * q(p_i)

with A the stride amplitude and b the CPG's swing fraction; stance is the CPG's own
lift signal (``cpg.swing()`` false). Constant retraction speed keeps all stance feet
moving together, so the body moves ``2 r sin A`` per stance without the feet fighting.

*Steering* ``u`` in [-1, 1] (positive = turn left, counter-clockwise) sets the side gains::

    g_left = clip(1 - 2u, -1, 1),   g_right = clip(1 + 2u, -1, 1)

``u = 0`` walks straight, ``|u| <= 0.25`` shortens the inner side's stride, ``u = +-1``
reverses the inner side: the robot turns in place. Gains move toward their targets at a
bounded rate (``slew_per_cycle``) so a reversal does not make the feet jump.

The Motor Map's yaw is a heading *set-point* in the world frame that the robot actually
reaches (:class:`HeadingSetpoint`): turn in place until the measured heading is within a
tolerance (or a timeout passes), then take one leg cycle of stride with a proportional
heading correction. The turn takes real simulated time. (With ``turn_timeout_s = 0`` a
decision is one stride that steers toward the set-point, the paper's words; what that
changes is measured by studies/readings.toml, part ``decision_one_stride``.)
"""

from __future__ import annotations

import math
import numpy as np

from ..angles import wrap_angle
from ..backends.base import LegCommands
from ..robot import SIDE

_LEFT = SIDE > 0
_TRIANGLE = np.array([-1.0, 1.0, -1.0])      # q at phase 0, b, 1
_MEMO_SIZE = 32768                           # rhythm arrays remembered (see LocomotionMapping)


def side_gains(u: float) -> tuple[float, float]:
    """Left and right stride gains for steering ``u`` (positive = turn left)."""
    return min(1.0, max(-1.0, 1.0 - 2.0 * u)), min(1.0, max(-1.0, 1.0 + 2.0 * u))


def triangle(phase: np.ndarray, swing_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """The protraction waveform q(p) in [-1, 1] and dq/dp; arrays like ``phase``.

    q is the piece-wise linear interpolation of (0, -1), (b, 1), (1, -1): the same table
    :class:`LocomotionMapping` interpolates on every tick.
    """
    b = swing_fraction
    q = np.interp(phase, np.array([0.0, b, 1.0]), _TRIANGLE)
    dq = np.where(phase < b, 2.0 / b, -2.0 / (1.0 - b))
    return q, dq


class LocomotionMapping:
    """Turn CPG phases and a steering command into :class:`LegCommands`.

    Parameters
    ----------
    amplitude_rad : coxa protraction amplitude A (rad)
    swing_fraction : the CPG's fraction of the cycle in swing (b)
    cycle_s : leg cycle time (s)
    slew_per_cycle : largest change of a side gain per leg cycle (12 = a full reversal,
        -1 to +1, in a sixth of a cycle: less overshoot when a turn ends)

    A CPG may hand out read-only phase and swing arrays, and the same ones again (the
    orbit replay does: one pair per recorded step). The mapping remembers what it derived
    from such a pair (the triangle values and the stance pattern) and re-uses it while
    the pair stays read-only: the same numbers, and worth more than 5 % of a closed-loop
    tick (docs/performance.md). Writeable arrays are always mapped afresh.
    """

    def __init__(self, amplitude_rad: float, swing_fraction: float, cycle_s: float,
                 slew_per_cycle: float = 12.0):
        self.amplitude = float(amplitude_rad)
        self.swing_fraction = float(swing_fraction)
        self.cycle_s = float(cycle_s)
        self.slew = slew_per_cycle / cycle_s
        self._knots = np.array([0.0, self.swing_fraction, 1.0])
        self._memo: dict[int, tuple] = {}      # id of a read-only phase array -> (phase, swing, q, stance)
        self.reset()

    def reset(self) -> None:
        self._gain_left = self._gain_right = 1.0
        self._target_left = self._target_right = 1.0
        self._amp_gains = self.amplitude * self.gains
        self._steer = 0.0
        self._settled = True

    @property
    def gains(self) -> np.ndarray:
        """Each leg's stride gain (its side's), shape (6,)."""
        return np.where(_LEFT, self._gain_left, self._gain_right)

    def geometric_speed(self, leg_reach_m: float) -> float:
        """Forward speed (m/s) the stride geometry allows when walking straight:
        the chord 2 r sin(A) swept in each stance of duration (1 - b) T."""
        chord = 2.0 * leg_reach_m * math.sin(self.amplitude)
        return chord / ((1.0 - self.swing_fraction) * self.cycle_s)

    def __call__(self, phase: np.ndarray, swing: np.ndarray, steer: float, dt: float) -> LegCommands:
        if steer != self._steer:
            self._target_left, self._target_right = side_gains(steer)
            self._steer = steer
            self._settled = False
        if not self._settled:
            # plain floats: two gains, stepped toward their targets at the slew rate
            limit = self.slew * dt
            to_left, to_right = self._target_left - self._gain_left, self._target_right - self._gain_right
            self._gain_left += min(max(to_left, -limit), limit)
            self._gain_right += min(max(to_right, -limit), limit)
            self._amp_gains = np.where(_LEFT, self.amplitude * self._gain_left, self.amplitude * self._gain_right)
            self._settled = max(abs(to_left), abs(to_right)) <= limit
        memo = self._memo.get(id(phase))
        if memo is not None and memo[0] is phase and memo[1] is swing and not phase.flags.writeable:
            q, stance = memo[2], memo[3]
        else:
            q = np.interp(phase, self._knots, _TRIANGLE)    # the triangle q(p), one call
            stance = ~swing
            if not (phase.flags.writeable or swing.flags.writeable):
                # read-only arrays may come back: keep what they map to (holding them
                # keeps their ids unique)
                if len(self._memo) >= _MEMO_SIZE:
                    self._memo.clear()
                stance.flags.writeable = False
                self._memo[id(phase)] = (phase, swing, q, stance)
        return LegCommands(self._amp_gains * q, stance, dt)


class HeadingSetpoint:
    """Reach a world-frame heading: turn in place, then one leg cycle of stride.

    ``start(heading)`` begins a decision; each control tick ``steer(measured_heading, dt)``
    returns the steering command ``u``; ``done`` becomes true after the stride.

    Turn: ``u = sign(e)`` while ``|e| > tolerance`` and the turn is younger than
    ``timeout_s`` (e = set-point - measured heading, wrapped). Stride: one cycle with
    ``u = clip(gain * e, -m/2, m/2)`` (m = ``max_asymmetry``: the inner stride is at least
    ``1 - m`` of the outer).
    """

    def __init__(self, tolerance_rad: float, timeout_s: float, gain: float,
                 max_asymmetry: float, cycle_s: float):
        self.tolerance = tolerance_rad
        self.timeout = timeout_s
        self.gain = gain
        self.limit = max_asymmetry / 2.0
        self.cycle_s = cycle_s
        self.target = 0.0
        self.mode = "idle"
        self.clock = 0.0
        self.turn_time = 0.0

    @property
    def done(self) -> bool:
        return self.mode == "idle"

    def start(self, heading: float) -> None:
        self.target = wrap_angle(heading)
        self.mode = "turn"
        self.clock = 0.0

    def steer(self, measured: float, dt: float) -> float:
        e = wrap_angle(self.target - measured)
        if self.mode == "turn":
            if abs(e) <= self.tolerance or self.clock >= self.timeout:
                self.mode = "stride"
                self.turn_time = self.clock
                self.clock = 0.0
            else:
                self.clock += dt
                return 1.0 if e > 0 else -1.0
        if self.mode == "stride":
            self.clock += dt
            if self.clock >= self.cycle_s - 1e-9:
                self.mode = "idle"
            return max(-self.limit, min(self.limit, self.gain * e))
        return 0.0
