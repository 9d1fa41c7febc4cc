# The first setting tried: decisions every control_dt = 0.05 (decision: fixed, 1000 steps), gSDE
# exploration. Kept for comparison (docs/training.md); the task's default is ../speed.yaml.
#   python -m training.train --config training/configs/control_dt/speed.yaml
# Speed tracking: a target speed v* in (0.6, 1.2) per episode, in the observation; the reward
# adds exp(-((v - v*)/0.25)^2). Goal: run at v* (the open-loop gait runs at ~0.9 whatever v* is).
task: speed
env_id: HexRunSpeed-v4
# No forward term: with it (weight 1) the optimum sits above v*, since the forward reward's slope
# competes with the tracking term's.
env_kwargs:
  decision: fixed
  max_episode_steps: 1000
  tracking: speed
  # One target per episode, the common reward terms at their defaults (HexRunSpeed-v3's).
  command_interval: [0, 0]
  healthy_reward: 1.0
  ctrl_cost_weight: 0.5
  forward_reward_weight: 0.0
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
