"""A lean batched PPO (CleanRL-style, torch) on the native batch, end to end: one ``VecEnv.step``
into Rust per decision for all members, the policy run once per decision on the whole batch, no
per-member Python. The policy learns a *residual on top of the best open-loop gait*: its action is
``clip(open_loop(obs) + π(obs), -1, 1)`` with ``open_loop`` the task's shipped CMA-ES result
(``hexrun_gym/data/open_loop/<task>.json``; ``residual: false`` learns on top of the paper gait, the
zero action), and π's mean starts near zero, so training starts from the best blind gait.

    python -m training.fast --task terrain                       # configs/fast.yaml's defaults
    python -m training.fast --task speed --total-timesteps 3000000 --set lr=1e-4

A run writes ``runs/fast-<task>-<stamp>/``: ``config.json`` (settings, seeds, versions, wall time),
``policy.npz`` (final: actor weights, observation statistics, the open-loop base; loadable with
:func:`hexrun_gym.eval.pretrained.load_file`), ``best_policy.npz`` (best periodic evaluation on the
evaluation seeds by the task's main metric), ``progress.csv``, ``evaluations.csv``.

The network is :class:`training.actor_critic.ActorCritic`: actor and critic in one flat buffer, one
batched matmul per layer, PPO's loss gradient written out by hand (no autograd graph).

With ``overlap_update`` (on in ``configs/fast.yaml``) each update runs while a thread collects the
next rollout with a frozen copy of the policy as it was before the update (one update of policy lag,
as in APPO); PPO's ratio is taken against the log-probabilities that copy sampled with. The env's
Rust threads (GIL released) and torch then work at once; the run stays bit-for-bit reproducible.

Seeds as in :mod:`training.train`: training member i is seeded ``seed·10000 + i``, the periodic
evaluation uses ``EVAL_SEED_BASE + k``; the held-out test seeds are never seen.
"""

from __future__ import annotations

import argparse
import copy
import csv
import datetime as _dt
import itertools
import json
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from training.train import EVAL_SEED_BASE, TEST_SEED_BASE, set_dotted, versions

#: The fast trainer's defaults (``configs/fast.yaml`` per task overrides).
CONFIG_PATH = Path(__file__).resolve().parent / "configs" / "fast.yaml"

DEFAULTS: dict[str, Any] = {
    "task": "terrain",
    "env_kwargs": {},  # on top of the task's (hexrun_gym.eval.tasks)
    "train_env_kwargs": {},  # on top of those, for the training members only (not the evaluations)
    "total_timesteps": 2_000_000,
    "num_envs": 256,
    "n_steps": 16,
    "epochs": 5,
    "minibatches": 4,
    "lr": 3e-4,
    "anneal_lr": True,
    "gamma": 0.98,
    "gae_lambda": 0.95,
    "clip": 0.2,
    "vf_coef": 0.5,
    "ent_coef": 0.0,
    "max_grad_norm": 0.5,
    "hidden": [64, 64],
    "log_std_init": -1.6,
    "residual": True,
    "norm_obs": True,
    "norm_reward": True,
    "seed": 1,
    "threads": 1,  # torch threads while collecting rollouts
    "update_threads": 1,  # torch threads in the update (the env is idle then)
    "pipeline_parts": 2,  # the batch in parts: one part's env step overlaps the policy on another
    "overlap_update": False,  # the update runs while the next rollout is collected (one-rollout policy lag)
    "fused_adam": False,  # torch's fused Adam step
    "switch_interval": None,  # sys.setswitchinterval while training, in s (None: Python's, 0.005)
    "eval": {"freq": 250_000, "episodes": 128},
    "runs_dir": "runs",
    "progress_bar": True,
}


