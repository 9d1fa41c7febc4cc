"""HexRunTerrain-v2: the hexapod on random steps, pushed by random force impulses."""

from __future__ import annotations

import gymnasium as gym

from hexrun_gym.envs.base import HexRunBaseEnv


class HexRunTerrainEnv(HexRunBaseEnv, gym.Env):  # gym.Env a direct base: see HexRunBaseEnv
    r"""
    ## Description
    HexRun-v2 (see :class:`hexrun_gym.envs.HexRunEnv`) on rough ground: after `flat_start` of
    flat ground, step edges every `step_gap` (uniform) change the ground level by a uniform
    amount in ±`max_step_height` (±25 % of h0 by default, the disturbance of the paper's Fig. 9;
    the level stays within ±`max_level`), and the body is pushed by force impulses of uniform
    magnitude in [0, `impulse_force`) m·g, uniform direction and `impulse_duration`, every
    `impulse_interval` (uniform). Ground and pushes are drawn from the episode's seeded stream
    (with `streams="split"`, each from its own stream seeded from it, so the ground does not
    depend on when steps end): equal seeds give equal episodes. The paper's open-loop gait with d_l = 0 does not always
    survive this; a policy has to adapt the pattern.

    ## Action Space
    As HexRun-v2: `Box(-1, 1, ({num_actions},), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, ({obs_dim},), float64)`: the {base_dim} components of HexRun-v2 (component 0 is the height
    above the ground under the COM), then a height scan of the ground ahead.

    | Num   | Observation                                                 | Min   | Max  | Unit |
    |-------|-------------------------------------------------------------|-------|------|------|
    | {base_obs}  | as HexRun-v2                                                |       |      |      |
    | {task_obs} | z_g(x + d) − z_g(x) at d = 0.2, 0.4, …, 2.0 (`terrain_scan`) | -1.5  | 1.5  | h0   |

    (The scan bounds are ±2·`max_level`.) With `observation="touchdown"` 16 components follow
    the scan: per leg the height of the point where its foot last landed relative to the ground
    under the COM (±2·`max_level`), per leg its compression l0 − l (0 in swing), per tripod the
    time since it last landed, and whether the step ended at a tripod's touchdown or at an apex
    (`hexrun_gym.envs.TERRAIN_TOUCHDOWN`; docs/envs.md).

    ## Rewards
    As HexRun-v2: `forward_reward_weight · ẋ̄ − ctrl_cost_weight · P⁺ + healthy_reward`, every term
    in `info`.

    ## Starting State
    As HexRun-v2 (the gait's apex with noise, or `options["initial_state"]`), on the flat start.

    ## Episode End
    As HexRun-v2: termination on a fall (`info["termination_reason"]`), truncation after 50
    decisions (`max_episode_steps`).

    ## Arguments
    Those of HexRun-v2, and (with the defaults that differ from HexRun-v2's):

    {arguments}

    ## Version History
    * v2 (`HexRunTerrain-v2`, hexrun 0.1.0): the latest. Registered with one decision per half
      stride (`decision="half_stride"`), 50 decisions per episode and `healthy_reward = 3` (with 1,
      PPO trades survival for speed): the setting of the terrain task and its shipped policy.
      `decision="fixed", healthy_reward=1.0, max_episode_steps=1000` is the fixed-step mode. The
      version went up because 0.1.0's contact fixes (a touchdown or a pattern change that would
      make a stance leg pull lifts it off, a touch and go; a swing foot touches down at a riser on
      its face; an apex state takes ż ≤ 0; CHANGELOG, Fixed) changed every rollout of v0 and v1
      (the paper gait survives the held-out episodes 0.958 instead of 0.758).
    * v1 (`HexRunTerrain-v1`): v0 with one decision per half stride, 50 decisions per episode and
      `healthy_reward = 3`.
    * v0 (`HexRunTerrain-v0`): the initial version, a new pattern every 0.05, 1000 steps per
      episode, `healthy_reward = 1`.

    The out-of-date ids stay registered with the settings they named, on today's engine
    (Gymnasium warns that they are out of date): `HexRunTerrain-v0` is `HexRunTerrain-v2` with
    `decision="fixed", healthy_reward=1.0, max_episode_steps=1000`, `HexRunTerrain-v1` is
    `HexRunTerrain-v2` (`hexrun_gym.envs.OUT_OF_DATE_IDS`).
    """

    task = "terrain"
