"""hexrun_gym: Gymnasium environments and a research API for the sagittal-plane hexapod runner.

Importing the package registers ``HexRun-v0`` (flat ground), ``HexRunTerrain-v0`` (random
step-ups/downs and pushes) and ``HexRunSpeed-v0`` (a target speed per episode), each with a native
vector entry point (``gymnasium.make_vec(id, num_envs=N)`` steps all N in Rust)::

    import gymnasium as gym
    import hexrun_gym  # noqa: F401  (registers the ids)

    env = gym.make("HexRun-v0")
    obs, info = env.reset(seed=0)

``gym.make("hexrun_gym:HexRun-v0")`` works without the import.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from hexrun_gym._hexrun import ModelParams, SimState, __version__
from hexrun_gym.simulator import FixedPoint, Record, Simulator, find_fixed_point

__all__ = [
    "FixedPoint",
    "ModelParams",
    "Record",
    "SimState",
    "Simulator",
    "__version__",
    "find_fixed_point",
]

#: Registered ids and their episode length in steps (1000 steps of 0.05 = 50 time units).
ENV_IDS = {
    "HexRun-v0": ("HexRunEnv", "HexRunVectorEnv", 1000),
    "HexRunTerrain-v0": ("HexRunTerrainEnv", "HexRunTerrainVectorEnv", 1000),
    "HexRunSpeed-v0": ("HexRunSpeedEnv", "HexRunSpeedVectorEnv", 1000),
}

for _id, (_cls, _vec, _steps) in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point=f"hexrun_gym.envs:{_cls}",
            vector_entry_point=f"hexrun_gym.vector:{_vec}",
            max_episode_steps=_steps,
        )

from hexrun_gym.envs import register_v1 as _register_v1  # noqa: E402  (the v1 ids: half-stride decisions)

_register_v1()
