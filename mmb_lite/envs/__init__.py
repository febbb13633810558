"""Gymnasium environments: the worlds of mmb-lite for reinforcement-learning libraries.

``import mmb_lite`` registers them, so that::

    import gymnasium, mmb_lite
    env = gymnasium.make("mmb_lite/PursuingTarget-v0", scenario="scenarios/paper_exp2.toml")

finds :class:`~mmb_lite.envs.pursuing_target.PursuingTargetEnv` (docs/gym.md). The
registration names the class by its import path only: the environment, the physics and
gymnasium's own sub-packages are imported when an environment is made, not here.
"""

from __future__ import annotations

PURSUING_TARGET = "mmb_lite/PursuingTarget-v0"


def register() -> None:
    """Register every mmb-lite environment with gymnasium (once; a repeated call does nothing)."""
    import gymnasium

    if PURSUING_TARGET not in gymnasium.registry:
        gymnasium.register(id=PURSUING_TARGET, entry_point="mmb_lite.envs.pursuing_target:PursuingTargetEnv")
