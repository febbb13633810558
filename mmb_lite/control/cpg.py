"""What every CPG plugin provides to the co-simulation and the locomotion mapping.

A CPG is a continuous-time dynamical system with its own integration step. The
co-simulation calls :meth:`CPG.advance` at its communication points; the locomotion
mapping reads each leg's phase and stance/swing state.

A CPG that is also a :class:`FixedStepCPG` (an autonomous system integrated with a fixed
step, e.g. both built-in ones) can be wrapped by
:class:`~mmb_lite.control.replay.OrbitReplay`; the scenario's ``[cpg] replay`` does it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


class CPG(Protocol):
    """The interface of a ``mmb_lite.cpg`` plugin.

    Constructed as ``Plugin(gait=..., cycle_s=..., **params)``.
    """

    cycle_s: float      #: leg cycle time (s)
    dt: float           #: its own integration step (s)
    gait: str           #: current phase template
    swing_fraction: float  #: fraction of the cycle a leg spends in swing

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Start from a random state drawn from ``rng`` (a fixed one if None)."""

    def advance(self, duration: float) -> None:
        """Integrate for ``duration`` seconds with its own step."""

    def set_gait(self, gait: str) -> None:
        """Switch the phase template at run time; the network re-locks by itself."""

    def phase(self) -> np.ndarray:
        """Each leg's phase in [0, 1), 0 at swing onset; shape (6,); may be read-only."""

    def swing(self) -> np.ndarray:
        """True for legs in swing (lifted); shape (6,); may be read-only."""


@runtime_checkable
class FixedStepCPG(Protocol):
    """A CPG without inputs, integrated in equal steps of about ``dt``.

    ``advance(duration)`` must equal ``n`` applications of ``step`` with
    ``n, h = integrate.fixed_steps(duration, dt)``.
    """

    x: np.ndarray       #: the state; replaced, never changed in place
    time: float         #: simulated time (s)

    def step(self, x: np.ndarray, h: float) -> np.ndarray:
        """The state ``h`` seconds after ``x``: a pure function."""

    def readout(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(phase(), swing())`` at state ``x``: a pure function."""
