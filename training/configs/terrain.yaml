# Rough terrain: random ±25 % step-ups/downs every 1–3 h0 and random pushes (up to 1 m g for 0.1).
# Goal: survive the 50 time units at a mean speed >= 0.6 where the open-loop gait falls.
# Decisions at events (the task's TERRAIN_TOUCHDOWN): each step runs to the next touchdown of either
# tripod or the next apex, about 4 decisions per time unit, rewarded per unit of time. The
# feedforward pattern then changes a few times per stride instead of 20 times (decision: fixed):
# i.i.d. action noise costs far fewer falls, and the credit for a fall is tens of decisions away
# instead of hundreds.
task: terrain
# The env (id and settings) is the task's: hexrun_gym.eval.tasks.TASKS["terrain"] (HexRunTerrain-v2).
algo: ppo
total_timesteps: 1500000
num_envs: 32
seed: 1
normalize: true
policy_kwargs:
  net_arch: [128, 128]
  log_std_init: -1.6
ppo: {n_steps: 128, batch_size: 1024, n_epochs: 10, learning_rate: 0.0003, gamma: 0.98,
  gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, max_grad_norm: 0.5}
eval: {freq: 100000, episodes: 20}
checkpoint_freq: 500000
