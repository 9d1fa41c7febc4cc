"""hexrun_gym: Gymnasium environments and a research API for the sagittal-plane hexapod runner.

Importing the package registers ``HexRun-v2`` (flat ground), ``HexRunTerrain-v2`` (random
step-ups/downs and pushes) and ``HexRunSpeed-v4`` (a target speed that changes within the
episode), each with a native vector entry point (``gymnasium.make_vec(id, num_envs=N)`` steps all N in Rust), and the older
versions of these ids, out of date but with the settings they named (``hexrun_gym.envs.ENV_IDS``
is the table)::

    import gymnasium as gym
    import hexrun_gym  # noqa: F401  (registers the ids)

    env = gym.make("HexRun-v2")
    obs, info = env.reset(seed=0)

``gym.make("hexrun_gym:HexRun-v2")`` works without the import. :func:`register_envs` registers
the ids again where nothing imported ``hexrun_gym`` (an idempotent no-op otherwise): RLlib's env
runners, via Ray's worker set-up hook, so that ``env="HexRun-v2"`` works in them::

    ray.init(runtime_env={"worker_process_setup_hook": "hexrun_gym.register_envs"})
"""

from __future__ import annotations

from hexrun_gym._hexrun import ModelParams, SimState, __version__
from hexrun_gym.research.simulator import FixedPoint, Record, Simulator, find_fixed_point

__all__ = [
    "ENV_IDS",
    "FixedPoint",
    "ModelParams",
    "Record",
    "SimState",
    "Simulator",
    "__version__",
    "find_fixed_point",
    "register_envs",
]

from hexrun_gym.envs import ENV_IDS, register_envs

register_envs()
