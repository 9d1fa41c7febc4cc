"""HexRunSpeed-v0: run at a target speed drawn per episode."""

from __future__ import annotations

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
    As HexRun-v0: `Box(-1, 1, ({num_actions},), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, ({obs_dim},), float64)`:

    | Num  | Observation          | Min | Max | Unit       |
    |------|----------------------|-----|-----|------------|
    | {base_obs} | as HexRun-v0         |     |     |            |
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
    `reward_tracking` and `target_speed` to the keys of HexRun-v0.

    ## Starting State
    As HexRun-v0.

    ## Episode End
    As HexRun-v0.

    ## Arguments
    Those of HexRun-v0, and (with the defaults that differ from HexRun-v0's):

    {arguments}

    ## Version History
    * v0: Initial release (hexrun 0.1).
    * v1 (`HexRunSpeed-v1`, hexrun 0.1): one decision per half stride (`decision="half_stride"`),
      50 decisions per episode: the setting of the README's speed and efficiency results.
    * v2 (`HexRunSpeed-v2`, unreleased): v1 with `tracking="distance"`: the observation adds the
      distance lag behind v*·t (23 components) and the tracking term follows it, so the reward
      matches the episode's mean speed error (the README's speed metric) instead of each step's.
    * All versions (unreleased, physics fixes): a change of the pattern that turns a stance leg
      from pushing on the ground to pulling lifts it off at the change (it stayed in stance,
      pulling), and the change's actuator work is booked as (positive) work; an apex state takes
      ż ≤ 0 (an apex could fire again at once). Rollouts differ from hexrun 0.1: under changing
      actions, and the COT of such policies, by the first two; every rollout at rounding level by
      the third. See CHANGELOG (Fixed).
    """

    task = "speed"
