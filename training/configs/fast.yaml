# The fast trainer (python -m training.fast): a lean batched PPO on the native batch, learning a
# residual on top of the task's best open-loop gait (hexrun_gym/data/open_loop/<task>.json).
# `common` applies to every task, then the task's own entry. The env is the task's
# (hexrun_gym.eval.tasks: the latest ids, half-stride decisions, 50 per episode); env_kwargs add to it.
common:
  num_envs: 256
  n_steps: 16
  epochs: 5
  minibatches: 4
  lr: 0.0003
  gamma: 0.98
  gae_lambda: 0.95
  hidden: [64, 64]
  log_std_init: -1.6
  # The update runs while the next rollout is collected (its policy one update behind, PPO's ratio
  # taken against the log-probabilities it sampled with), with torch's fused Adam step.
  overlap_update: true
  fused_adam: true
  # Python's GIL switch interval while training (s): the rollout, the env step and the update hand
  # the GIL to each other sooner than with the default 5 ms (~10 % more steps/s, measured).
  switch_interval: 0.0002
terrain:
  total_timesteps: 6000000
  # Across the terrain ladder (hexrun_gym.eval.tasks: steps up to ±0.25 … ±0.95 h0, decisions at
  # touchdowns): a member moves up a level when its episode succeeds, down when it fails, its next
  # episode at the new level (training/curriculum.py). A residual on the paper gait (the zero
  # action): the constant gaits tuned per level differ from level to level.
  residual: false
  # The training members' healthy reward per control_dt (the evaluations keep the id's 3): with 3
  # the policy bought survival with speed and ran at the success bound (mean speed 0.58-0.62, its
  # success swinging between 0.33 and 0.61 over the last 6 M of 14 M steps); with 1 it runs at 0.78.
  train_env_kwargs:
    healthy_reward: 1.0
  # Every level scored every 1 M steps on 64 evaluation seeds (each evaluation runs 8 × 64
  # episodes; every 250 k steps on 128 they took 40 % of make run's training time).
  eval:
    freq: 1000000
    episodes: 64
  curriculum:
    start: spread
speed:
  total_timesteps: 2000000
efficient:
  total_timesteps: 2000000
