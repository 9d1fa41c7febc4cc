"""The ids the tests make, with the settings they run in.

Most env tests run in the fixed-step mode (a new action every ``control_dt`` = 0.05, 1000 steps
per episode), the mode whose numbers they pin; the tests of the training setting use the ids'
registered settings (half-stride decisions, 50 per episode).
"""

from __future__ import annotations

from typing import Any

from hexrun_gym.envs import CONTROL_DT, LATEST_IDS, SPEED_CONSTANT

#: The fixed-step mode of each latest id (the settings of the out-of-date v0 ids).
FLAT: dict[str, Any] = {**CONTROL_DT}
TERRAIN: dict[str, Any] = {**CONTROL_DT, "healthy_reward": 1.0}
SPEED: dict[str, Any] = {**SPEED_CONSTANT, **CONTROL_DT, "tracking": "speed"}
FIXED_STEP: dict[str, dict[str, Any]] = {"HexRun-v2": FLAT, "HexRunTerrain-v2": TERRAIN, "HexRunSpeed-v4": SPEED}
assert tuple(FIXED_STEP) == LATEST_IDS


def fixed_step(env_id: str, **kwargs: Any) -> dict[str, Any]:
    """The ``gymnasium.make`` keyword arguments of ``env_id``'s fixed-step mode, updated by ``kwargs``."""
    return {**FIXED_STEP[env_id], **kwargs}
