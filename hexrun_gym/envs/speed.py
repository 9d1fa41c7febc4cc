"""HexRunSpeed-v3: run at a target speed drawn per episode."""

from __future__ import annotations

import gymnasium as gym

from hexrun_gym.envs.base import HexRunBaseEnv


class HexRunSpeedEnv(HexRunBaseEnv, gym.Env):  # gym.Env a direct base: see HexRunBaseEnv
    r"""
    ## Description
    HexRun-v2 (see :class:`hexrun_gym.envs.HexRunEnv`) with a target speed v*, drawn per episode
    uniformly from `target_speed_range` (seeded), shown in the observation and tracked by the
    reward. The paper's gait runs at ≈ 0.93 and its speed grows almost linearly with the actuation
    frequency (Fig. 4), so the frequency action is the main lever; φ0 and the amplitudes trade
    speed against the cost of transport.

    ## Action Space
    As HexRun-v2: `Box(-1, 1, ({num_actions},), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, ({obs_dim},), float64)`:

    | Num  | Observation          | Min | Max | Unit       |
    |------|----------------------|-----|-----|------------|
    | {base_obs} | as HexRun-v2         |     |     |            |
    | {task_obs}   | target speed v*; with `tracking="distance"` also the distance lag v*·t − (x − x_start) | 0; −10 | 50; 10 | sqrt(g h0); h0 |

    (The bounds are those of any speed, not of `target_speed_range`: a fixed target, low = high,
    is a valid task but not a valid Box.)

    ## Rewards
    - *tracking_reward* = `tracking_reward_weight · exp(−((ẋ̄ − v*) / tracking_sigma)²)`, or with
      `tracking="distance"` `tracking_reward_weight · exp(−|v*·t − (x − x_start)| / lag_scale)`: the
      distance lag behind a point moving at v* since the reset, whose value at the episode's end
      divided by t is the episode's mean speed error
    - *forward_reward* = `forward_reward_weight · ẋ̄` (weight 0 by default)
    - *ctrl_cost* = `ctrl_cost_weight · P⁺`
    - *healthy_reward* = `healthy_reward` per step not fallen

    `reward = tracking_reward + forward_reward − ctrl_cost + healthy_reward`; `info` adds
    `reward_tracking` and `target_speed` to the keys of HexRun-v2.

    ## Starting State
    As HexRun-v2.

    ## Episode End
    As HexRun-v2.

    ## Arguments
    Those of HexRun-v2, and (with the defaults that differ from HexRun-v2's):

    {arguments}

    ## Version History
    * v3 (`HexRunSpeed-v3`, hexrun 0.1.0): the latest. Registered with one decision per half stride
      (`decision="half_stride"`), 50 decisions per episode and `tracking="distance"` (the
      observation adds the distance lag behind v*·t, and the tracking term follows it, so the reward
      matches the episode's mean speed error): the setting of the speed task. `tracking="speed"`
      tracks each step's mean speed instead (the efficient task); `decision="fixed",
      max_episode_steps=1000` is the fixed-step mode. The version went up because 0.1.0's contact
      fixes (a touchdown or a pattern change that would make a stance leg pull lifts it off, a
      touch and go, and the change's actuator work is booked; an apex state takes ż ≤ 0;
      CHANGELOG, Fixed) changed every rollout of v0, v1 and v2.
    * v2 (`HexRunSpeed-v2`): v1 with `tracking="distance"`.
    * v1 (`HexRunSpeed-v1`): v0 with one decision per half stride and 50 decisions per episode.
    * v0 (`HexRunSpeed-v0`): the initial version, a new pattern every 0.05, 1000 steps per
      episode, the speed of each step tracked.

    The out-of-date ids stay registered with the settings they named, on today's engine
    (Gymnasium warns that they are out of date): `HexRunSpeed-v0` is `HexRunSpeed-v3` with
    `decision="fixed", tracking="speed", max_episode_steps=1000`, `HexRunSpeed-v1` is
    `HexRunSpeed-v3` with `tracking="speed"`, `HexRunSpeed-v2` is `HexRunSpeed-v3`
    (`hexrun_gym.envs.OUT_OF_DATE_IDS`).
    """

    task = "speed"
