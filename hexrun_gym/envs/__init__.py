"""The Gymnasium environments.

:data:`V1_IDS` are the v1 ids: the v0 envs with the settings the README trains in (one decision
per half stride, 50 decisions per episode; on rough terrain a healthy reward of 3). Their
registration (at ``import hexrun_gym``) passes these as the spec's keyword arguments, so
``gymnasium.make``, ``gymnasium.make_vec`` and ``hexrun_gym.sb3.HexRunSB3VecEnv`` all build them.
"""

from typing import Any

from hexrun_gym.envs.hexrun_v0 import HexRunEnv
from hexrun_gym.envs.speed_v0 import HexRunSpeedEnv
from hexrun_gym.envs.terrain_v0 import HexRunTerrainEnv

__all__ = ["V1_IDS", "HexRunEnv", "HexRunSpeedEnv", "HexRunTerrainEnv", "register_v1"]

_HALF_STRIDE: dict[str, Any] = {"decision": "half_stride"}

#: The v1 ids: id → (env class, vector env class, max_episode_steps, keyword arguments).
V1_IDS: dict[str, tuple[str, str, int, dict[str, Any]]] = {
    "HexRun-v1": ("HexRunEnv", "HexRunVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunTerrain-v1": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 50, {**_HALF_STRIDE, "healthy_reward": 3.0}),
    "HexRunSpeed-v1": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE}),
}


def register_v1() -> None:
    """Registers :data:`V1_IDS` (those not registered yet)."""
    from gymnasium.envs.registration import register, registry

    for env_id, (cls, vec, steps, kwargs) in V1_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"hexrun_gym.envs:{cls}",
                vector_entry_point=f"hexrun_gym.vector:{vec}",
                max_episode_steps=steps,
                kwargs=dict(kwargs),
            )