def load_config(task: str) -> dict[str, Any]:
    """The defaults updated by ``configs/fast.yaml``'s ``common`` and ``<task>`` entries."""
    from hexrun_gym.eval.tasks import get

    get(task)
    cfg = copy.deepcopy(DEFAULTS)
    cfg["task"] = task
    if CONFIG_PATH.exists():
        data = yaml.safe_load(CONFIG_PATH.read_text()) or {}
        for part in (data.get("common") or {}, data.get(task) or {}):
            for k, v in part.items():
                if isinstance(v, Mapping) and isinstance(cfg.get(k), dict):
                    cfg[k] = {**cfg[k], **v}
                else:
                    cfg[k] = copy.deepcopy(v)
    return cfg


class RunningMeanStd:
    """Running mean and variance over batches (Chan's parallel update), float64; ``std`` is
    √(var + 1e-8), what the observations and returns are divided by."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.mean = np.zeros(shape)
        self.var = np.ones(shape)
        self.std = np.sqrt(self.var + 1e-8)
        self.count = 1e-4

    def update(self, x: np.ndarray) -> None:
        # x.mean(0) and x.var(0) without numpy's Python-level wrappers (the same operations, so
        # the same bits): the rollout calls this twice per env step.
        bn = x.shape[0]
        bm = np.add.reduce(x, axis=0) / bn
        dx = x - bm
        bv = np.add.reduce(dx * dx, axis=0) / bn
        delta, tot = bm - self.mean, self.count + bn
        self.mean = self.mean + delta * bn / tot
        self.var = (self.var * self.count + bv * bn + delta**2 * self.count * bn / tot) / tot
        self.std = np.sqrt(self.var + 1e-8)
        self.count = tot


def save_policy(
    path: Path,
    agent: Any,
    obs_rms: RunningMeanStd | None,
    cfg: Mapping[str, Any],
    base: Mapping[str, Any] | None,
    env_id: str,
    env_kwargs: Mapping[str, Any],
) -> None:
    """Writes the policy file read by :func:`hexrun_gym.eval.pretrained.load_file`."""
    meta = {
        "schema": "hexrun.policy/1",
        "task": cfg["task"],
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs),
        "activation": "tanh",
        "obs_clip": 10.0,
        "open_loop": dict(base) if base is not None else None,
        "config": dict(cfg),
    }
    arrays = agent.actor_arrays()
    if obs_rms is not None:
        arrays["obs_mean"] = obs_rms.mean.astype(np.float64)
        arrays["obs_var"] = obs_rms.var.astype(np.float64)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, meta=np.frombuffer(json.dumps(meta, default=str).encode(), np.uint8), **arrays)
    tmp.replace(path)


class NativeBatch:
    """``n`` members of a registered hexrun id in ``parts`` native batches (Rust; same-step
    autoreset: a finished member's row is already the next episode's first observation, its last
    one is in ``final``). Member i is seeded ``seed + i`` at the first reset, as in
    :class:`hexrun_gym.envs.sb3.HexRunSB3VecEnv`, whatever ``parts`` is. Each part's step releases the
    GIL, so one part can step in a thread while the policy runs on another."""

    def __init__(self, env_id: str, n: int, seed: int, parts: int = 1, **kwargs: Any) -> None:
        import importlib

        import gymnasium as gym

        import hexrun_gym  # noqa: F401  (registers the ids)
        from hexrun_gym import _hexrun

        if not 1 <= parts <= n:
            raise ValueError(f"parts = {parts}: allowed 1 ..= num_envs = {n}")
        spec = gym.spec(env_id)
        module, _, name = str(spec.entry_point).partition(":")
        cls = getattr(importlib.import_module(module), name)
        kwargs = {**spec.kwargs, **kwargs}  # the id's settings (as gymnasium.make), then the caller's
        max_steps = kwargs.pop("max_episode_steps", spec.max_episode_steps)
        config, _ = cls.split_kwargs(**kwargs)
        edges = np.linspace(0, n, parts + 1).astype(int)
        self.slices = [slice(int(lo), int(hi)) for lo, hi in itertools.pairwise(edges)]
        self.cores = [_hexrun.VecEnv(config, sl.stop - sl.start, "same_step", max_steps) for sl in self.slices]
        od, self.act_dim = self.cores[0].obs_dim, self.cores[0].act_dim
        self.obs_dim = od
        self.obs = [np.zeros((sl.stop - sl.start, od)) for sl in self.slices]
        self.final = [np.zeros((sl.stop - sl.start, od)) for sl in self.slices]
        self.scalars = [np.zeros((sl.stop - sl.start, _hexrun.SCALAR_FIELDS)) for sl in self.slices]
        self.seed = int(seed)

    def reset(self) -> None:
        for core, sl, o, s in zip(self.cores, self.slices, self.obs, self.scalars):
            core.reset(o, s, [self.seed + i for i in range(sl.start, sl.stop)], None)

    def step(self, part: int, actions: np.ndarray) -> None:
        """Steps part ``part`` (its ``obs``, ``scalars`` and ``final`` are written in place)."""
        self.cores[part].step(actions, self.obs[part], self.scalars[part], self.final[part])


def train(cfg: dict[str, Any], out: str | Path | None = None) -> Path:
    """Trains with ``cfg`` (see :data:`DEFAULTS`); returns the run directory."""
    # The rollout's thread, the env step's and the update's take turns at the GIL (the env step
    # and torch's ops release it); a shorter switch interval hands it on sooner to the one waiting.
    switch = cfg.get("switch_interval")
    before = sys.getswitchinterval()
    if switch:
        sys.setswitchinterval(float(switch))
    try:
        return _train(cfg, out)
    finally:
        sys.setswitchinterval(before)


def _train(cfg: dict[str, Any], out: str | Path | None) -> Path:
    from concurrent.futures import Future, ThreadPoolExecutor

    import torch

    from hexrun_gym.eval import open_loop, pretrained
    from hexrun_gym.eval.tasks import get
    from training.actor_critic import LOG_SQRT_2PI, ActorCritic, Minibatch, ppo_loss_grad

    cfg = copy.deepcopy(cfg)
    task = get(cfg["task"])
    env_id = task.env_id
    env_kwargs = {**task.env_kwargs, **dict(cfg.get("env_kwargs") or {})}
    rollout_threads = max(1, int(cfg["threads"]))
    update_threads = max(1, int(cfg.get("update_threads") or rollout_threads))
    torch.set_num_threads(rollout_threads)
    seed = int(cfg["seed"])
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(out) if out else Path(cfg["runs_dir"]) / f"fast-{task.name}-{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)

    n, t_steps = int(cfg["num_envs"]), int(cfg["n_steps"])
    parts = int(cfg.get("pipeline_parts") or 1)
    train_kwargs = {**env_kwargs, **dict(cfg.get("train_env_kwargs") or {})}
    env = NativeBatch(env_id, n, seed * 10_000, parts, **train_kwargs)
    obs_dim, act_dim = env.obs_dim, env.act_dim
    base_doc = open_loop.load(task.name).doc if cfg["residual"] else None
    base = open_loop.OpenLoopPolicy(base_doc) if base_doc is not None else None

    agent = ActorCritic(obs_dim, act_dim, cfg["hidden"], cfg["log_std_init"])
    # One tensor: the actor's and the critic's weights side by side (training.actor_critic).
    opt = torch.optim.Adam([agent.flat], lr=float(cfg["lr"]), eps=1e-5, fused=bool(cfg.get("fused_adam")))
    obs_rms = RunningMeanStd((obs_dim,)) if cfg["norm_obs"] else None
    ret_rms = RunningMeanStd(()) if cfg["norm_reward"] else None
    disc_ret = np.zeros(n)
    gamma, lam = float(cfg["gamma"]), float(cfg["gae_lambda"])

    def norm(o: np.ndarray) -> np.ndarray:
        if obs_rms is None:
            return o.astype(np.float32)
        return np.clip((o - obs_rms.mean) / obs_rms.std, -10, 10).astype(np.float32)

    # A rollout's samples in one tensor, a row per (step, member): the normalised observation, the
    # action, its log-probability, then (filled by the update) the advantage and the return target;
    # an epoch's shuffle is then one gather, and its minibatches are views.
    c_act, c_logp, c_adv, c_ret = obs_dim, obs_dim + act_dim, obs_dim + act_dim + 1, obs_dim + act_dim + 2
    width = obs_dim + act_dim + 3

    def buffers() -> dict[str, Any]:
        buf: dict[str, Any] = {
            "sample": torch.zeros((t_steps, n, width)),
            "rew": torch.zeros((t_steps, n)),
            "done": torch.zeros((t_steps, n)),
            "val": torch.zeros((t_steps, n)),
            "next_val": torch.zeros(n),
        }
        # numpy views of the same memory, for the rollout's writes
        buf.update({f"{k}_np": buf[k].numpy() for k in ("sample", "rew", "done")})
        return buf

    overlap = bool(cfg.get("overlap_update"))
    # With the update overlapping the next rollout, that rollout fills the other buffer set.
    bufs = [buffers(), buffers()] if overlap else [buffers()]

    updates = max(1, int(cfg["total_timesteps"]) // (n * t_steps))
    batch = n * t_steps
    mb = batch // int(cfg["minibatches"])
    eval_freq, eval_eps = int(cfg["eval"]["freq"]), int(cfg["eval"]["episodes"])
    eval_seeds = [EVAL_SEED_BASE + k for k in range(eval_eps)]
    best_score, next_eval = -np.inf, eval_freq
    evals: list[dict[str, float]] = []
    progress: list[dict[str, float]] = []
    sign = 1.0 if task.higher_is_better else -1.0

    def evaluate_now(step: int) -> None:
        nonlocal best_score
        from hexrun_gym.eval.evaluate import batch_rollout

        pol = pretrained.Policy(
            _meta_dict(cfg, env_id, env_kwargs, base_doc),
            agent.actor_arrays(),
            None if obs_rms is None else (obs_rms.mean.copy(), obs_rms.var.copy()),
        )
        r = batch_rollout(pol.act, env_id, eval_seeds, env_kwargs)
        row = {"timesteps": float(step), "wall_time": time.time() - t0}
        for k, v in r.items():
            # The survived flags' mean is the survival, the name of evaluate()'s metric.
            row["survival" if k == "survived" else k] = float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
        evals.append(row)
        _write_csv(run_dir / "evaluations.csv", evals)
        score = sign * row[task.metric] if np.isfinite(row[task.metric]) else -np.inf
        if score >= best_score:
            best_score = score
            save_policy(run_dir / "best_policy.npz", agent, obs_rms, cfg, base_doc, env_id, env_kwargs)

    meta: dict[str, Any] = {
        "config": cfg,
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "train_env_kwargs": train_kwargs,
        "versions": versions(),
        "seeds": {
            "train_members": f"{seed * 10_000} + i, i < {n}",
            "eval": f"{EVAL_SEED_BASE} + k, k < {eval_eps}",
            "test_base": TEST_SEED_BASE,
        },
        "command": " ".join([Path(sys.executable).name, "-m", "training.fast", *sys.argv[1:]]),
        "started": stamp,
    }
    (run_dir / "config.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    print(
        f"fast PPO on {env_id} {env_kwargs or ''} for {updates * batch:,} steps ({n} envs × {t_steps}, "
        f"residual on {'the best open-loop gait' if base else 'the zero action'}"
        f"{'; each update overlapping the next rollout' if overlap else ''}); run dir {run_dir}",
        flush=True,
    )

    bar: Any = None
    if cfg["progress_bar"]:
        from tqdm import tqdm

        bar = tqdm(total=updates * batch, unit="step", unit_scale=True, leave=False, desc=f"fast {task.name}")
    env.reset()
    if obs_rms is not None:
        obs_rms.update(np.concatenate(env.obs))
    t0 = time.time()
    ep_ret, ep_len = np.zeros(n), np.zeros(n)
    done_returns: list[float] = []
    done_falls: list[float] = []
    done_lengths: list[float] = []
    step = 0
    # One worker: the parts' env steps run one after another, each overlapping the policy's work on
    # the other parts (the step releases the GIL; the batch inside it runs on rayon's threads). With
    # one part the rollout's thread steps the batch itself: there is nothing to overlap it with.
    pool = ThreadPoolExecutor(max_workers=1) if parts > 1 else None
    # With overlap_update, a second worker runs the next rollout while the update runs here.
    rollout_pool = ThreadPoolExecutor(max_workers=1) if overlap else None
    pending: list[Future[None] | None] = [None] * parts
    # Each part's actions, read by its env step until collect() has waited for it.
    actions = [np.zeros((sl.stop - sl.start, act_dim), np.float32) for sl in env.slices]
    t_wait = t_update = t_rollout_wait = 0.0
    stepped: Future[None] = Future()
    stepped.set_result(None)

    def act(net: ActorCritic, std: torch.Tensor, logp0: torch.Tensor, buf: Mapping[str, Any], p: int, t: int) -> None:
        """Samples part p's actions at rollout step t with ``net`` (``std`` = exp(log σ), ``logp0`` =
        Σ log σ + A·log √(2π)) and starts its env step."""
        nonlocal t_wait
        sl = env.slices[p]
        buf["sample_np"][t, sl, :obs_dim] = norm(env.obs[p])
        row = buf["sample"][t, sl]
        mean, val, _ = net.forward(row[:, :obs_dim])
        noise = torch.randn(mean.shape)
        a = row[:, c_act:c_logp]
        torch.addcmul(mean, std, noise, out=a)
        # log N(a; μ, σ) with (a − μ)/σ = the noise
        row[:, c_logp] = noise.square_().sum(-1).mul_(-0.5).sub_(logp0)
        buf["val"][t, sl] = val
        out = actions[p]
        if base is not None:
            np.add(buf["sample_np"][t, sl, c_act:c_logp], base.act(env.obs[p]), out=out)
        else:
            out[...] = buf["sample_np"][t, sl, c_act:c_logp]
        np.clip(out, -1.0, 1.0, out=out)
        if pool is not None:
            pending[p] = pool.submit(env.step, p, out)
        else:
            tw = time.perf_counter()
            env.step(p, out)
            t_wait += time.perf_counter() - tw
            pending[p] = stepped

    def collect(net: Any, buf: Mapping[str, Any], p: int, t: int) -> None:
        """Waits for part p's env step of rollout step t and books its rewards and ends."""
        nonlocal disc_ret, t_wait
        fut = pending[p]
        assert fut is not None
        tw = time.perf_counter()
        fut.result()
        t_wait += time.perf_counter() - tw
        pending[p] = None
        sl = env.slices[p]
        sc = env.scalars[p]
        rew = sc[:, 0].copy()
        term, dones = sc[:, 1] != 0.0, sc[:, 1:3].any(axis=1)
        ep_ret[sl] += rew
        ep_len[sl] += 1
        r = rew
        ended = np.flatnonzero(dones)
        if ended.size:
            g = ended + sl.start
            done_returns.extend(ep_ret[g].tolist())
            done_lengths.extend(ep_len[g].tolist())
            fell = term[ended]
            done_falls.extend(fell.astype(float).tolist())
            ep_ret[g] = 0.0
            ep_len[g] = 0
            timeouts = ended[~fell]
            if timeouts.size:
                # A time-out is not a fall: bootstrap from the final observation's value (the
                # critic is in normalised-return units, hence the scale).
                v_final = net.value(torch.from_numpy(norm(env.final[p][timeouts]))).numpy()
                scale = ret_rms.std if ret_rms is not None else 1.0
                r = rew.copy()
                r[timeouts] += gamma * v_final * scale
        if ret_rms is not None:
            d = disc_ret[sl] * gamma + rew
            ret_rms.update(d)
            d[dones] = 0.0
            disc_ret[sl] = d
            r = np.clip(r / ret_rms.std, -10, 10)
        buf["rew_np"][t, sl] = r
        buf["done_np"][t, sl] = dones
        if obs_rms is not None:
            obs_rms.update(env.obs[p])

    def rollout(net: ActorCritic, buf: dict[str, Any]) -> None:
        """One rollout of ``t_steps`` decisions with the behaviour policy ``net`` into ``buf``."""
        std = net.log_std.exp()
        logp0 = net.log_std.sum() + act_dim * LOG_SQRT_2PI
        for t in range(t_steps):
            for p in range(parts):
                if pending[p] is not None:
                    collect(net, buf, p, t - 1)
                act(net, std, logp0, buf, p, t)
        for p in range(parts):
            collect(net, buf, p, t_steps - 1)
        buf["next_val"] = net.forward(torch.from_numpy(norm(np.concatenate(env.obs))))[1]

    def behaviour() -> ActorCritic:
        """The policy the next rollout samples with: the agent itself, or (overlapping the update)
        a frozen copy of it; PPO's ratio is then taken against the copy's log-probabilities."""
        return agent.frozen() if overlap else agent

    epochs, clip, vf_coef = int(cfg["epochs"]), float(cfg["clip"]), float(cfg["vf_coef"])
    ent_coef, max_grad_norm = float(cfg["ent_coef"]), float(cfg["max_grad_norm"])
    rollout(agent, bufs[0])
    for upd in range(updates):
        buf = bufs[upd % len(bufs)]
        step += batch
        next_rollout: Future[None] | None = None
        if rollout_pool is not None and upd + 1 < updates:
            next_rollout = rollout_pool.submit(rollout, behaviour(), bufs[(upd + 1) % len(bufs)])
        if cfg["anneal_lr"]:
            opt.param_groups[0]["lr"] = float(cfg["lr"]) * (1.0 - upd / updates)
        tu = time.perf_counter()
        # GAE(λ); done[t] marks that the episode ended at step t (the next obs is a new episode's).
        with torch.no_grad():
            adv = torch.zeros((t_steps, n))
            last = torch.zeros(n)
            for t in reversed(range(t_steps)):
                nv = buf["next_val"] if t == t_steps - 1 else buf["val"][t + 1]
                nonterm = 1.0 - buf["done"][t]
                delta = buf["rew"][t] + gamma * nv * nonterm - buf["val"][t]
                last = delta + gamma * lam * nonterm * last
                adv[t] = last
            ret = adv + buf["val"]
        samples = buf["sample"].view(batch, width)
        samples[:, c_adv] = adv.reshape(batch)
        samples[:, c_ret] = ret.reshape(batch)
        if update_threads != rollout_threads and not overlap:
            torch.set_num_threads(update_threads)
        n_clipped = torch.zeros((), dtype=torch.int64)
        for _ in range(epochs):
            # One gather per epoch; the minibatches are slices (views) of it.
            e = samples.index_select(0, torch.from_numpy(rng.permutation(batch)))
            for s in range(0, batch, mb):
                m = e[s : s + mb]
                part = Minibatch(m[:, :obs_dim], m[:, c_act:c_logp], m[:, c_logp], m[:, c_adv], m[:, c_ret])
                _, vloss, clipped = ppo_loss_grad(agent, part, clip, vf_coef, ent_coef)
                agent.clip_grad_norm_(max_grad_norm)
                opt.step()
                n_clipped += clipped
        clipfrac = float(n_clipped) / max(1, epochs * batch)
        if update_threads != rollout_threads and not overlap:
            torch.set_num_threads(rollout_threads)
        t_update += time.perf_counter() - tu
        if next_rollout is not None:
            tw = time.perf_counter()
            next_rollout.result()
            t_rollout_wait += time.perf_counter() - tw
        recent = done_returns[-200:]
        progress.append(
            {
                "timesteps": float(step),
                "wall_time": time.time() - t0,
                "env_wait_time": t_wait,
                "update_time": t_update,
                "rollout_wait_time": t_rollout_wait,
                "episode_return": float(np.mean(recent)) if recent else float("nan"),
                "episode_length": float(np.mean(done_lengths[-200:])) if done_lengths else float("nan"),
                "fall_rate": float(np.mean(done_falls[-200:])) if done_falls else float("nan"),
                "std": float(agent.log_std.exp().mean()),
                "clipfrac": clipfrac,
                "value_loss": float(vloss) if epochs else float("nan"),
            }
        )
        if bar is not None:
            bar.update(batch)
            bar.set_postfix(ret=f"{progress[-1]['episode_return']:.1f}", fall=f"{progress[-1]['fall_rate']:.3f}")
        if eval_freq > 0 and step >= next_eval:
            next_eval += eval_freq
            evaluate_now(step)
        if not overlap and upd + 1 < updates:
            rollout(agent, buf)
    wall = time.time() - t0
    if pool is not None:
        pool.shutdown()
    if rollout_pool is not None:
        rollout_pool.shutdown()
    if bar is not None:
        bar.close()
    _write_csv(run_dir / "progress.csv", progress)
    if eval_freq > 0:
        evaluate_now(step)
    save_policy(run_dir / "policy.npz", agent, obs_rms, cfg, base_doc, env_id, env_kwargs)
    meta.update(
        {
            "wall_time_s": round(wall, 1),
            "timesteps": step,
            "steps_per_s": round(step / wall, 1),
            "env_wait_time_s": round(t_wait, 1),
            "update_time_s": round(t_update, 1),
            "rollout_wait_time_s": round(t_rollout_wait, 1),
        }
    )
    (run_dir / "config.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    print(
        f"done: {step:,} steps in {wall:.0f} s ({step / wall:,.0f} steps/s; waiting for the env "
        f"{100 * t_wait / wall:.0f} %, update {100 * t_update / wall:.0f} %); saved {run_dir / 'policy.npz'}",
        flush=True,
    )
    return run_dir


