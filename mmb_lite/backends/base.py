"""What a physics backend must implement, and what it declares about itself.

Backends only do physics: they build the hexapod from a
:class:`~mmb_lite.robot.RobotSpec`, take backend-neutral
:class:`LegCommands` (made by the shared locomotion mapping), step, and report the planar pose.
Nothing about learning, CPG or sensing lives in a backend.

A third-party backend is a class with these members, registered under the entry-point
group ``mmb_lite.backends``; it then runs with ``--backend NAME`` and should pass
``mmb_lite.testing.conformance`` (see ``docs/plugins.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from ..params import Param
from ..robot import RobotSpec


@dataclass(slots=True)
class LegCommands:
    """What a backend is asked to do with the six legs (L1 L2 L3 R1 R2 R3); arrays (6,).

    The same meaning and units on every backend: a coxa *protraction* angle (rad,
    positive = foot forward of the lateral neutral direction), whether the foot is in
    *stance* (on the ground, carrying the body) or swing, and the horizon by which the
    angles should be reached (the next communication point).
    """

    protraction: np.ndarray        #: coxa angle (rad), positive = foot forward
    stance: np.ndarray             #: True = foot on the ground
    horizon_s: float = 0.0         #: when the angles should be reached (s from now; 0 = asap)


class Backend(Protocol):
    """The backend protocol.

    Constructed as ``Backend(robot: RobotSpec, **params)`` with ``params`` validated
    against ``PARAMS`` (the scenario's ``[backend.NAME]`` table).
    """

    PARAMS: ClassVar[tuple[Param, ...]]
    CONFORMANCE: ClassVar[dict[str, float]]
    """Thresholds this backend promises in the conformance suite, e.g.
    ``{"speed_fraction": 0.9, "heading_error_deg": 8.0, "max_tilt_deg": 0.0}``."""

    DIMENSIONS: ClassVar[int]
    """2 for a planar (top-down) model, 3 for a 3-D one; what plots draw. Its
    :meth:`state` has ``pose``, ``stance`` and ``feet``; a 3-D one also ``hips``,
    ``knees``, ``height`` and ``torso_rotation``."""

    CONTACTS: ClassVar[str]
    """What :meth:`state`'s ``stance`` is: ``"measured"`` (each foot's contact with the
    ground, found by the physics) or ``"commanded"`` (the commanded stance, carried out
    as given); what footfall plots say they show."""

    dt: float   #: physics step (s)

    def set_dt(self, dt: float) -> None:
        """Optional: change the physics step. The co-simulation calls it once, with a step
        within a third of the nominal one, so a communication step is an integer number
        of physics steps."""

    def reset(self, pose: tuple[float, float, float]) -> None:
        """Place the robot at rest at (x, y, heading in rad), legs neutral, feet down."""

    def apply(self, commands: LegCommands) -> None:
        """Set the legs' targets until the next call (held over the physics steps)."""

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of ``dt``."""

    def pose(self) -> tuple[float, float, float]:
        """Torso x, y (m) and heading (rad, unwrapped), projected on the ground plane."""

    def body_point(self, x: float, y: float) -> tuple[float, float]:
        """Optional: the world (x, y) of the torso-frame point (x forward, y left, m),
        projected on the ground — where a detector placed there reads. Without it,
        mmb-lite moves the point rigidly with :meth:`pose`."""

    def state(self) -> dict[str, Any]:
        """Richer state for plots (at least ``pose``; 3-D adds roll, pitch, joints...)."""


def check_finite(values: np.ndarray | tuple, what: str, sim_time: float) -> None:
    """Raise :class:`~mmb_lite.errors.SimulationError` if any value is not finite."""
    from ..errors import SimulationError

    if not np.all(np.isfinite(values)):
        raise SimulationError(f"non-finite {what}", sim_time)


__all__ = ["Backend", "LegCommands", "RobotSpec", "check_finite"]
