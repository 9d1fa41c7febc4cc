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

__all__ = ["ENV_IDS", "V1_IDS", "HexRunEnv", "HexRunSpeedEnv", "HexRunTerrainEnv", "register_envs"]

_HALF_STRIDE: dict[str, Any] = {"decision": "half_stride"}

#: Every registered id: id → (env class, vector env class, max_episode_steps, keyword arguments).
#: The v0 ids decide every 0.05 (1000 steps = 50 time units); the v1 ids once per half stride.
#: HexRunSpeed-v2 is v1 with the distance lag behind v*·t observed and tracked (``tracking``).
ENV_IDS: dict[str, tuple[str, str, int, dict[str, Any]]] = {
    "HexRun-v0": ("HexRunEnv", "HexRunVectorEnv", 1000, {}),
    "HexRunTerrain-v0": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 1000, {}),
    "HexRunSpeed-v0": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 1000, {}),
    "HexRun-v1": ("HexRunEnv", "HexRunVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunTerrain-v1": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 50, {**_HALF_STRIDE, "healthy_reward": 3.0}),
    "HexRunSpeed-v1": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunSpeed-v2": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE, "tracking": "distance"}),
}

#: The v1 ids of :data:`ENV_IDS`.
V1_IDS = {env_id: spec for env_id, spec in ENV_IDS.items() if env_id.endswith("-v1")}


def register_envs() -> None:
    """Registers :data:`ENV_IDS` (those not registered yet) with Gymnasium."""
    from gymnasium.envs.registration import register, registry

    for env_id, (cls, vec, steps, kwargs) in ENV_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"hexrun_gym.envs:{cls}",
                vector_entry_point=f"hexrun_gym.vector:{vec}",
                max_episode_steps=steps,
                kwargs=dict(kwargs),
            )