def _meta_dict(
    cfg: Mapping[str, Any], env_id: str, env_kwargs: Mapping[str, Any], base: Mapping[str, Any] | None
) -> dict[str, Any]:
    return {
        "task": cfg["task"],
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs),
        "activation": "tanh",
        "obs_clip": 10.0,
        "open_loop": None if base is None else dict(base),
    }


def _write_csv(path: Path, rows: Sequence[Mapping[str, float]]) -> None:
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m training.fast", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--task", default="terrain", choices=["terrain", "speed", "efficient"])
    p.add_argument("--total-timesteps", type=int)
    p.add_argument("--num-envs", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--out", help="exact run directory (default runs/fast-<task>-<timestamp>)")
    p.add_argument("--no-residual", action="store_true", help="learn on top of the zero action (the paper gait)")
    p.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting, e.g. lr=1e-4, eval.freq=0 or env_kwargs.tracking_sigma=0.05",
    )


def config_from_args(args: argparse.Namespace) -> dict[str, Any]:
    cfg = load_config(args.task)
    for key, val in (
        ("total_timesteps", args.total_timesteps),
        ("num_envs", args.num_envs),
        ("seed", args.seed),
        ("progress_bar", args.progress_bar),
    ):
        if val is not None:
            cfg[key] = val
    if args.no_residual:
        cfg["residual"] = False
    for s in args.set:
        set_dotted(cfg, s)
    return cfg


def main(argv: Sequence[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    train(config_from_args(args), args.out)


Policy = Callable[[np.ndarray], np.ndarray]

if __name__ == "__main__":
    main()
