"""HexRunSpeed-v4: run at a target speed that changes within the episode."""

from __future__ import annotations

import gymnasium as gym

from hexrun_gym.envs.base import HexRunBaseEnv


class HexRunSpeedEnv(HexRunBaseEnv, gym.Env):  # gym.Env a direct base: see HexRunBaseEnv
    r"""
    ## Description
    HexRun-v2 (see :class:`hexrun_gym.envs.HexRunEnv`) with a target speed v*, drawn uniformly from
    `target_speed_range` (seeded), shown in the observation and tracked by the reward. With
    `command_interval=(lo, hi)` (registered: (8, 16)) the target changes within the episode: each
    value holds for a number of decisions drawn uniformly from lo..=hi, then the next is drawn (all
    from the episode's seed); `command_interval=(0, 0)` keeps one target per episode. The paper's gait runs at ≈ 0.93 and its speed grows almost linearly with the actuation
    frequency (Fig. 4), so the frequency action is the main lever; φ0 and the amplitudes trade
    speed against the cost of transport.

    ## Action Space
    As HexRun-v2: `Box(-1, 1, ({num_actions},), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, ({obs_dim},), float64)`:

    | Num  | Observation          | Min | Max | Unit       |
    |------|----------------------|-----|-----|------------|
    | {base_obs} | as HexRun-v2         |     |     |            |
    | {task_obs}   | target speed v* in force for the next decision; with `tracking="distance"` or changing targets the distance lag v*·(t − t_c) − (x − x_c) since it came in force (at t_c, x_c; one target: the reset); with changing targets its age t − t_c | 0; −10; 0 | 50; 10; 1000 | sqrt(g h0); h0; sqrt(h0/g) |

    (The bounds are those of any speed, not of `target_speed_range`: a fixed target, low = high,
    is a valid task but not a valid Box.) A change is shown the moment it is due, before the
    decision it applies to (with lag and age 0); `info["target_speed"]` after a step is the target
    that step was scored against.

    ## Rewards
    - *tracking_reward* = `tracking_reward_weight · exp(−((ẋ̄ − v*) / tracking_sigma)²)`, or with
      `tracking="distance"` `tracking_reward_weight · exp(−|lag| / lag_scale)` of the distance lag
      above (one target: its value at the episode's end divided by t is the episode's mean speed
      error), or with `tracking="error"` (registered) `tracking_reward_weight · (v* − |ẋ̄ − v*|)`:
      with no healthy reward and no actuator cost (registered) the return is the sum of the
      decisions' targets less 50 times the episode's tracking error (docs/training.md)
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
    * v4 (`HexRunSpeed-v4`): the latest. Registered with one decision per half stride, 50 per
      episode, a new target every 8 to 16 decisions (`command_interval=(8, 16)`; the observation
      adds the distance lag and the age of the target in force), `tracking="error"`,
      `healthy_reward=0` and `ctrl_cost_weight=0`: the speed task, whose metric is the episode's
      mean tracking error. `command_interval=(0, 0), tracking="distance", healthy_reward=1,
      ctrl_cost_weight=0.5` is v3 bit for bit.
    * v3 (`HexRunSpeed-v3`, hexrun 0.1.0): one target per episode. Registered with one decision per half stride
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
    (Gymnasium warns that they are out of date). With `S` = `command_interval=(0, 0),
    tracking="distance", healthy_reward=1, ctrl_cost_weight=0.5` (`hexrun_gym.envs.SPEED_CONSTANT`):
    `HexRunSpeed-v0` is `HexRunSpeed-v4` with `S` and `decision="fixed", tracking="speed",
    max_episode_steps=1000`, `HexRunSpeed-v1` with `S` and `tracking="speed"`, `HexRunSpeed-v2` and
    `HexRunSpeed-v3` with `S` (`hexrun_gym.envs.OUT_OF_DATE_IDS`).
    """

    task = "speed"
