"""PPO in CleanRL's style (one file, continuous actions) on hexrun's native vector env.

CleanRL's ``ppo_continuous_action.py`` was written for Gymnasium 0.29's vector envs; under
Gymnasium 1.x's autoreset modes it logs no episode and stores a junk transition at every reset.
This script follows its algorithm and handles Gymnasium's default autoreset mode,
``AutoresetMode.NEXT_STEP`` (the one Gymnasium's vector observation wrappers accept), explicitly:

- the step after an episode's end only resets that member (its action is ignored, its reward is
  0): that transition is stored but masked out of the loss;
- the observation returned at the end is the episode's last, so a time-out bootstraps from it
  and a fall does not; the advantage chain never crosses an end;
- episodes come from ``info["episode"]`` (Gymnasium 1.x's vector ``RecordEpisodeStatistics``),
  not from ``final_info`` (which NEXT_STEP does not fill).

Run from a clone, with torch installed:

    python examples/cleanrl_ppo.py --env-id HexRunTerrain-v2 --total-timesteps 200000

On small CPU machines torch's default thread count makes this many times slower (one
measurement: 60-76 steps/s with the default threads, about 2,050 with one): the script sets
``torch.set_num_threads(1)`` (``--torch-threads`` changes it).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode
from torch import nn
from torch.distributions.normal import Normal

import hexrun_gym  # noqa: F401  (registers the ids)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env-id", default="HexRun-v2")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--total-timesteps", type=int, default=100_000)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=256, help="steps per member and rollout")
    p.add_argument("--learning-rate", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--num-minibatches", type=int, default=8)
    p.add_argument("--update-epochs", type=int, default=10)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--torch-threads", type=int, default=1, help="torch.set_num_threads (1: fastest on small CPUs)")
    args = p.parse_args(argv)
    if args.total_timesteps < 1 or args.num_envs < 1 or args.num_steps < 1:
        p.error("--total-timesteps, --num-envs and --num-steps must be >= 1")
    return args


def make_envs(env_id: str, num_envs: int) -> gym.vector.VectorEnv:
    """The native batch (NEXT_STEP, Gymnasium's default) under CleanRL's wrappers, in their
    Gymnasium 1.x form."""
    envs = gym.make_vec(env_id, num_envs=num_envs, autoreset_mode=AutoresetMode.NEXT_STEP)
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    envs = gym.wrappers.vector.ClipAction(envs)
    envs = gym.wrappers.vector.NormalizeObservation(envs)
    # Gymnasium 1.x's TransformObservation takes the new observation space.
    box = envs.single_observation_space
    clipped = gym.spaces.Box(-10.0, 10.0, box.shape, box.dtype)
    return gym.wrappers.vector.TransformObservation(
        envs, lambda obs: np.clip(obs, -10.0, 10.0), single_observation_space=clipped
    )


def layer_init(layer: nn.Linear, std: float = np.sqrt(2), bias: float = 0.0) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, bias)
    return layer


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)), nn.Tanh(),
            layer_init(nn.Linear(64, 1), std=1.0),
        )  # fmt: skip
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)), nn.Tanh(),
            layer_init(nn.Linear(64, act_dim), std=0.01),
        )  # fmt: skip
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(
        self, x: torch.Tensor, action: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        mean = self.actor_mean(x)
        probs = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    torch.set_num_threads(args.torch_threads)
    torch.manual_seed(args.seed)
    envs = make_envs(args.env_id, args.num_envs)
    n, t_len = args.num_envs, args.num_steps
    obs_dim = envs.single_observation_space.shape[0]
    act_dim = envs.single_action_space.shape[0]
    agent = Agent(obs_dim, act_dim)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    obs = torch.zeros((t_len, n, obs_dim))
    actions = torch.zeros((t_len, n, act_dim))
    logprobs, rewards, values = (torch.zeros((t_len, n)) for _ in range(3))
    # terminated: no bootstrap; done (terminated or truncated): the advantage chain stops there;
    # valid: not a NEXT_STEP reset step (those are masked out of the loss).
    terminated, dones = torch.zeros((t_len, n)), torch.zeros((t_len, n))
    valid = torch.zeros((t_len, n), dtype=torch.bool)

    next_obs_np, _ = envs.reset(seed=args.seed)
    next_obs = torch.as_tensor(next_obs_np, dtype=torch.float32)
    prev_done = np.zeros(n, dtype=bool)  # the last step ended an episode: this one resets
    batch = n * t_len
    iterations = max(1, args.total_timesteps // batch)
    start, global_step = time.perf_counter(), 0
    for iteration in range(1, iterations + 1):
        finished: list[tuple[float, int]] = []
        for step in range(t_len):
            global_step += n
            obs[step] = next_obs
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
            actions[step], logprobs[step], values[step] = action, logprob, value.flatten()
            next_obs_np, reward, term, trunc, info = envs.step(action.numpy())
            valid[step] = torch.as_tensor(~prev_done)
            prev_done = term | trunc
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32)
            terminated[step] = torch.as_tensor(term, dtype=torch.float32)
            dones[step] = torch.as_tensor(prev_done, dtype=torch.float32)
            next_obs = torch.as_tensor(next_obs_np, dtype=torch.float32)
            if "episode" in info:
                for i in np.flatnonzero(info["_episode"]):
                    finished.append((float(info["episode"]["r"][i]), int(info["episode"]["l"][i])))

        with torch.no_grad():
            next_value = agent.get_value(next_obs).flatten()
            advantages = torch.zeros_like(rewards)
            lastgaelam = torch.zeros(n)
            for t in reversed(range(t_len)):
                # At an end, the next observation is the episode's last (NEXT_STEP): a time-out
                # bootstraps from it, a fall does not; the chain does not go on into the reset step.
                v_next = next_value if t == t_len - 1 else values[t + 1]
                delta = rewards[t] + args.gamma * v_next * (1.0 - terminated[t]) - values[t]
                lastgaelam = delta + args.gamma * args.gae_lambda * (1.0 - dones[t]) * lastgaelam
                advantages[t] = lastgaelam
            returns = advantages + values

        keep = valid.reshape(-1)
        b_obs, b_actions = obs.reshape(-1, obs_dim)[keep], actions.reshape(-1, act_dim)[keep]
        b_logprobs, b_advantages = logprobs.reshape(-1)[keep], advantages.reshape(-1)[keep]
        b_returns = returns.reshape(-1)[keep]
        size = len(b_obs)
        mb_size = max(1, size // args.num_minibatches)
        for _ in range(args.update_epochs):
            order = torch.randperm(size)
            for lo in range(0, size, mb_size):
                mb = order[lo : lo + mb_size]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(b_obs[mb], b_actions[mb])
                ratio = (newlogprob - b_logprobs[mb]).exp()
                adv = b_advantages[mb]
                if len(mb) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg_loss = torch.max(-adv * ratio, -adv * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((newvalue.flatten() - b_returns[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        sps = int(global_step / (time.perf_counter() - start))
        mean_return = np.mean([r for r, _ in finished]) if finished else float("nan")
        max_length = max((length for _, length in finished), default=0)
        print(
            f"iteration {iteration}/{iterations}: global_step={global_step} stored={batch} "
            f"masked_resets={batch - size} episodes={len(finished)} "
            f"mean_return={mean_return:.2f} max_length={max_length} value_loss={v_loss.item():.3f} SPS={sps}",
            flush=True,
        )
    envs.close()


if __name__ == "__main__":
    main()
