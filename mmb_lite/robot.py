"""The robot description that every backend builds its hexapod from.

One set of numbers, read by the planar and the 3-D backend alike, so a scenario's
``[robot]`` table means the same robot on both. Legs are numbered
``L1 L2 L3 R1 R2 R3`` (front to rear); a leg's neutral direction is lateral, its
*protraction* angle rotates the foot forward about the hip's vertical axis.
"""

from __future__ import annotations

import numpy as np

from .params import Param, Table, table

LEGS = ("L1", "L2", "L3", "R1", "R2", "R3")
"""Leg names, in the order of every per-leg array in mmb-lite."""

SIDE = np.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0])
"""+1 for left legs (hip at +y in the body frame), -1 for right legs."""

PRESETS = {
    "hexapod": {
        "torso_size_m": (0.30, 0.15, 0.05),
        "torso_mass_kg": 1.5,
        "leg_mass_kg": 0.08,
        "leg_reach_m": 0.14,
        "stance_height_m": 0.09,
        "coxa_length_m": 0.03,
        "femur_length_m": 0.08,
        "tibia_length_m": 0.11,
        "foot_radius_m": 0.012,
        "friction": 0.9,
        "hip_torque_nm": 3.0,
    }
}

ROBOT_PARAMS = (
    Param("preset", str, "hexapod", "built-in geometry that the other keys override", choices=tuple(PRESETS)),
    Param("torso_size_m", float, None, "torso box length, width, height (m)", low=0.01, high=5.0, shape=3),
    Param("torso_mass_kg", float, None, "torso mass (kg)", low=0.0, high=1000.0, low_open=True),
    Param("leg_mass_kg", float, None, "mass of one leg (kg)", low=0.0, high=100.0, low_open=True),
    Param("leg_reach_m", float, None, "horizontal hip-to-foot distance in stance (m)", low=0.01, high=5.0),
    Param("stance_height_m", float, None, "hip height above the ground in stance (3-D) (m)", low=0.005, high=5.0),
    Param("coxa_length_m", float, None, "coxa segment length (3-D) (m)", low=0.0, high=5.0),
    Param("femur_length_m", float, None, "femur segment length (3-D) (m)", low=0.005, high=5.0),
    Param("tibia_length_m", float, None, "tibia segment length (3-D) (m)", low=0.005, high=5.0),
    Param("foot_radius_m", float, None, "foot sphere radius (m)", low=0.001, high=1.0),
    Param("friction", float, None, "foot-ground Coulomb friction coefficient", low=0.0, high=5.0, low_open=True),
    Param("hip_torque_nm", float, None, "torque limit of each hip servo (N m)", low=0.0, high=1e4, low_open=True),
)


@table(ROBOT_PARAMS)
class RobotSpec(Table):
    """Geometry and masses of the hexapod (SI units): the ``[robot]`` table, every key
    the preset's value unless the scenario overrides it."""

    @classmethod
    def from_table(cls, values: dict) -> "RobotSpec":
        merged = dict(PRESETS[values["preset"]])
        merged.update({k: v for k, v in values.items() if v is not None})
        return cls(**merged)

    @property
    def total_mass_kg(self) -> float:
        return self.torso_mass_kg + 6 * self.leg_mass_kg

    def hip_positions(self) -> np.ndarray:
        """Hip positions in the body frame, shape (6, 2): x forward, y left (m)."""
        length, width, _ = self.torso_size_m
        x = np.array([0.4, 0.0, -0.4, 0.4, 0.0, -0.4]) * length
        return np.column_stack([x, SIDE * width / 2])
