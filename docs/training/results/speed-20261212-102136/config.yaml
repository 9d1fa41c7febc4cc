config:
  task: speed
  env_id: HexRunSpeed-v0
  env_kwargs:
    forward_reward_weight: 0.0
    decision: half_stride
    max_episode_steps: 50
  algo: sac
  total_timesteps: 300000
  num_envs: 32
  seed: 1
  device: auto
  threads: 1
  normalize: true
  policy_kwargs:
    net_arch:
    - 128
    - 128
    log_std_init: -1.6
  ppo:
    n_steps: 128
    batch_size: 1024
    n_epochs: 10
    learning_rate: 0.0003
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
  sac:
    learning_rate: 0.0003
    buffer_size: 1000000
    learning_starts: 10000
    batch_size: 256
    tau: 0.005
    gamma: 0.99
    train_freq: 1
    gradient_steps: 4
  eval:
    freq: 100000
    episodes: 20
    max_episode_steps: null
  checkpoint_freq: 500000
  runs_dir: runs
  progress_bar: false
seeds:
  train: 1
  train_members: 10000 + i, i < 32
  eval: 500000 + k, k < 20
  test_base: 1000000
device: cpu
versions:
  git_commit: 8073d19
  extension_built: '2026-12-12T10:05:57'
  python: 3.11.7
  hexrun_gym: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.15.0+cu132
  gymnasium: 1.4.0
  numpy: 2.4.6
command: python -m training.train --task speed --algo sac --total-timesteps 300000
  --no-progress-bar
started: 20261212-102136
wall_time_s: 241.2
timesteps: 300000
steps_per_s: 1243.8
