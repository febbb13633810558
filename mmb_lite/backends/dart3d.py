"""The 3-D backend: an articulated hexapod in dartpy (DART 6.20) (plugin ``dart``).

The robot is built programmatically from the scenario's :class:`~mmb_lite.robot.RobotSpec`
(URDF would lose joint-limit enforcement):

* a box torso on a free joint (``torso_size_m``, ``torso_mass_kg``);
* six legs, each a chain coxa (yaw about the vertical) -> femur (pitch) -> tibia
  (pitch) with a sphere foot; box-shaped segments whose masses split ``leg_mass_kg``
  25/35/40 and whose inertias are those of solid boxes (20 mm square sections);
* a static ground box; Coulomb friction ``robot.friction`` set explicitly on the feet
  and the ground; gravity 9.81 m/s^2.

Only feet, torso and ground carry collision shapes (no capsules, so every detector
works; the default ``dart`` detector handles spheres and boxes natively).

Actuation: every leg joint is a SERVO (DART: the command is a joint *velocity*,
reached within the force limits ``robot.hip_torque_nm``). Each communication step the
backend computes joint targets — coxa from the protraction, femur/tibia by two-link
inverse kinematics for a foot on the ground (stance) or raised by ``lift_m`` (swing) —
and commands ``velocity = (target - q) / horizon`` (at most ``servo_gain`` x error),
clipped to ``max_joint_speed``: targets are reached at the next communication point.
Commands are set for the whole skeleton in one call and kept over the physics steps
(``world.step(False)``). Joint position limits are enforced.

The pose is the torso's projection on the ground: x, y and the heading (yaw) read from
the free joint's positions (cheaper than a world transform query).
"""

from __future__ import annotations

import math

import numpy as np

from ..angles import wrap_angle
from ..errors import ScenarioError
from ..params import Param
from ..robot import SIDE, RobotSpec
from .base import LegCommands, check_finite

_SEGMENT_WIDTH = 0.02
_MASS_SPLIT = (0.25, 0.35, 0.40)       # coxa, femur, tibia


def _import_dartpy():
    try:
        import dartpy
    except ImportError:
        raise ScenarioError("--backend dart", "", 'dartpy is not installed; install with pip install "mmb-lite[dart]"') from None
    return dartpy


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_ik(robot: RobotSpec, lift: float = 0.0) -> tuple[float, float]:
    """Femur and tibia angles (rad) that put the foot at ``leg_reach_m`` from the hip,
    ``lift`` above the ground (femur positive = up; tibia relative to the femur)."""
    f, t = robot.femur_length_m, robot.tibia_length_m
    R = robot.leg_reach_m - robot.coxa_length_m
    Z = -(robot.stance_height_m - robot.foot_radius_m) + lift
    c = (R * R + Z * Z - f * f - t * t) / (2 * f * t)
    if not -1.0 <= c <= 1.0:
        raise ScenarioError("[robot]", "leg_reach_m", "the leg segments cannot reach the stance foot position")
    k = math.acos(c)
    femur = math.atan2(Z, R) + math.atan2(t * math.sin(k), f + t * math.cos(k))
    return femur, -k


def _yaw_from_rotvec(rx: float, ry: float, rz: float) -> float:
    """Heading (yaw) of the rotation with rotation vector r: atan2(R[1,0], R[0,0]) with
    R from Rodrigues' formula, in plain floats (this runs every communication step)."""
    th = math.sqrt(rx * rx + ry * ry + rz * rz)
    if th < 1e-12:
        return 0.0
    kx, ky, kz = rx / th, ry / th, rz / th
    s, c = math.sin(th), math.cos(th)
    v = 1.0 - c
    return math.atan2(kz * s + kx * ky * v, c + kx * kx * v)


