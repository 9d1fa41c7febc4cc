"""HexRunTerrain-v0: the hexapod on random steps, pushed by random force impulses."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from hexrun_gym import _hexrun
from hexrun_gym.envs.base import HexRunBaseEnv

_DEFAULT_SCAN = tuple(round(0.2 * k, 10) for k in range(1, 11))


class HexRunTerrainEnv(HexRunBaseEnv):
    r"""
    ## Description
    HexRun-v0 (see :class:`hexrun_gym.envs.HexRunEnv`) on rough ground: after `flat_start` of
    flat ground, step edges every `step_gap` (uniform) change the ground level by a uniform
    amount in ±`max_step_height` (±25 % of h0 by default, the disturbance of the paper's Fig. 9;
    the level stays within ±`max_level`), and the body is pushed by force impulses of uniform
    magnitude in [0, `impulse_force`) m·g, uniform direction and `impulse_duration`, every
    `impulse_interval` (uniform). Ground and pushes are drawn from the episode's seeded stream:
    equal seeds give equal episodes. The paper's open-loop gait with d_l = 0 does not always
    survive this; a policy has to adapt the pattern.

    ## Action Space
    As HexRun-v0: `Box(-1, 1, (8,), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, (31,), float64)`: the 21 components of HexRun-v0 (component 0 is the height
    above the ground under the COM), then a height scan of the ground ahead.

    | Num   | Observation                                                 | Min   | Max  | Unit |
    |-------|-------------------------------------------------------------|-------|------|------|
    | 0–20  | as HexRun-v0                                                |       |      |      |
    | 21–30 | z_g(x + d) − z_g(x) at d = 0.2, 0.4, …, 2.0 (`terrain_scan`) | -1.5  | 1.5  | h0   |

    (The scan bounds are ±2·`max_level`.)

    ## Rewards
    As HexRun-v0: `forward_reward_weight · ẋ̄ − ctrl_cost_weight · P⁺ + healthy_reward`, every term
    in `info`.

    ## Starting State
    As HexRun-v0 (the gait's apex with noise, or `options["initial_state"]`), on the flat start.

    ## Episode End
    As HexRun-v0: termination on a fall (`info["termination_reason"]`), truncation after 1000
    steps.

    ## Arguments
    Those of HexRun-v0, and:

    | Parameter          | Type            | Default        | Description                                    |
    |--------------------|-----------------|----------------|------------------------------------------------|
    | `max_step_height`  | float           | 0.25           | largest level change at an edge (h0)           |
    | `step_gap`         | (float, float)  | (1.0, 3.0)     | range of the distance between edges (h0)       |
    | `flat_start`       | float           | 2.0            | flat ground ahead of the start (h0)            |
    | `max_level`        | float           | 0.75           | largest |ground level| (h0)                    |
    | `impulse_force`    | float           | 1.0            | largest push force (m g); 0: no pushes         |
    | `impulse_duration` | float           | 0.1            | push duration                                  |
    | `impulse_interval` | (float, float)  | (2.0, 6.0)     | range of the time between pushes               |
    | `terrain_scan`     | sequence[float] | 0.2, …, 2.0    | offsets ahead of the COM of the height scan    |

    ## Version History
    * v0: Initial release (hexrun 0.1).
    * v1 (`HexRunTerrain-v1`, hexrun 0.1): one decision per half stride (`decision="half_stride"`),
      50 decisions per episode, `healthy_reward = 3` (with 1, PPO trades survival for speed). The
      setting of the README's terrain results and of the shipped policy; the dynamics are unchanged.
    """

    task = "terrain"

    def __init__(
        self,
        *,
        params: _hexrun.ModelParams | Mapping[str, Any] | None = None,
        control_dt: float = 0.05,
        decision: str = "fixed",
        actions: Sequence[str] | None = None,
        action_half_ranges: Mapping[str, float] | None = None,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.5,
        healthy_reward: float = 1.0,
        reset_noise_scale: float = 0.01,
        healthy_z_range: tuple[float, float] = (0.2, 10.0),
        max_pitch: float = 1.2,
        h: float = 0.05,
        max_step_height: float = 0.25,
        step_gap: tuple[float, float] = (1.0, 3.0),
        flat_start: float = 2.0,
        max_level: float = 0.75,
        impulse_force: float = 1.0,
        impulse_duration: float = 0.1,
        impulse_interval: tuple[float, float] = (2.0, 6.0),
        terrain_scan: Sequence[float] = _DEFAULT_SCAN,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        self._setup({k: v for k, v in locals().items() if k not in ("self", "__class__")})
