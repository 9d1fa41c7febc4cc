"""HexRunTerrain-v0: the hexapod on random steps, pushed by random force impulses."""

from __future__ import annotations

from hexrun_gym.envs.base import HexRunBaseEnv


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
    As HexRun-v0: `Box(-1, 1, ({num_actions},), float32)` modulations of frequency, φ0, Δl0 ×3, Δθ0 ×3.

    ## Observation Space
    `Box(low, high, ({obs_dim},), float64)`: the {base_dim} components of HexRun-v0 (component 0 is the height
    above the ground under the COM), then a height scan of the ground ahead.

    | Num   | Observation                                                 | Min   | Max  | Unit |
    |-------|-------------------------------------------------------------|-------|------|------|
    | {base_obs}  | as HexRun-v0                                                |       |      |      |
    | {task_obs} | z_g(x + d) − z_g(x) at d = 0.2, 0.4, …, 2.0 (`terrain_scan`) | -1.5  | 1.5  | h0   |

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
    Those of HexRun-v0, and (with the defaults that differ from HexRun-v0's):

    {arguments}

    ## Version History
    * v0: Initial release (hexrun 0.1).
    * v1 (`HexRunTerrain-v1`, hexrun 0.1): one decision per half stride (`decision="half_stride"`),
      50 decisions per episode, `healthy_reward = 3` (with 1, PPO trades survival for speed). The
      setting of the README's terrain results and of the shipped policy; the dynamics are unchanged.
    * All versions (unreleased, physics fixes): a change of the pattern that turns a stance leg
      from pushing on the ground to pulling lifts it off at the change (it stayed in stance,
      pulling), and the change's actuator work is booked as (positive) work; an apex state takes
      ż ≤ 0 (an apex could fire again at once). Rollouts differ from hexrun 0.1: under changing
      actions, and the COT of such policies, by the first two; every rollout at rounding level by
      the third. See CHANGELOG (Fixed).
    """

    task = "terrain"
