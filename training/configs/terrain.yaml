# Rough terrain: random ±25 % step-ups/downs every 1–3 h0 and random pushes (up to 1 m g for 0.1).
# Goal: survive and keep speed where the open-loop gait falls.
task: terrain
env_id: HexRunTerrain-v0
env_kwargs: {}
algo: ppo
total_timesteps: 2000000
num_envs: 32
seed: 1
normalize: true
policy_kwargs:
  net_arch: [128, 128]
  log_std_init: -1.0
ppo:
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
  freq: 100000
  episodes: 20
checkpoint_freq: 500000
