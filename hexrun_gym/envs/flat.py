"""HexRun-v2: the hexapod running on flat ground."""

from __future__ import annotations

import gymnasium as gym

from hexrun_gym.envs.base import HexRunBaseEnv


class HexRunEnv(HexRunBaseEnv, gym.Env):  # gym.Env a direct base: see HexRunBaseEnv
    r"""
    ## Description
    The sagittal-plane hexapedal running model of "A robust sagittal plane hexapedal running
    model with serial elastic actuation and simple periodic feedforward control": a rigid body
    (mass m, pitch inertia J) on six massless telescoping legs with serial elastic actuators along
    the leg and at the hip, driven by a periodic feedforward pattern. Two tripods (LF, RM, LH and
    RF, LM, RH) run half a period apart; within a tripod the middle leg lags the hind leg by φ0 and
    the front leg by 2φ0. The open-loop pattern of the paper (Table II, ω/2π = 0.5, φ0 = 0.175π)
    is a stable, SLIP-like running gait at ẋ ≈ 0.93.

    The agent *modulates the feedforward pattern*: each action sets the actuation frequency, the
    interleg phase φ0 and the leg and hip amplitudes (Δl0, Δθ0) per leg position. **The zero
    action is exactly the paper's open-loop gait**, so a policy starts from a gait that already
    runs and learns to run faster, cheaper or more robustly. Frequency changes keep the phase
    continuous. Everything is dimensionless (m = g = h0 = 1; time in units of sqrt(h0/g)).

    Contacts, lift-offs and apexes are located exactly inside each RK4 step by the Rust engine.

    ## Action Space
    `Box(-1, 1, ({num_actions},), float32)`; component a sets a parameter to `nominal + a · half_range`.
    Out-of-range components are clipped to [-1, 1]; NaN, infinite or wrong-shaped actions raise
    `ValueError`. `actions=[...]` exposes a subset (the others stay nominal) and
    `action_half_ranges={name: value}` changes ranges.

    | Num | Action                | Nominal (a = 0) | Half range (a = ±1) | Unit     |
    |-----|-----------------------|-----------------|---------------------|----------|
    | 0   | `frequency` ω/2π      | 0.5             | ± 0.25              | 1/time   |
    | 1   | `phi0` φ0             | 0.175π          | ± 0.15π             | rad      |
    | 2   | `delta_l0_front`      | 0.25            | ± 0.1               | h0       |
    | 3   | `delta_l0_middle`     | 0.25            | ± 0.1               | h0       |
    | 4   | `delta_l0_hind`       | 0.25            | ± 0.1               | h0       |
    | 5   | `delta_theta0_front`  | 35°             | ± 10°               | rad      |
    | 6   | `delta_theta0_middle` | 35°             | ± 10°               | rad      |
    | 7   | `delta_theta0_hind`   | 45°             | ± 10°               | rad      |

    ## Observation Space
    `Box(low, high, ({obs_dim},), float64)`; values are clipped to the bounds. The absolute position x
    is excluded (it is in `info["x_position"]`).

    | Num   | Observation                                               | Min  | Max | Unit           |
    |-------|-----------------------------------------------------------|------|-----|----------------|
    | 0     | height of the COM above the ground under it, z            | 0    | 10  | h0             |
    | 1     | body pitch θ_b (clockwise positive, nose down)            | -π   | π   | rad            |
    | 2     | forward velocity ẋ                                        | -50  | 50  | sqrt(g h0)     |
    | 3     | vertical velocity ż                                       | -50  | 50  | sqrt(g h0)     |
    | 4     | pitch rate θ̇_b                                            | -50  | 50  | rad·sqrt(g/h0) |
    | 5     | sin φ (actuation phase)                                   | -1   | 1   | —              |
    | 6     | cos φ                                                     | -1   | 1   | —              |
    | 7–12  | contact flags LF, RM, LH, RF, LM, RH (1 = stance)         | 0    | 1   | —              |
    | {ff_obs} | feedforward parameters in force, normalised as the action | -1   | 1   | —              |

    ## Rewards
    With ẋ̄ the mean forward speed over the step and P⁺ the mean positive actuator power over the
    step (Σ legs max(f_r·l̇0, 0) + max(τ_h·θ̇0, 0), the integrand of the paper's cost of transport,
    eq. 9):

    - *forward_reward* = `forward_reward_weight · ẋ̄`
    - *ctrl_cost* = `ctrl_cost_weight · P⁺`
    - *healthy_reward* = `healthy_reward` on every step that does not fall

    `reward = forward_reward − ctrl_cost + healthy_reward`. `info` carries `reward_forward`,
    `reward_ctrl` (= −ctrl_cost), `reward_healthy`, `x_position`, `x_velocity` (= ẋ̄),
    `actuator_power` (= P⁺), `cost_of_transport` (the episode's positive work / distance so far;
    inf until the body has moved forward), `time`, `contacts` (6 booleans), `num_events` (the engine
    events of the step; with `info_events=True` also `events`, tuples (t, kind, leg) with kind in
    touchdown, liftoff, slip_start, slip_stop, slip_reverse, apex, which `env.unwrapped.events()`
    lists in any case), `slip` (a foot slipped in the step), `duration` (the step's simulated
    time: `dt` is only its nominal length), `episode_step` and, on a fall, `termination_reason`.

    ## Starting State
    The apex of the gait's periodic orbit (found once with Newton's method on the apex return map;
    for the paper's gait ẋ ≈ 0.9311, θ̇_b ≈ 0.0022, z ≈ 1.0511, θ_b ≈ −0.1211, φ ≈ 2.5237) at x = 0,
    with uniform noise in [−reset_noise_scale, reset_noise_scale] added to z, θ_b, ẋ, ż and θ̇_b.
    `reset(options={"initial_state": {"z": …, "theta": …, "xd": …, "zd": …, "thd": …,
    "phase": …}})` starts from an exact state instead (x optional, default 0; legs whose rest
    foot is below ground start in stance), as the paper's region-of-attraction studies do.

    ## Episode End
    ### Termination
    The body falls: the COM height above the ground leaves `healthy_z_range`, |θ_b| exceeds
    `max_pitch`, a hip goes below the ground, or the state stops being finite
    (`info["termination_reason"]` says which).
    ### Truncation
    50 decisions by default (`max_episode_steps` of the registration; one half stride each, ≈ 25
    strides); with `decision="fixed", max_episode_steps=1000`, 1000 steps of 0.05 (50 time units).

    ## Arguments
    `gymnasium.make("HexRun-v2", **kwargs)` (generated from the settings table of `hexrun-env`):

    {arguments}

    ## Version History
    * v2 (`HexRun-v2`, hexrun 0.1.0): the latest. One decision per half stride (to the next apex,
      `decision="half_stride"`) and 50 decisions per episode are its registered settings, not its
      version: `gymnasium.make("HexRun-v2", decision="fixed", max_episode_steps=1000)` is the
      fixed-step mode (a new pattern every `control_dt` = 0.05, 50 time units). The version went
      up because 0.1.0's contact fixes (a touchdown or a pattern change that would make a stance
      leg pull lifts it off, a touch and go, and the change's actuator work is booked; an apex
      state takes ż ≤ 0; CHANGELOG, Fixed) changed every rollout of v0 and v1.
    * v1 (`HexRun-v1`): v0 with one decision per half stride and 50 decisions per episode.
    * v0 (`HexRun-v0`): the initial version, a new pattern every 0.05, 1000 steps per episode.

    The out-of-date ids stay registered with the settings they named, on today's engine
    (Gymnasium warns that they are out of date): `HexRun-v0` is `HexRun-v2` with
    `decision="fixed", max_episode_steps=1000`, `HexRun-v1` is `HexRun-v2`
    (`hexrun_gym.envs.OUT_OF_DATE_IDS`).
    """

    task = "flat"
