"""The Gymnasium environments and their ids.

One id family per task domain, versioned as Gymnasium means it (the version goes up when results
change): ``HexRun-v2`` (flat ground), ``HexRunTerrain-v2`` (random steps and pushes) and
``HexRunSpeed-v4`` (a target speed that changes within the episode). Decision mode, tracking mode and the like are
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
    "latest",
    "register_envs",
]

_HALF_STRIDE: dict[str, Any] = {"decision": "half_stride"}

#: The fixed-step mode (MuJoCo style): a new action every ``control_dt`` = 0.05, 1000 steps
#: (50 time units) per episode. ``gymnasium.make("HexRun-v2", **CONTROL_DT)``.
CONTROL_DT: dict[str, Any] = {"decision": "fixed", "max_episode_steps": 1000}

#: Decisions at events (every id): a step runs to the next touchdown of either tripod or the next
#: apex, on the ``control_dt`` time grid (a constant action then runs the same trajectory in every
#: decision mode). An episode lasts 50 time units of simulated time (``max_episode_time``: how
#: often the policy decides cannot shorten it) and each reward term counts per unit of time
#: (``reward_per="time"``: a return does not depend on how many decisions it took); 1000 decisions
#: are only a bound (the paper gait takes about 100). ``gymnasium.make("HexRun-v2", **TOUCHDOWN)``.
TOUCHDOWN: dict[str, Any] = {
    "decision": "touchdown",
    "time_grid": "control_dt",
    "max_episode_time": 50.0,
    "reward_per": "time",
    "max_episode_steps": 1000,
}

#: The terrain task with decisions at touchdowns and what a policy needs to react to them: the
#: ground and the pushes each from its own stream (the same episodes in every decision mode), and
#: the observation's landing components (``observation="touchdown"``; docs/envs.md).
#: ``gymnasium.make("HexRunTerrain-v2", **TERRAIN_TOUCHDOWN)``.
TERRAIN_TOUCHDOWN: dict[str, Any] = {**TOUCHDOWN, "streams": "split", "observation": "touchdown"}

#: The speed task's changing commands (``HexRunSpeed-v4``): a new target every 8 to 16 decisions,
#: tracked by the linear speed error (v* − abs(ẋ̄ − v*) per decision) with no healthy reward and no
#: actuator cost, so that the return is the episode's tracking error, sign flipped, plus the sum of
#: the targets (docs/training.md).
SPEED_COMMANDS: dict[str, Any] = {
    "tracking": "error",
    "command_interval": (8, 16),
    "healthy_reward": 0.0,
    "ctrl_cost_weight": 0.0,
}
#: ``HexRunSpeed-v4`` with one target per episode, the distance lag since the reset tracked and
#: the common reward terms at their defaults: ``HexRunSpeed-v3``, bit for bit.
SPEED_CONSTANT: dict[str, Any] = {
    "tracking": "distance",
    "command_interval": (0, 0),
    "healthy_reward": 1.0,
    "ctrl_cost_weight": 0.5,
}

#: Every registered id: id → (env class, vector env class, max_episode_steps, keyword arguments).
#: The latest ids first; then the out-of-date ids, each with the settings it has always named.
ENV_IDS: dict[str, tuple[str, str, int, dict[str, Any]]] = {
    "HexRun-v2": ("HexRunEnv", "HexRunVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunTerrain-v2": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 50, {**_HALF_STRIDE, "healthy_reward": 3.0}),
    "HexRunSpeed-v4": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE, **SPEED_COMMANDS}),
    "HexRun-v0": ("HexRunEnv", "HexRunVectorEnv", 1000, {}),
    "HexRunTerrain-v0": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 1000, {}),
    "HexRunSpeed-v0": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 1000, {}),
    "HexRun-v1": ("HexRunEnv", "HexRunVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunTerrain-v1": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 50, {**_HALF_STRIDE, "healthy_reward": 3.0}),
    "HexRunSpeed-v1": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE}),
    "HexRunSpeed-v2": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE, "tracking": "distance"}),
    "HexRunSpeed-v3": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 50, {**_HALF_STRIDE, "tracking": "distance"}),
}

#: The latest version of each family.
LATEST_IDS = ("HexRun-v2", "HexRunTerrain-v2", "HexRunSpeed-v4")

#: The out-of-date ids: old id → (latest id, the ``gymnasium.make`` keyword arguments that give
#: the same env, bit for bit: same spaces, same rollouts, same episode length).
OUT_OF_DATE_IDS: dict[str, tuple[str, dict[str, Any]]] = {
    "HexRun-v0": ("HexRun-v2", {**CONTROL_DT}),
    "HexRun-v1": ("HexRun-v2", {}),
    "HexRunTerrain-v0": ("HexRunTerrain-v2", {**CONTROL_DT, "healthy_reward": 1.0}),
    "HexRunTerrain-v1": ("HexRunTerrain-v2", {}),
    "HexRunSpeed-v0": ("HexRunSpeed-v4", {**SPEED_CONSTANT, **CONTROL_DT, "tracking": "speed"}),
    "HexRunSpeed-v1": ("HexRunSpeed-v4", {**SPEED_CONSTANT, "tracking": "speed"}),
    "HexRunSpeed-v2": ("HexRunSpeed-v4", {**SPEED_CONSTANT}),
    "HexRunSpeed-v3": ("HexRunSpeed-v4", {**SPEED_CONSTANT}),
}


def latest(env_id: str, kwargs: dict[str, Any] | None = None) -> tuple[str, dict[str, Any]]:
    """The latest id and the ``gymnasium.make`` keyword arguments that make the env ``env_id``
    with ``kwargs`` (an out-of-date id: its latest id with :data:`OUT_OF_DATE_IDS`' settings,
    updated by ``kwargs``; a latest id: unchanged)."""
    if env_id in OUT_OF_DATE_IDS:
        new_id, base = OUT_OF_DATE_IDS[env_id]
        return new_id, {**base, **dict(kwargs or {})}
    return env_id, dict(kwargs or {})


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
