"""The planar backend: a top-down pymunk model of the hexapod (plugin ``planar``).

Seen from above there is no gravity and no ground contact, so stance is emulated:

* the torso is a rigid box; each leg is a rigid bar from its hip to its foot, hinged to
  the torso by a pivot and driven by a :class:`pymunk.SimpleMotor` used as a servo
  (rate = angle error / command horizon, at most ``servo_gain`` x error: the commanded
  angle is reached at the next communication point; torque-limited by
  ``robot.hip_torque_nm``);
* a foot in stance is pinned to the ground (the space's static body) by a pivot whose
  force is limited to the Coulomb friction it could carry (``friction x weight / 3``):
  when the legs fight, feet slip instead of the model exploding;
* feet in swing are free. Stance pivots are added and removed only between steps.

The six stance pivots are made once and re-used: touchdown re-initialises a pivot at the
foot (``cpPivotJointInit``: new anchor, no accumulated impulse, exactly a new joint) and
adds it to the space, lift-off removes it. Both go straight to Chipmunk, so the pivots
do not appear in ``space.constraints``; the space still frees them correctly.

Motor sign: pymunk's ``SimpleMotor`` drives ``b.angular_velocity - a.angular_velocity``
to ``-rate``, so the servo sets ``rate = -(desired relative angular velocity)``.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from pymunk._chipmunk import ffi as _ffi
from pymunk._chipmunk import lib as _cp  # direct calls on the per-step path (pymunk 7)


from ..params import Param
from ..robot import SIDE, RobotSpec
from .base import LegCommands, check_finite

G = 9.81


class PlanarBackend:
    """Top-down pymunk hexapod. Fast: for teaching, tests and sweeps."""

    PARAMS = (
        Param("dt_s", float, 0.01, "nominal physics step (s); the co-simulation fits it to the CPG step", low=1e-4, high=0.05),
        Param("servo_gain", float, 50.0, "hip servo gain (1/s): rate = gain x angle error", low=0.0, high=1e4),
        Param("damping", float, 0.3, "velocity kept per second by every body (pymunk damping)", low=0.0, high=1.0),
        Param("iterations", int, 10, "pymunk solver iterations", low=1, high=1000),
    )
    CONFORMANCE = {"speed_fraction": 0.9, "heading_error_deg": 8.0, "turn_rate_min_deg_s": 30.0}

    def __init__(self, robot: RobotSpec, dt_s: float = 0.01, servo_gain: float = 50.0,
                 damping: float = 0.3, iterations: int = 10):
        self.robot = robot
        self.dt = float(dt_s)
        self.servo_gain = float(servo_gain)
        self.space = pymunk.Space()
        self.space.damping = damping
        self.space.iterations = iterations
        self.time = 0.0
        length, width, _ = robot.torso_size_m
        self.torso = pymunk.Body(robot.torso_mass_kg, pymunk.moment_for_box(robot.torso_mass_kg, (length, width)))
        self.space.add(self.torso)
        self.hips = robot.hip_positions()
        r = robot.leg_reach_m
        self.reach = r
        m = robot.leg_mass_kg
        self.legs, self.motors = [], []
        for i in range(6):
            leg = pymunk.Body(m, m * r * r / 12.0)
            leg.center_of_gravity = (r / 2.0, 0.0)
            hinge = pymunk.PivotJoint(self.torso, leg, tuple(self.hips[i]), (0.0, 0.0))
            hinge.collide_bodies = False
            motor = pymunk.SimpleMotor(self.torso, leg, 0.0)
            motor.max_force = robot.hip_torque_nm
            self.space.add(leg, hinge, motor)
            self.legs.append(leg)
            self.motors.append(motor)
        self.pin_force = robot.friction * robot.total_mass_kg * G / 3.0
        # the stance pivots, kept alive here; in the space only while their foot is in stance
        self.pins = [pymunk.PivotJoint(self.space.static_body, leg, (0.0, 0.0), (r, 0.0)) for leg in self.legs]
        self._pin_ptrs = [p._constraint for p in self.pins]
        self._pin_joints = [_ffi.cast("cpPivotJoint *", p) for p in self._pin_ptrs]
        self._static_ptr = self.space.static_body._body
        self._foot_local = (r, 0.0)
        self._torso_ptr = self.torso._body
        self._leg_ptrs = [leg._body for leg in self.legs]
        self._motor_ptrs = [m._constraint for m in self.motors]
        self._pinned = [False] * 6
        self._space_ptr = self.space._space
        self._neutral_list = (SIDE * math.pi / 2.0).tolist()
        self._side_list = SIDE.tolist()
        self._neutral = SIDE * math.pi / 2.0
        self.reset((0.0, 0.0, 0.0))

    # -- protocol -------------------------------------------------------------------
    def set_dt(self, dt: float) -> None:
        """Use physics step ``dt`` (the co-simulation makes it commensurate with the CPG)."""
        self.dt = float(dt)

    def reset(self, pose) -> None:
        x, y, heading = (float(v) for v in pose)
        self._pose = None
        for i in range(6):
            self._unpin(i)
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
            self.motors[i].rate = 0.0
        self.space.reindex_static()
        for i in range(6):
            self._pin(i)

    def apply(self, commands: LegCommands) -> None:
        # plain floats over six legs: cheaper than numpy on arrays this small
        get_angle, set_rate = _cp.cpBodyGetAngle, _cp.cpSimpleMotorSetRate
        torso_angle = self.pose()[2]
        gain = self.servo_gain if commands.horizon_s <= 0 else min(self.servo_gain, 1.0 / commands.horizon_s)
        prot = commands.protraction.tolist()
        # servo: reach the commanded angle by the command's horizon (dead-beat), but no
        # faster than the gain allows; pymunk's rate sign is reversed
        for leg, motor, neutral, side, p in zip(self._leg_ptrs, self._motor_ptrs, self._neutral_list,
                                                self._side_list, prot):
            set_rate(motor, (get_angle(leg) - torso_angle - (neutral - side * p)) * gain)
        stance = commands.stance.tolist()
        if stance != self._pinned:           # touchdown or lift-off somewhere
            for i in range(6):
                if stance[i] != self._pinned[i]:
                    if stance[i]:
                        self._pin(i)
                    else:
                        self._unpin(i)

    def step(self, n: int = 1) -> None:
        # cpSpaceStep directly: no callbacks are registered, so pymunk's wrapper (which
        # runs post-step callbacks) has nothing to do
        step, space, dt = _cp.cpSpaceStep, self._space_ptr, self.dt
        for _ in range(n):
            step(space, dt)
        self.time += n * dt
        p = _cp.cpBodyGetPosition(self._torso_ptr)
        # the pose is read once per step: checked here, handed out by pose() until the next
        self._pose = x, y, a = p.x, p.y, _cp.cpBodyGetAngle(self._torso_ptr)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(a)):
            check_finite((x, y, a), "torso pose", self.time)

    def pose(self) -> tuple[float, float, float]:
        """Torso (x, y, heading) after the last step or reset (move bodies only by those)."""
        pose = self._pose
        if pose is None:
            p = _cp.cpBodyGetPosition(self._torso_ptr)
            pose = self._pose = p.x, p.y, _cp.cpBodyGetAngle(self._torso_ptr)
        return pose

    def state(self) -> dict:
        rel = np.array([leg.angle - self.torso.angle for leg in self.legs])
        return {
            "pose": self.pose(),
            "protraction": -SIDE * (rel - self._neutral),
            "stance": np.array(self._pinned),
            "feet": np.array([tuple(leg.local_to_world((self.reach, 0.0))) for leg in self.legs]),
        }

    # -- stance emulation -------------------------------------------------------------
    def _pin(self, i: int) -> None:
        leg = self._leg_ptrs[i]
        foot = _cp.cpBodyLocalToWorld(leg, self._foot_local)
        _cp.cpPivotJointInit(self._pin_joints[i], self._static_ptr, leg, foot, self._foot_local)
        _cp.cpConstraintSetMaxForce(self._pin_ptrs[i], self.pin_force)
        _cp.cpSpaceAddConstraint(self._space_ptr, self._pin_ptrs[i])
        self._pinned[i] = True

    def _unpin(self, i: int) -> None:
        if self._pinned[i]:
            _cp.cpSpaceRemoveConstraint(self._space_ptr, self._pin_ptrs[i])
        self._pinned[i] = False
