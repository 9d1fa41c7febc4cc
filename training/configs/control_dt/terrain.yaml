# The first setting tried: decisions every control_dt = 0.05 (decision: fixed, 1000 steps), gSDE
# exploration. Kept for comparison (docs/training.md); the task's default is ../terrain.yaml.
#   python -m training.train --config training/configs/control_dt/terrain.yaml
# Rough terrain: random ±25 % step-ups/downs every 1–3 h0 and random pushes (up to 1 m g for 0.1).
# Goal: survive and keep speed where the open-loop gait falls.
task: terrain
env_id: HexRunTerrain-v2
# Survival first: with the default weights (healthy 1, forward 1) PPO learns to run at v = 1.25
# and falls in 44 % of the episodes (the open-loop gait: 21 %); a fall costs too little against the
# speed gained. A larger healthy reward and a longer horizon (gamma 0.995) make falls expensive.
env_kwargs:
  decision: fixed
  max_episode_steps: 1000
  healthy_reward: 3.0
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
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
eval:
  freq: 250000
  episodes: 20
checkpoint_freq: 1000000
