"""The Gymnasium environments and their ids.

One id family per task domain, versioned as Gymnasium means it (the version goes up when results
change): ``HexRun-v2`` (flat ground), ``HexRunTerrain-v2`` (random steps and pushes) and
``HexRunSpeed-v3`` (a target speed per episode). Decision mode, tracking mode and the like are
settings, passed to ``gymnasium.make``; the registration's keyword arguments are the settings the
project trains in (:data:`LATEST_IDS`). The older ids stay registered with the settings they named
(:data:`OUT_OF_DATE_IDS` says which latest id and settings each one is), so scripts that use them
keep working; Gymnasium warns that they are out of date.
"""

from typing import Any

from hexrun_gym.envs.flat import HexRunEnv
from hexrun_gym.envs.speed import HexRunSpeedEnv
from hexrun_gym.envs.terrain import HexRunTerrainEnv

__all__ = [
    "CONTROL_DT",
    "ENV_IDS",
    "LATEST_IDS",
    "OUT_OF_DATE_IDS",
    "TERRAIN_TOUCHDOWN",
    "TOUCHDOWN",
    "HexRunEnv",
    "HexRunSpeedEnv",
    "HexRunTerrainEnv",
    "register_envs",
]

_HALF_STRIDE: dict[str, Any] = {"decision": "half_stride"}

#: The fixed-step mode (MuJoCo style): a new action every ``control_dt`` = 0.05, 1000 steps
#: (50 time units) per episode. ``gymnasium.make("HexRun-v2", **CONTROL_DT)``.
CONTROL_DT: dict[str, Any] = {"decision": "fixed", "max_episode_steps": 1000}

#: Decisions at events (every id): a step runs to the next touchdown of either tripod or the next
#: apex, on the ``control_dt`` time grid (a constant action then runs the same trajectory in every
#: decision mode), 100 decisions per episode (about 50 time units of the paper gait, as the half
#: stride's 50). ``gymnasium.make("HexRun-v2", **TOUCHDOWN)``.
TOUCHDOWN: dict[str, Any] = {"decision": "touchdown", "time_grid": "control_dt", "max_episode_steps": 100}

#: The terrain task with decisions at touchdowns and what a policy needs to react to them: the
#: ground and the pushes each from its own stream (the same episodes in every decision mode), and
#: the observation's landing components (``observation="touchdown"``; docs/envs.md).
#: ``gymnasium.make("HexRunTerrain-v2", **TERRAIN_TOUCHDOWN)``.
TERRAIN_TOUCHDOWN: dict[str, Any] = {**TOUCHDOWN, "streams": "split", "observation": "touchdown"}

#: Every registered id: id → (env class, vector env class, max_episode_steps, keyword arguments).
#: The latest ids first; then the out-of-date ids, each with the settings it has always named.
ENV_IDS: dict[str, tuple[str, str, int, dict[str, Any]]] = {
    "HexRun-v2": ("HexRunEnv", "HexRunVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunTerrain-v2": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 50, {**_HALF_STRIDE, "healthy_reward": 3.0}),
    "HexRunSpeed-v3": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE, "tracking": "distance"}),
    "HexRun-v0": ("HexRunEnv", "HexRunVectorEnv", 1000, {}),
    "HexRunTerrain-v0": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 1000, {}),
    "HexRunSpeed-v0": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 1000, {}),
    "HexRun-v1": ("HexRunEnv", "HexRunVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunTerrain-v1": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 50, {**_HALF_STRIDE, "healthy_reward": 3.0}),
    "HexRunSpeed-v1": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunSpeed-v2": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE, "tracking": "distance"}),
}

#: The latest version of each family.
LATEST_IDS = ("HexRun-v2", "HexRunTerrain-v2", "HexRunSpeed-v3")

#: The out-of-date ids: old id → (latest id, the ``gymnasium.make`` keyword arguments that give
#: the same env, bit for bit: same spaces, same rollouts, same episode length).
OUT_OF_DATE_IDS: dict[str, tuple[str, dict[str, Any]]] = {
    "HexRun-v0": ("HexRun-v2", {**CONTROL_DT}),
    "HexRun-v1": ("HexRun-v2", {}),
    "HexRunTerrain-v0": ("HexRunTerrain-v2", {**CONTROL_DT, "healthy_reward": 1.0}),
    "HexRunTerrain-v1": ("HexRunTerrain-v2", {}),
    "HexRunSpeed-v0": ("HexRunSpeed-v3", {**CONTROL_DT, "tracking": "speed"}),
    "HexRunSpeed-v1": ("HexRunSpeed-v3", {"tracking": "speed"}),
    "HexRunSpeed-v2": ("HexRunSpeed-v3", {}),
}


def register_envs() -> None:
    """Registers :data:`ENV_IDS` (those not registered yet) with Gymnasium."""
    from gymnasium.envs.registration import register, registry

    for env_id, (cls, vec, steps, kwargs) in ENV_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"hexrun_gym.envs:{cls}",
                vector_entry_point=f"hexrun_gym.envs.vector:{vec}",
                max_episode_steps=steps,
                kwargs=dict(kwargs),
            )
