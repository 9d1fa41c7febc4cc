# Efficient running on flat ground: the paper gait's speed (0.902) at a lower cost of transport.
# HexRun-v2's reward (forward·v − ctrl_cost·P⁺ + healthy) is linear in v and P⁺ and the low-power
# frontier has an almost constant COT, so its optimum is bang-bang in speed (v ≈ 1.77 for
# ctrl_cost ≤ 3, v ≈ 0.82 above): no weights pin the speed. The flat task with a fixed target
# speed does: HexRunSpeed-v4 (flat ground) with v* = 0.902, no forward term, a narrow tracking
# term and a raised actuator cost. Env configuration only; the reward code is the env's.
# Decisions once per half stride (decision: half_stride): each step runs to the next apex, so an
# episode of 50 steps lasts about as long as 1000 steps of 0.05 (decision: fixed) (25 strides). The
# feedforward pattern then changes once per half stride instead of 20 times: i.i.d. action noise of
# std 0.1 costs 4 % of the flat episodes instead of 37 %, and the credit for a fall is 10 decisions
# away instead of 200.
task: efficient
# The env (id and settings) is the task's: hexrun_gym.eval.tasks.TASKS["efficient"] (HexRunSpeed-v4, tracking: speed).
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
