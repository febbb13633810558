"""What every CPG plugin provides to the co-simulation and the locomotion mapping.

A CPG is a continuous-time dynamical system with its own integration step. The
co-simulation calls :meth:`CPG.advance` at its communication points; the locomotion
mapping reads each leg's phase and stance/swing state.
"""

from __future__ import annotations

from typing import Protocol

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
        """Each leg's phase in [0, 1), 0 at swing onset; shape (6,).

        May be a read-only array. A CPG that hands out the *same* read-only arrays again
        (as the CNN CPG does when it replays its periodic orbit) lets the locomotion
        mapping re-use what it computed from them; never change such an array afterwards.
        """

    def swing(self) -> np.ndarray:
        """True for legs in swing (lifted); shape (6,); may be read-only, like ``phase``."""
