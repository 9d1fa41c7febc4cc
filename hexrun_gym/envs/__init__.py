"""The Gymnasium environments."""

from hexrun_gym.envs.hexrun_v0 import HexRunEnv
from hexrun_gym.envs.speed_v0 import HexRunSpeedEnv
from hexrun_gym.envs.terrain_v0 import HexRunTerrainEnv

__all__ = ["HexRunEnv", "HexRunSpeedEnv", "HexRunTerrainEnv"]
