"""The planar backend: a top-down pymunk model of the hexapod (plugin ``planar``).

Seen from above there is no gravity and no ground contact, so stance is emulated, with
pymunk's public API only:

* the torso is a rigid box; each leg is a rigid bar from its hip to its foot, hinged to
  the torso by a pivot and driven by a :class:`pymunk.SimpleMotor` used as a servo
  (rate = angle error / command horizon, at most ``servo_gain`` x error: the commanded
  angle is reached at the next communication point; torque-limited by
  ``robot.hip_torque_nm``);
* a foot in stance is pinned to the ground (the space's static body) where it touched
  down, by a pivot whose force is limited to the Coulomb friction it could carry
  (``friction x weight / 3``): when the legs fight, feet slip instead of the model
  exploding. Touchdown adds a new pivot to the space, lift-off removes it (between
  steps), so a foot in swing is free and ``space.constraints`` is what acts.

Why a new pivot per touchdown rather than one per foot kept in the space with
``max_force`` 0 in swing: Chipmunk warm-starts every constraint with its last impulse, so
a kept pivot would push its foot once more in the first step of each swing (no public
call clears that impulse; a new joint starts from none). Making the pivot costs about as
much as re-using one (docs/performance.md).

Motor sign: pymunk's ``SimpleMotor`` drives ``b.angular_velocity - a.angular_velocity``
to ``-rate``, so the servo sets ``rate = -(desired relative angular velocity)``.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from ..params import Param, with_defaults
from ..robot import SIDE, RobotSpec
from .base import LegCommands, check_finite

G = 9.81
_SET_RATE = pymunk.SimpleMotor.rate.fset    # type: ignore[attr-defined]  # a property; pymunk's hints call it a method


class PlanarBackend:
    """Top-down pymunk hexapod. Fast: for teaching, tests and sweeps."""

    PARAMS = (
        Param("dt_s", float, 0.01, "nominal physics step (s); the co-simulation fits it to the CPG step", low=1e-4, high=0.05),
        Param("servo_gain", float, 50.0, "hip servo gain (1/s): rate = gain x angle error", low=0.0, high=1e4),
        Param("damping", float, 0.3, "velocity kept per second by every body (pymunk damping)", low=0.0, high=1.0),
        Param("iterations", int, 10, "pymunk solver iterations", low=1, high=1000),
    )
    DIMENSIONS = 2
    CONTACTS = "commanded"   # a foot in commanded stance is pinned: no ground to touch
    CONFORMANCE = {"speed_fraction": 0.9, "heading_error_deg": 8.0, "turn_rate_min_deg_s": 30.0}

    def __init__(self, robot: RobotSpec, **params):
        p = with_defaults(self.PARAMS, params, "PlanarBackend")
        self.robot = robot
        self.dt = float(p["dt_s"])
        self.servo_gain = float(p["servo_gain"])
        self.space = pymunk.Space()
        self.space.damping = p["damping"]
        self.space.iterations = p["iterations"]
        self.time = 0.0
        length, width, _ = robot.torso_size_m
        self.torso = pymunk.Body(robot.torso_mass_kg, pymunk.moment_for_box(robot.torso_mass_kg, (length, width)))
        self.space.add(self.torso)
        self.hips = robot.hip_positions()
        r = robot.leg_reach_m
        self.reach = r
        self.foot = (r, 0.0)                    # the foot in its leg's frame
        m = robot.leg_mass_kg
        self.legs = []
        for i in range(6):
            leg = pymunk.Body(m, m * r * r / 12.0)
            leg.center_of_gravity = (r / 2.0, 0.0)
            self.space.add(leg)
            self.legs.append(leg)
        self.hinges: list[pymunk.PivotJoint] = []
        self.motors: list[pymunk.SimpleMotor] = []
        self.pin_force = robot.friction * robot.total_mass_kg * G / 3.0
        self.pins: list[pymunk.PivotJoint | None] = [None] * 6    # the stance pivots
        self.stance = [False] * 6
        self._neutral = SIDE * math.pi / 2.0
        self.reset((0.0, 0.0, 0.0))

    _pose: tuple[float, float, float] | None       # the torso pose, read once per step (None: not yet)

    # -- protocol -------------------------------------------------------------------
    def set_dt(self, dt: float) -> None:
        """Use physics step ``dt`` (the co-simulation makes it commensurate with the CPG)."""
        self.dt = float(dt)

    def reset(self, pose) -> None:
        x, y, heading = (float(v) for v in pose)
        self._pose = None
        self.torso.position = (x, y)
        self.torso.angle = heading
        self.torso.velocity = (0.0, 0.0)
        self.torso.angular_velocity = 0.0
        c, s = math.cos(heading), math.sin(heading)
        for i, leg in enumerate(self.legs):
            hx, hy = self.hips[i]
            # angle first: pymunk rotates a body about its centre of gravity
            leg.angle = heading + self._neutral[i]
            leg.position = (x + c * hx - s * hy, y + s * hx + c * hy)
            leg.velocity = (0.0, 0.0)
            leg.angular_velocity = 0.0
        for i in range(6):
            self._lift_off(i)
        self._new_hip_joints()
        self.space.reindex_static()
        for i in range(6):
            self._touch_down(i)

    def apply(self, commands: LegCommands) -> None:
        # plain floats over six legs: cheaper than numpy on arrays this small
        torso_angle = self.pose()[2]
        gain = self.servo_gain if commands.horizon_s <= 0 else min(self.servo_gain, 1.0 / commands.horizon_s)
        # servo: reach the commanded angle by the command's horizon (dead-beat), but no
        # faster than the gain allows; pymunk's rate sign is reversed. The rate is set
        # through the property's setter itself: ``motor.rate = v`` would first pass
        # pymunk's typing-helper __setattr__, which costs as much as the setter.
        set_rate = _SET_RATE
        for (leg, motor, neutral, side), p in zip(self._servo_legs, commands.protraction.tolist()):
            set_rate(motor, (leg.angle - torso_angle - (neutral - side * p)) * gain)
        stance = commands.stance.tolist()
        if stance != self.stance:            # touchdown or lift-off somewhere
            for i in range(6):
                if stance[i] != self.stance[i]:
                    if stance[i]:
                        self._touch_down(i)
                    else:
                        self._lift_off(i)

    def step(self, n: int = 1) -> None:
        step, dt = self.space.step, self.dt
        for _ in range(n):
            step(dt)
        self.time += n * dt
        # the pose is read once per step: checked here, handed out by pose() until the next
        self._pose = None
        x, y, a = self.pose()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(a)):
            check_finite((x, y, a), "torso pose", self.time)

    def pose(self) -> tuple[float, float, float]:
        """Torso (x, y, heading) after the last step or reset (move bodies only by those)."""
        pose = self._pose
        if pose is None:
            x, y = self.torso.position
            pose = self._pose = x, y, self.torso.angle
        return pose

    def body_point(self, x: float, y: float) -> tuple[float, float]:
        """World (x, y) of the torso-frame point (x forward, y left, m): where a detector
        placed there reads (:mod:`mmb_lite.world.sensors`)."""
        p = self.torso.local_to_world((x, y))
        return p.x, p.y

    def state(self) -> dict:
        rel = np.array([leg.angle - self.torso.angle for leg in self.legs])
        return {
            "pose": self.pose(),
            "protraction": -SIDE * (rel - self._neutral),
            "stance": np.array(self.stance),
            "feet": np.array([tuple(leg.local_to_world(self.foot)) for leg in self.legs]),
        }

    def _new_hip_joints(self) -> None:
        """Fresh hip hinges and servos, so that a reset is complete.

        Chipmunk warm-starts each joint from the impulse it accumulated in the previous
        step; joints kept across a reset would carry that impulse from before the reset
        into the first steps after it, so a learning cycle's physics would depend on how
        the previous one ended (and a resumed run would differ from the uninterrupted one).
        New joints start from zero, and they sit in the space in the same order after
        every reset.
        """
        if self.hinges:
            self.space.remove(*self.hinges, *self.motors)
        self.hinges, self.motors = [], []
        for i, leg in enumerate(self.legs):
            hinge = pymunk.PivotJoint(self.torso, leg, tuple(self.hips[i]), (0.0, 0.0))
            hinge.collide_bodies = False
            motor = pymunk.SimpleMotor(self.torso, leg, 0.0)
            motor.max_force = self.robot.hip_torque_nm
            self.space.add(hinge, motor)
            self.hinges.append(hinge)
            self.motors.append(motor)
        self._servo_legs = list(zip(self.legs, self.motors, self._neutral.tolist(), SIDE.tolist()))

    # -- stance emulation -------------------------------------------------------------
    def _touch_down(self, i: int) -> None:
        """Pin foot ``i`` to the ground where it is now."""
        leg = self.legs[i]
        pin = pymunk.PivotJoint(self.space.static_body, leg, leg.local_to_world(self.foot), self.foot)
        pin.max_force = self.pin_force
        self.space.add(pin)
        self.pins[i] = pin
        self.stance[i] = True

    def _lift_off(self, i: int) -> None:
        """Free foot ``i``."""
        pin = self.pins[i]
        if pin is not None:
            self.space.remove(pin)
            self.pins[i] = None
        self.stance[i] = False
