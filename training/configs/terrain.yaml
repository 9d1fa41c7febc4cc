# Rough terrain: random ±25 % step-ups/downs every 1–3 h0 and random pushes (up to 1 m g for 0.1).
# Goal: survive and keep speed where the open-loop gait falls. A larger healthy reward (3 per step)
# makes a fall cost more than the speed a riskier gait gains (with 1, PPO runs at 1.25 and falls more).
# Decisions once per half stride (decision: half_stride): each step runs to the next apex, so an
# episode of 50 steps lasts about as long as 1000 steps of 0.05 (decision: fixed) (25 strides). The
# feedforward pattern then changes once per half stride instead of 20 times: i.i.d. action noise of
# std 0.1 costs 4 % of the flat episodes instead of 37 %, and the credit for a fall is 10 decisions
# away instead of 200.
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