class DartBackend:
    """Articulated 3-D hexapod with gravity and foot contacts. Slower: for full runs."""

    PARAMS = (
        Param("dt_s", float, 0.01, "physics step (s), fitted to the CPG step (10.4 ms at 1.5 Hz); see docs/studies.md, 3-D physics step",
              low=1e-4, high=0.01),
        Param("servo_gain", float, 40.0, "joint servo gain (1/s): velocity = gain x angle error", low=0.0, high=1e4),
        Param("max_joint_speed", float, 12.0, "largest commanded joint speed (rad/s)", low=0.1, high=1000.0),
        Param("lift_m", float, 0.03, "foot lift in swing (m)", low=0.0, high=1.0),
        Param("joint_damping", float, 0.02, "viscous damping of every leg joint (N m s/rad)", low=0.0, high=100.0),
        Param("collision_detector", str, "dart", "contact detector", choices=("dart", "bullet", "ode", "fcl")),
    )
    DIMENSIONS = 3
    CONTACTS = "measured"    # state()['stance']: the foot within 4 mm of touching the ground
    CONFORMANCE = {"speed_fraction": 0.8, "heading_error_deg": 12.0, "turn_rate_min_deg_s": 30.0, "max_tilt_deg": 25.0}

    def __init__(self, robot: RobotSpec, dt_s: float = 0.01, servo_gain: float = 40.0,
                 max_joint_speed: float = 12.0, lift_m: float = 0.03, joint_damping: float = 0.02,
                 collision_detector: str = "dart"):
        dart = _import_dartpy()
        self._dart = dart
        self.robot = robot
        self.dt = float(dt_s)
        self.servo_gain = float(servo_gain)
        self.max_speed = float(max_joint_speed)
        self.time = 0.0
        self.world = dart.simulation.World()
        self.world.setGravity([0.0, 0.0, -9.81])
        self.world.setTimeStep(self.dt)
        detectors = {"dart": "DARTCollisionDetector", "bullet": "BulletCollisionDetector",
                     "ode": "OdeCollisionDetector", "fcl": "FCLCollisionDetector"}
        self.world.getConstraintSolver().setCollisionDetector(getattr(dart.collision, detectors[collision_detector])())
        self._build_ground()
        self._build_robot(joint_damping)
        self._stand = leg_ik(robot, 0.0)
        self._lifted = leg_ik(robot, lift_m)
        self._heading = 0.0
        self._commands = np.zeros(self.skel.getNumDofs())
        self.reset((0.0, 0.0, 0.0))

    # -- construction -------------------------------------------------------------
    def _box(self, body, size, offset, collide: bool):
        dart = self._dart
        node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(size, dtype=float)))
        node.setRelativeTranslation(np.asarray(offset, dtype=float))
        node.createVisualAspect()
        if collide:
            node.createCollisionAspect()
            node.createDynamicsAspect().setFrictionCoeff(self.robot.friction)
        return node

    def _build_ground(self) -> None:
        dart = self._dart
        ground = dart.dynamics.Skeleton("ground")
        _, body = ground.createWeldJointAndBodyNodePair()
        self._box(body, (200.0, 200.0, 0.1), (0.0, 0.0, -0.05), collide=True)
        ground.setMobile(False)
        self.world.addSkeleton(ground)

    def _set_inertia(self, body, mass, size, com) -> None:
        dart = self._dart
        a, b, c = size
        moment = mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
        body.setInertia(dart.dynamics.Inertia(mass, np.asarray(com, dtype=float), moment))

    def _build_robot(self, damping: float) -> None:
        dart = self._dart
        robot = self.robot
        skel = dart.dynamics.Skeleton("hexapod")
        _, torso = skel.createFreeJointAndBodyNodePair()
        torso.setName("torso")
        self._box(torso, robot.torso_size_m, (0.0, 0.0, 0.0), collide=True)
        self._set_inertia(torso, robot.torso_mass_kg, robot.torso_size_m, (0.0, 0.0, 0.0))
        lengths = (robot.coxa_length_m, robot.femur_length_m, robot.tibia_length_m)
        limits = ((-1.05, 1.05), (-1.2, 1.6), (-2.6, 0.0))
        self.leg_joints = []
        for i, (hx, hy) in enumerate(robot.hip_positions()):
            parent = torso
            joints = []
            for seg in range(3):
                props = dart.dynamics.RevoluteJointProperties()
                props.mName = f"leg{i}_j{seg}"
                T = np.eye(4)
                if seg == 0:   # leg frame: +x outward, z up
                    T[:3, :3] = _rot_z(SIDE[i] * math.pi / 2.0)
                    T[:3, 3] = (hx, hy, 0.0)
                    props.mAxis = np.array([0.0, 0.0, 1.0])
                else:
                    T[:3, 3] = (max(lengths[seg - 1], 1e-4), 0.0, 0.0)
                    props.mAxis = np.array([0.0, -1.0, 0.0])   # positive = segment tip up
                props.mT_ParentBodyToJoint = dart.math.Isometry3(T)
                joint, body = skel.createRevoluteJointAndBodyNodePair(parent, props)
                length = max(lengths[seg], 1e-4)
                mass = robot.leg_mass_kg * _MASS_SPLIT[seg]
                size = (length, _SEGMENT_WIDTH, _SEGMENT_WIDTH)
                self._box(body, size, (length / 2.0, 0.0, 0.0), collide=False)
                self._set_inertia(body, mass, size, (length / 2.0, 0.0, 0.0))
                joint.setActuatorType(dart.dynamics.ActuatorType.SERVO)
                joint.setForceLowerLimit(0, -robot.hip_torque_nm)
                joint.setForceUpperLimit(0, robot.hip_torque_nm)
                joint.setPositionLowerLimit(0, limits[seg][0])
                joint.setPositionUpperLimit(0, limits[seg][1])
                joint.setLimitEnforcement(True)
                joint.setDampingCoefficient(0, damping)
                joints.append(joint)
                parent = body
            foot = parent.createShapeNode(dart.dynamics.SphereShape(robot.foot_radius_m))
            foot.setRelativeTranslation(np.array([robot.tibia_length_m, 0.0, 0.0]))
            foot.createVisualAspect()
            foot.createCollisionAspect()
            foot.createDynamicsAspect().setFrictionCoeff(robot.friction)
            self.leg_joints.append(joints)
        skel.setSelfCollisionCheck(False)
        self.skel = skel
        self.world.addSkeleton(skel)
        # dof indices: 0-5 free joint, then per leg coxa, femur, tibia
        self._coxa = np.array([6 + 3 * i for i in range(6)])
        self._femur = self._coxa + 1
        self._tibia = self._coxa + 2

    # -- protocol -------------------------------------------------------------------
    def set_dt(self, dt: float) -> None:
        """Use physics step ``dt`` (the co-simulation makes it commensurate with the CPG)."""
        self.dt = float(dt)
        self.world.setTimeStep(self.dt)

    def joint_targets(self, commands: LegCommands) -> np.ndarray:
        """Target angles of every leg dof (18,) ordered as the skeleton's dofs 6.."""
        q = np.empty(18)
        q[0::3] = -SIDE * commands.protraction
        stance = commands.stance
        q[1::3] = np.where(stance, self._stand[0], self._lifted[0])
        q[2::3] = np.where(stance, self._stand[1], self._lifted[1])
        return q

    def reset(self, pose) -> None:
        x, y, heading = (float(v) for v in pose)
        q = np.zeros(self.skel.getNumDofs())
        q[2] = heading
        q[3:6] = (x, y, self.robot.stance_height_m + 0.002)
        q[self._femur] = self._stand[0]
        q[self._tibia] = self._stand[1]
        self.skel.setPositions(q)
        self.skel.setVelocities(np.zeros_like(q))
        self.skel.resetCommands()
        self._commands[:] = 0.0
        self._heading = heading

    def apply(self, commands: LegCommands) -> None:
        q = self.skel.getPositions()
        err = self.joint_targets(commands) - q[6:]
        gain = self.servo_gain if commands.horizon_s <= 0 else min(self.servo_gain, 1.0 / commands.horizon_s)
        v = np.clip(gain * err, -self.max_speed, self.max_speed)
        self._commands[6:] = v
        self.skel.setCommands(self._commands)

    def step(self, n: int = 1) -> None:
        step = self.world.step
        for _ in range(n):
            step(False)
        self.time += n * self.dt
        q = self.skel.getPositions()
        if not np.isfinite(q[:6]).all():
            check_finite(q[:6], "torso pose", self.time)
        self._track_heading(q)

    def _track_heading(self, q: np.ndarray) -> float:
        """Update the unwrapped heading from the free joint's rotation vector (called
        every step batch, so the heading is never more than a few degrees from the last)."""
        yaw = _yaw_from_rotvec(q[0], q[1], q[2])
        self._heading += wrap_angle(yaw - self._heading)
        return self._heading

    def _rotation(self, q: np.ndarray) -> np.ndarray:
        return self._dart.math.expMapRot(q[:3])

    def pose(self) -> tuple[float, float, float]:
        q = self.skel.getPositions()
        return float(q[3]), float(q[4]), self._track_heading(q)

    def body_point(self, x: float, y: float) -> tuple[float, float]:
        """Ground projection of the torso-frame point (x forward, y left, at the torso's
        mid-height), carried by the torso's full 3-D pose (a pitched torso brings a point
        ahead of it nearer): where a detector placed there reads (:mod:`mmb_lite.world.sensors`)."""
        q = self.skel.getPositions()
        p = self._rotation(q) @ np.array([x, y, 0.0]) + q[3:6]
        return float(p[0]), float(p[1])

    def state(self) -> dict:
        q = self.skel.getPositions()
        R = self._rotation(q)
        roll = math.atan2(R[2, 1], R[2, 2])
        pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
        feet, knees, hips = [], [], []
        for joints in self.leg_joints:
            tibia = joints[2].getChildBodyNode()
            M = tibia.getWorldTransform().matrix()
            feet.append(M[:3, :3] @ np.array([self.robot.tibia_length_m, 0.0, 0.0]) + M[:3, 3])
            knees.append(M[:3, 3].copy())
            hips.append(joints[0].getChildBodyNode().getWorldTransform().translation())
        contacts = np.array(feet)[:, 2] < self.robot.foot_radius_m + 0.004
        return {
            "pose": self.pose(),
            "height": float(q[5]),
            "roll": roll,
            "pitch": pitch,
            "protraction": -SIDE * q[self._coxa],
            "joints": q[6:].copy(),
            "feet": np.array(feet),
            "knees": np.array(knees),
            "hips": np.array(hips),
            "torso_rotation": R,
            "stance": contacts,
        }
