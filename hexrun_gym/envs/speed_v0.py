"""HexRunSpeed-v0: run at a target speed drawn per episode."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from hexrun_gym import _hexrun
from hexrun_gym.envs.base import HexRunBaseEnv


class HexRunSpeedEnv(HexRunBaseEnv):
    r"""
    ## Description
    HexRun-v0 (see :class:`hexrun_gym.envs.HexRunEnv`) with a target speed v*, drawn per episode
    uniformly from `target_speed_range` (seeded), shown in the observation and tracked by the
    reward. The paper's gait runs at ≈ 0.93 and its speed grows almost linearly with the actuation
    frequency (Fig. 4), so the frequency action is the main lever; φ0 and the amplitudes trade
    speed against the cost of transport.

    ## Action Space
    As HexRun-v0: `Box(-1, 1, (8,), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, (22,), float64)`:

    | Num  | Observation          | Min                      | Max                      | Unit       |
    |------|----------------------|--------------------------|--------------------------|------------|
    | 0–20 | as HexRun-v0         |                          |                          |            |
    | 21   | target speed v*      | `target_speed_range[0]`  | `target_speed_range[1]`  | sqrt(g h0) |

    ## Rewards
    - *tracking_reward* = `tracking_reward_weight · exp(−((ẋ̄ − v*) / tracking_sigma)²)`
    - *forward_reward* = `forward_reward_weight · ẋ̄` (weight 0 by default)
    - *ctrl_cost* = `ctrl_cost_weight · P⁺`
    - *healthy_reward* = `healthy_reward` per step not fallen

    `reward = tracking_reward + forward_reward − ctrl_cost + healthy_reward`; `info` adds
    `reward_tracking` and `target_speed` to the keys of HexRun-v0.

    ## Starting State
    As HexRun-v0.

    ## Episode End
    As HexRun-v0.

    ## Arguments
    Those of HexRun-v0 (with `forward_reward_weight` = 0 by default), and:

    | Parameter                | Type           | Default    | Description                        |
    |--------------------------|----------------|------------|------------------------------------|
    | `target_speed_range`     | (float, float) | (0.6, 1.2) | range of v* (sqrt(g h0))           |
    | `tracking_reward_weight` | float          | 1.0        | weight of the tracking term        |
    | `tracking_sigma`         | float          | 0.25       | width σ of the tracking term       |

    ## Version History
    * v0: Initial release (hexrun 0.1).
    * v1 (`HexRunSpeed-v1`, hexrun 0.1): one decision per half stride (`decision="half_stride"`),
      50 decisions per episode: the setting of the README's speed and efficiency results.
    """

    task = "speed"

    def __init__(
        self,
        *,
        params: _hexrun.ModelParams | Mapping[str, Any] | None = None,
        control_dt: float = 0.05,
        decision: str = "fixed",
        actions: Sequence[str] | None = None,
        action_half_ranges: Mapping[str, float] | None = None,
        forward_reward_weight: float = 0.0,
        ctrl_cost_weight: float = 0.5,
        healthy_reward: float = 1.0,
        reset_noise_scale: float = 0.01,
        healthy_z_range: tuple[float, float] = (0.2, 10.0),
        max_pitch: float = 1.2,
        h: float = 0.05,
        target_speed_range: tuple[float, float] = (0.6, 1.2),
        tracking_reward_weight: float = 1.0,
        tracking_sigma: float = 0.25,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        self._setup({k: v for k, v in locals().items() if k not in ("self", "__class__")})
