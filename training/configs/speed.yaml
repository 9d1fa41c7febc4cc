# Speed tracking with changing targets (HexRunSpeed-v4): a target speed v* in (0.6, 1.2), a new one
# every 8 to 16 decisions; the observation shows v*, the distance lag since it came in force and its
# age, and the reward is v* - |v - v*| per decision (no healthy reward, no actuator cost), so the
# return is the sum of the targets less 50 times the episode's tracking error (docs/training.md).
# The shipped policy is trained by the fast trainer (configs/fast.yaml, speed); this is the
# stable-baselines3 path's configuration of the same task.
# Decisions once per half stride (decision: half_stride): each step runs to the next apex, so an
# episode of 50 steps lasts about as long as 1000 steps of 0.05 (decision: fixed) (25 strides). The
# feedforward pattern then changes once per half stride instead of 20 times: i.i.d. action noise of
# std 0.1 costs 4 % of the flat episodes instead of 37 %, and the credit for a fall is 10 decisions
# away instead of 200.
task: speed
# The env (id and settings) is the task's: hexrun_gym.eval.tasks.TASKS["speed"] (HexRunSpeed-v4).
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
