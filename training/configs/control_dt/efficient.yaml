# The first setting tried: decisions every control_dt = 0.05 (decision: fixed, 1000 steps), gSDE
# exploration. Kept for comparison (docs/training.md); the task's default is ../efficient.yaml.
#   python -m training.train --config training/configs/control_dt/efficient.yaml
# Efficient running on flat ground: the paper gait's speed (0.902) at a lower cost of transport.
# HexRun-v2's reward (forward·v − ctrl_cost·P⁺ + healthy) is linear in v and P⁺ and the low-power
# frontier has an almost constant COT, so its optimum is bang-bang in speed (v ≈ 1.77 for
# ctrl_cost ≤ 3, v ≈ 0.82 above): no weights pin the speed. The flat task with a fixed target
# speed does: HexRunSpeed-v4 (flat ground) with v* = 0.902, no forward term, a narrow tracking
# term and a raised actuator cost. Env configuration only; the reward code is the env's.
task: efficient
env_id: HexRunSpeed-v4
env_kwargs:
  decision: fixed
  max_episode_steps: 1000
  tracking: speed
  command_interval: [0, 0]
  healthy_reward: 1.0
  target_speed_range: [0.902, 0.902]
  forward_reward_weight: 0.0
  tracking_reward_weight: 1.0
  tracking_sigma: 0.12
  ctrl_cost_weight: 3.0
algo: ppo
total_timesteps: 3000000
num_envs: 32
seed: 1
normalize: true
policy_kwargs:
  net_arch: [128, 128]
  log_std_init: -2.0
# Exploration: i.i.d. action noise makes the gait fall (a jump of phi0 or delta_l0 between two
# decisions can skip a touchdown): with std 0.08 on every component only ~5 % of the episodes
# survive 1000 steps. gSDE (state-dependent noise, resampled once per rollout) varies smoothly.
ppo:
  use_sde: true
  sde_sample_freq: -1
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
eval:
  freq: 250000
  episodes: 20
checkpoint_freq: 1000000
