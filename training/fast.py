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
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from training.train import EVAL_SEED_BASE, TEST_SEED_BASE, set_dotted, versions

if TYPE_CHECKING:
    from concurrent.futures import Future

    import torch

    from hexrun_gym.eval.tasks import Task
    from training.actor_critic import ActorCritic
    from training.curriculum import LevelCurriculum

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
    "eval": {"freq": 250_000, "episodes": 128},  # episodes per ladder level with a curriculum
    "curriculum": None,  # the terrain ladder's curriculum (training.curriculum.DEFAULTS); None: none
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
    GIL, so one part can step in a thread while the policy runs on another.

    Terrain task: a member's level (its ``max_step_height`` and ``max_level``) is set at a reset
    (:meth:`reset`'s ``terrain``, :meth:`relevel`), as the vector env's
    ``reset(options={"terrain": ...})``; the batch's own settings bound the levels' ``max_level``."""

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
        kw = {**spec.kwargs, **kwargs}  # the id's settings (as gymnasium.make), then the caller's
        max_steps = kw.pop("max_episode_steps", spec.max_episode_steps)
        config, _ = cls.split_kwargs(**kw)
        self.n = n
        edges = np.linspace(0, n, parts + 1).astype(int)
        self.slices = [slice(int(lo), int(hi)) for lo, hi in itertools.pairwise(edges)]
        self.cores = [_hexrun.VecEnv(config, sl.stop - sl.start, "same_step", max_steps) for sl in self.slices]
        od, self.act_dim = self.cores[0].obs_dim, self.cores[0].act_dim
        self.obs_dim = od
        self.obs = [np.zeros((sl.stop - sl.start, od)) for sl in self.slices]
        self.final = [np.zeros((sl.stop - sl.start, od)) for sl in self.slices]
        self.scalars = [np.zeros((sl.stop - sl.start, _hexrun.SCALAR_FIELDS)) for sl in self.slices]
        self.seed = int(seed)

    def reset(self, terrain: Sequence[tuple[float, float]] | None = None) -> None:
        """Resets every member, member i seeded ``seed + i``; with ``terrain``, member i at the
        level ``terrain[i]`` = (max_step_height, max_level)."""
        for core, sl, o, s in zip(self.cores, self.slices, self.obs, self.scalars):
            seeds: list[int | None] = [self.seed + i for i in range(sl.start, sl.stop)]
            core.reset(o, s, seeds, None, None if terrain is None else list(terrain[sl]))

    def relevel(self, part: int, rows: np.ndarray, terrain: Sequence[tuple[float, float]]) -> None:
        """Resets the members ``rows`` (indices within part ``part``) at the levels ``terrain``
        (one pair each); their generators go on (no reseeding), the other members are untouched."""
        sl = self.slices[part]
        mask = np.zeros(sl.stop - sl.start, bool)
        mask[rows] = True
        per: list[tuple[float, float] | None] = [None] * (sl.stop - sl.start)
        for r, t in zip(rows.tolist(), terrain):
            per[r] = t
        self.cores[part].reset(self.obs[part], self.scalars[part], None, mask.tolist(), per)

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
    import torch

    from hexrun_gym.eval import open_loop

    s = _Settings.from_config(cfg, out)
    torch.set_num_threads(s.rollout_threads)
    torch.manual_seed(s.seed)
    rng = np.random.default_rng(s.seed)
    s.run_dir.mkdir(parents=True, exist_ok=True)
    cur = None
    if s.curriculum is not None:
        from training.curriculum import LevelCurriculum

        cur = LevelCurriculum.start(s.n, s.curriculum["levels"], s.curriculum["start"])
        # The batch is built at the top level, whose ground levels bound every level's.
        top = s.task.level_kwargs(cur.levels[-1])
        env = NativeBatch(s.env_id, s.n, s.seed * 10_000, s.parts, **{**s.train_kwargs, **top})
    else:
        env = NativeBatch(s.env_id, s.n, s.seed * 10_000, s.parts, **s.train_kwargs)
    base_doc = open_loop.load(s.task.name).doc if s.cfg["residual"] else None
    base = open_loop.OpenLoopPolicy(base_doc) if base_doc is not None else None
    learner = _Learner.create(s, env.obs_dim, env.act_dim)
    layout = SampleLayout(env.obs_dim, env.act_dim)
    # With the update overlapping the next rollout, that rollout fills the other buffer set.
    bufs = [layout.buffers(s.t_steps, s.n) for _ in range(2 if s.overlap else 1)]
    meta = _run_meta(s)
    (s.run_dir / "config.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    print(
        f"fast PPO on {s.env_id} {s.env_kwargs or ''} for {s.updates * s.batch:,} steps ({s.n} envs × {s.t_steps}, "
        f"residual on {'the best open-loop gait' if base else 'the zero action'}"
        f"{'; each update overlapping the next rollout' if s.overlap else ''}); run dir {s.run_dir}",
        flush=True,
    )
    bar = _progress_bar(s)
    env.reset(None if cur is None else _level_pairs(s, cur.heights()))
    if learner.obs_rms is not None:
        learner.obs_rms.update(np.concatenate(env.obs))
    t0 = time.time()
    rollouts = _Rollouts(s, env, layout, base, learner, cur)
    evaluator = _Evaluator(s, learner, base_doc, t0)
    step = _update_loop(s, learner, layout, rollouts, evaluator, bufs, rng, bar, t0)
    wall = time.time() - t0
    rollouts.shutdown()
    if bar is not None:
        bar.close()
    _write_csv(s.run_dir / "progress.csv", evaluator.progress)
    if s.eval_freq > 0:
        evaluator.evaluate(step)
    save_policy(s.run_dir / "policy.npz", learner.agent, learner.obs_rms, s.cfg, base_doc, s.env_id, s.env_kwargs)
    _finish(s, meta, rollouts.timers, step, wall)
    return s.run_dir


@dataclass(frozen=True)
class _Settings:
    """A run's settings, read once from its configuration (a deep copy of it)."""

    cfg: dict[str, Any]
    task: Task
    env_id: str
    env_kwargs: dict[str, Any]
    train_kwargs: dict[str, Any]
    seed: int
    rollout_threads: int
    update_threads: int
    stamp: str
    run_dir: Path
    n: int
    t_steps: int
    parts: int
    overlap: bool
    gamma: float
    lam: float
    updates: int
    batch: int
    mb: int
    eval_freq: int
    eval_eps: int
    epochs: int
    clip: float
    vf_coef: float
    ent_coef: float
    max_grad_norm: float
    curriculum: dict[str, Any] | None

    @staticmethod
    def from_config(cfg: dict[str, Any], out: str | Path | None) -> _Settings:
        from hexrun_gym.eval.tasks import get
        from training.curriculum import settings as curriculum_settings

        cfg = copy.deepcopy(cfg)
        task = get(cfg["task"])
        curriculum = curriculum_settings(cfg.get("curriculum"), task.ladder)
        if curriculum is not None and not task.ladder:
            raise ValueError(f"curriculum: task {task.name!r} has no ladder (allowed for terrain)")
        env_kwargs = {**task.env_kwargs, **dict(cfg.get("env_kwargs") or {})}
        rollout_threads = max(1, int(cfg["threads"]))
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        n, t_steps = int(cfg["num_envs"]), int(cfg["n_steps"])
        batch = n * t_steps
        return _Settings(
            cfg=cfg,
            task=task,
            env_id=task.env_id,
            env_kwargs=env_kwargs,
            train_kwargs={**env_kwargs, **dict(cfg.get("train_env_kwargs") or {})},
            seed=int(cfg["seed"]),
            rollout_threads=rollout_threads,
            update_threads=max(1, int(cfg.get("update_threads") or rollout_threads)),
            stamp=stamp,
            run_dir=Path(out) if out else Path(cfg["runs_dir"]) / f"fast-{task.name}-{stamp}",
            n=n,
            t_steps=t_steps,
            parts=int(cfg.get("pipeline_parts") or 1),
            overlap=bool(cfg.get("overlap_update")),
            gamma=float(cfg["gamma"]),
            lam=float(cfg["gae_lambda"]),
            updates=max(1, int(cfg["total_timesteps"]) // batch),
            batch=batch,
            mb=batch // int(cfg["minibatches"]),
            eval_freq=int(cfg["eval"]["freq"]),
            eval_eps=int(cfg["eval"]["episodes"]),
            epochs=int(cfg["epochs"]),
            clip=float(cfg["clip"]),
            vf_coef=float(cfg["vf_coef"]),
            ent_coef=float(cfg["ent_coef"]),
            max_grad_norm=float(cfg["max_grad_norm"]),
            curriculum=curriculum,
        )

    @property
    def switch_threads(self) -> bool:
        """The update runs with its own torch thread count (only when it does not overlap a rollout)."""
        return self.update_threads != self.rollout_threads and not self.overlap


@dataclass
class _Learner:
    """What training changes: the network, its optimizer and the observation and return statistics."""

    agent: ActorCritic
    opt: Any
    obs_rms: RunningMeanStd | None
    ret_rms: RunningMeanStd | None

    @staticmethod
    def create(s: _Settings, obs_dim: int, act_dim: int) -> _Learner:
        import torch

        from training.actor_critic import ActorCritic

        agent = ActorCritic(obs_dim, act_dim, s.cfg["hidden"], s.cfg["log_std_init"])
        # One tensor: the actor's and the critic's weights side by side (training.actor_critic).
        opt = torch.optim.Adam([agent.flat], lr=float(s.cfg["lr"]), eps=1e-5, fused=bool(s.cfg.get("fused_adam")))
        obs_rms = RunningMeanStd((obs_dim,)) if s.cfg["norm_obs"] else None
        ret_rms = RunningMeanStd(()) if s.cfg["norm_reward"] else None
        return _Learner(agent, opt, obs_rms, ret_rms)

    def norm(self, o: np.ndarray) -> np.ndarray:
        """Observations as the network sees them: normalised, clipped to ±10, float32."""
        if self.obs_rms is None:
            return o.astype(np.float32)
        return np.clip((o - self.obs_rms.mean) / self.obs_rms.std, -10, 10).astype(np.float32)


@dataclass(frozen=True)
class SampleLayout:
    """A rollout's samples in one tensor, a row per (step, member): the normalised observation, the
    action, its log-probability, then (filled by the update) the advantage and the return target;
    an epoch's shuffle is then one gather, and its minibatches are views."""

    obs_dim: int
    act_dim: int

    @property
    def obs(self) -> slice:
        return slice(None, self.obs_dim)

    @property
    def act(self) -> slice:
        return slice(self.obs_dim, self.obs_dim + self.act_dim)

    @property
    def logp(self) -> int:
        return self.obs_dim + self.act_dim

    @property
    def adv(self) -> int:
        return self.obs_dim + self.act_dim + 1

    @property
    def ret(self) -> int:
        return self.obs_dim + self.act_dim + 2

    @property
    def width(self) -> int:
        return self.obs_dim + self.act_dim + 3

    def buffers(self, t_steps: int, n: int) -> dict[str, Any]:
        """One rollout's buffers: the samples, rewards, ends, values and the bootstrap value."""
        import torch

        buf: dict[str, Any] = {
            "sample": torch.zeros((t_steps, n, self.width)),
            "rew": torch.zeros((t_steps, n)),
            "done": torch.zeros((t_steps, n)),
            "val": torch.zeros((t_steps, n)),
            "next_val": torch.zeros(n),
        }
        # numpy views of the same memory, for the rollout's writes
        buf.update({f"{k}_np": buf[k].numpy() for k in ("sample", "rew", "done")})
        return buf


@dataclass
class _Timers:
    """Seconds spent waiting for the env, in the update and waiting for the overlapping rollout."""

    wait: float = 0.0
    update: float = 0.0
    rollout_wait: float = 0.0


@dataclass
class _Episodes:
    """The training members' running episodes and the finished ones' return, length and fall."""

    running_return: np.ndarray
    running_length: np.ndarray
    returns: list[float] = field(default_factory=list)
    falls: list[float] = field(default_factory=list)
    lengths: list[float] = field(default_factory=list)
    successes: list[float] = field(default_factory=list)

    def book(
        self, sl: slice, rew: np.ndarray, ended: np.ndarray, fell: np.ndarray, success: np.ndarray | None = None
    ) -> None:
        """Adds a step's rewards of the members ``sl``; closes the episodes of ``ended`` (indices
        in ``sl``; ``fell`` says which of them terminated, ``success`` which succeeded)."""
        self.running_return[sl] += rew
        self.running_length[sl] += 1
        if ended.size:
            g = ended + sl.start
            self.returns.extend(self.running_return[g].tolist())
            self.lengths.extend(self.running_length[g].tolist())
            self.falls.extend(fell.astype(float).tolist())
            if success is not None:
                self.successes.extend(np.asarray(success, float).tolist())
            self.running_return[g] = 0.0
            self.running_length[g] = 0


def _level_pairs(s: _Settings, heights: np.ndarray) -> list[tuple[float, float]]:
    """The (max_step_height, max_level) of the ladder levels ``heights``, as the native batch's
    reset takes them (the task's :meth:`~hexrun_gym.eval.tasks.Task.level_kwargs`)."""
    out = []
    for h in heights.tolist():
        kw = s.task.level_kwargs(h)
        out.append((float(kw["max_step_height"]), float(kw["max_level"])))
    return out


class _Rollouts:
    """Collects rollouts on the native batch, its parts pipelined: a part's env step (in a worker
    thread, the GIL released) overlaps the policy's work on the other parts."""

    def __init__(
        self,
        s: _Settings,
        env: NativeBatch,
        layout: SampleLayout,
        base: Any,
        learner: _Learner,
        cur: LevelCurriculum | None = None,
    ) -> None:
        from concurrent.futures import Future, ThreadPoolExecutor

        from hexrun_gym.envs.vector import COL_INFO, COL_REWARD, COL_TERMINATED, COL_TRUNCATED

        self.s, self.env, self.layout, self.base, self.learner = s, env, layout, base, learner
        self.cur = cur
        self.disc_ret = np.zeros(s.n)
        self.episodes = _Episodes(np.zeros(s.n), np.zeros(s.n))
        self.timers = _Timers()
        self._cols = (COL_REWARD, COL_TERMINATED, COL_TRUNCATED)
        self._x_col, self._t_col = COL_INFO["x_position"], COL_INFO["time"]
        # One worker: the parts' env steps run one after another, each overlapping the policy's work
        # on the other parts (the step releases the GIL; the batch inside it runs on rayon's threads).
        # With one part the rollout's thread steps the batch itself: there is nothing to overlap it with.
        self.pool = ThreadPoolExecutor(max_workers=1) if s.parts > 1 else None
        # With overlap_update, a second worker runs the next rollout while the update runs.
        self.rollout_pool = ThreadPoolExecutor(max_workers=1) if s.overlap else None
        self._stepped: Future[None] = Future()
        self._stepped.set_result(None)
        self._init_parts()

    def _init_parts(self) -> None:
        """The per-part state of the batch: pending steps, action rows, and where and when its
        episodes start (every episode of a member starts at the same x and time, the gait's start,
        whatever its level, so the mean speed of an episode is its distance from there over its
        time)."""
        env = self.env
        self.pending: list[Future[None] | None] = [None] * len(env.slices)
        # Each part's actions, read by its env step until collect() has waited for it.
        self.actions = [np.zeros((sl.stop - sl.start, env.act_dim), np.float32) for sl in env.slices]
        self.start_xt = [(sc[:, self._x_col].copy(), sc[:, self._t_col].copy()) for sc in env.scalars]

    def behaviour(self) -> ActorCritic:
        """The policy the next rollout samples with: the agent itself, or (overlapping the update)
        a frozen copy of it; PPO's ratio is then taken against the copy's log-probabilities."""
        agent = self.learner.agent
        return agent.frozen() if self.s.overlap else agent

    def run(self, net: ActorCritic, buf: dict[str, Any]) -> None:
        """One rollout of ``t_steps`` decisions with the behaviour policy ``net`` into ``buf``."""
        import torch

        from training.actor_critic import LOG_SQRT_2PI

        t_steps, parts = self.s.t_steps, len(self.env.slices)
        std = net.log_std.exp()
        logp0 = net.log_std.sum() + self.env.act_dim * LOG_SQRT_2PI
        for t in range(t_steps):
            for p in range(parts):
                if self.pending[p] is not None:
                    self.collect(net, buf, p, t - 1)
                self.act(net, std, logp0, buf, p, t)
        for p in range(parts):
            self.collect(net, buf, p, t_steps - 1)
        buf["next_val"] = net.forward(torch.from_numpy(self.learner.norm(np.concatenate(self.env.obs))))[1]

    def submit(self, net: ActorCritic, buf: dict[str, Any]) -> Future[None]:
        """Runs :meth:`run` in the rollout worker (``overlap_update``)."""
        assert self.rollout_pool is not None
        return self.rollout_pool.submit(self.run, net, buf)

    def act(
        self, net: ActorCritic, std: torch.Tensor, logp0: torch.Tensor, buf: Mapping[str, Any], p: int, t: int
    ) -> None:
        """Samples part p's actions at rollout step t with ``net`` (``std`` = exp(log σ), ``logp0`` =
        Σ log σ + A·log √(2π)) and starts its env step."""
        import torch

        env, lay = self.env, self.layout
        sl = env.slices[p]
        buf["sample_np"][t, sl, lay.obs] = self.learner.norm(env.obs[p])
        row = buf["sample"][t, sl]
        mean, val, _ = net.forward(row[:, lay.obs])
        noise = torch.randn(mean.shape)
        a = row[:, lay.act]
        torch.addcmul(mean, std, noise, out=a)
        # log N(a; μ, σ) with (a − μ)/σ = the noise
        row[:, lay.logp] = noise.square_().sum(-1).mul_(-0.5).sub_(logp0)
        buf["val"][t, sl] = val
        out = self.actions[p]
        if self.base is not None:
            np.add(buf["sample_np"][t, sl, lay.act], self.base.act(env.obs[p]), out=out)
        else:
            out[...] = buf["sample_np"][t, sl, lay.act]
        np.clip(out, -1.0, 1.0, out=out)
        if self.pool is not None:
            self.pending[p] = self.pool.submit(env.step, p, out)
        else:
            tw = time.perf_counter()
            env.step(p, out)
            self.timers.wait += time.perf_counter() - tw
            self.pending[p] = self._stepped

    def collect(self, net: ActorCritic, buf: Mapping[str, Any], p: int, t: int) -> None:
        """Waits for part p's env step of rollout step t and books its rewards and ends."""
        fut = self.pending[p]
        assert fut is not None
        tw = time.perf_counter()
        fut.result()
        self.timers.wait += time.perf_counter() - tw
        self.pending[p] = None
        sl = self.env.slices[p]
        sc = self.env.scalars[p]
        c_rew, c_term, c_trunc = self._cols
        rew = sc[:, c_rew].copy()
        term, dones = sc[:, c_term] != 0.0, sc[:, c_term : c_trunc + 1].any(axis=1)
        ended = np.flatnonzero(dones)
        fell = term[ended]
        success = None
        if ended.size and self.s.task.min_speed is not None:
            x0, t0 = self.start_xt[p]
            dt = sc[ended, self._t_col] - t0[ended]
            speed = (sc[ended, self._x_col] - x0[ended]) / np.where(dt > 0, dt, 1.0)
            success = self.s.task.success(~fell, np.where(dt > 0, speed, 0.0)).astype(bool)
            if self.cur is not None:
                # A member whose level changed starts its next episode there (the autoreset
                # began it at the old level; it is replaced before its first decision).
                moved = self.cur.record(ended + sl.start, success)
                if moved.size:
                    self.env.relevel(p, moved - sl.start, _level_pairs(self.s, self.cur.heights(moved)))
        self.episodes.book(sl, rew, ended, fell, success)
        r = self._bootstrap_timeouts(net, p, rew, ended[~fell]) if ended.size else rew
        ret_rms = self.learner.ret_rms
        if ret_rms is not None:
            d = self.disc_ret[sl] * self.s.gamma + rew
            ret_rms.update(d)
            d[dones] = 0.0
            self.disc_ret[sl] = d
            r = np.clip(r / ret_rms.std, -10, 10)
        buf["rew_np"][t, sl] = r
        buf["done_np"][t, sl] = dones
        if self.learner.obs_rms is not None:
            self.learner.obs_rms.update(self.env.obs[p])

    def _bootstrap_timeouts(self, net: ActorCritic, p: int, rew: np.ndarray, timeouts: np.ndarray) -> np.ndarray:
        """The rewards with a time-out's bootstrap added: a time-out is not a fall, so the final
        observation's value counts (the critic is in normalised-return units, hence the scale)."""
        if not timeouts.size:
            return rew
        import torch

        v_final = net.value(torch.from_numpy(self.learner.norm(self.env.final[p][timeouts]))).numpy()
        ret_rms = self.learner.ret_rms
        scale = ret_rms.std if ret_rms is not None else 1.0
        r = rew.copy()
        r[timeouts] += self.s.gamma * v_final * scale
        return r

    def shutdown(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()
        if self.rollout_pool is not None:
            self.rollout_pool.shutdown()


class _Evaluator:
    """The periodic evaluation on the evaluation seeds (``evaluations.csv``, ``best_policy.npz``
    when the task's metric is at its best so far) and the progress rows (``progress.csv``)."""

    def __init__(self, s: _Settings, learner: _Learner, base_doc: Mapping[str, Any] | None, t0: float) -> None:
        self.s, self.learner, self.base_doc, self.t0 = s, learner, base_doc, t0
        self.eval_seeds = [EVAL_SEED_BASE + k for k in range(s.eval_eps)]
        self.best_score = -np.inf
        self.next_eval = s.eval_freq
        self.sign = 1.0 if s.task.higher_is_better else -1.0
        self.evals: list[dict[str, float]] = []
        self.progress: list[dict[str, float]] = []

    def due(self, step: int) -> bool:
        """Whether an evaluation is due at ``step`` (and then schedules the next one)."""
        if self.s.eval_freq > 0 and step >= self.next_eval:
            self.next_eval += self.s.eval_freq
            return True
        return False

    def evaluate(self, step: int) -> None:
        from hexrun_gym.eval import pretrained
        from hexrun_gym.eval.evaluate import batch_rollout

        s, agent, obs_rms = self.s, self.learner.agent, self.learner.obs_rms
        pol = pretrained.Policy(
            _meta_dict(s.cfg, s.env_id, s.env_kwargs, self.base_doc),
            agent.actor_arrays(),
            None if obs_rms is None else (obs_rms.mean.copy(), obs_rms.var.copy()),
        )
        success = s.task.success if s.task.min_speed is not None else None
        row = {"timesteps": float(step), "wall_time": time.time() - self.t0}
        if s.curriculum is None:
            row.update(_means(batch_rollout(pol.act, s.env_id, self.eval_seeds, s.env_kwargs, success)))
        else:
            # Every level of the ladder on the same seeds; the row's metrics are the levels' means.
            per = []
            for h in s.curriculum["levels"]:
                kw = {**s.env_kwargs, **s.task.level_kwargs(h)}
                per.append(_means(batch_rollout(pol.act, s.env_id, self.eval_seeds, kw, success)))
            for k in per[0]:
                row[k] = float(np.mean([m[k] for m in per]))
            for h, m in zip(s.curriculum["levels"], per):
                row[f"{s.task.metric}_{h:g}"] = m[s.task.metric]
        self.evals.append(row)
        _write_csv(s.run_dir / "evaluations.csv", self.evals)
        metric = row[s.task.metric]
        score = self.sign * metric if np.isfinite(metric) else -np.inf
        if score >= self.best_score:
            self.best_score = score
            save_policy(s.run_dir / "best_policy.npz", agent, obs_rms, s.cfg, self.base_doc, s.env_id, s.env_kwargs)

    def log_progress(
        self,
        step: int,
        timers: _Timers,
        episodes: _Episodes,
        clipfrac: float,
        vloss: Any,
        cur: LevelCurriculum | None = None,
    ) -> None:
        recent = episodes.returns[-200:]
        extra = {}
        if self.s.task.min_speed is not None:
            extra["success_rate"] = float(np.mean(episodes.successes[-200:])) if episodes.successes else float("nan")
        if cur is not None:
            extra["mean_step_height"] = cur.mean_height()
        self.progress.append(
            {
                "timesteps": float(step),
                "wall_time": time.time() - self.t0,
                "env_wait_time": timers.wait,
                "update_time": timers.update,
                "rollout_wait_time": timers.rollout_wait,
                "episode_return": float(np.mean(recent)) if recent else float("nan"),
                "episode_length": float(np.mean(episodes.lengths[-200:])) if episodes.lengths else float("nan"),
                "fall_rate": float(np.mean(episodes.falls[-200:])) if episodes.falls else float("nan"),
                "std": float(self.learner.agent.log_std.exp().mean()),
                "clipfrac": clipfrac,
                "value_loss": float(vloss) if self.s.epochs else float("nan"),
                **extra,
            }
        )


def _means(r: Mapping[str, np.ndarray]) -> dict[str, float]:
    """The means of a batch rollout's arrays; the survived flags' mean is the survival (the name
    of evaluate()'s metric)."""
    return {
        ("survival" if k == "survived" else k): float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
        for k, v in r.items()
    }


def _update_loop(
    s: _Settings,
    learner: _Learner,
    layout: SampleLayout,
    rollouts: _Rollouts,
    evaluator: _Evaluator,
    bufs: list[dict[str, Any]],
    rng: np.random.Generator,
    bar: Any,
    t0: float,
) -> int:
    """The first rollout, then ``updates`` PPO updates, each followed (or, with ``overlap_update``,
    accompanied) by the next rollout; returns the steps trained."""
    step = 0
    rollouts.run(learner.agent, bufs[0])
    for upd in range(s.updates):
        buf = bufs[upd % len(bufs)]
        step += s.batch
        next_rollout: Future[None] | None = None
        if rollouts.rollout_pool is not None and upd + 1 < s.updates:
            next_rollout = rollouts.submit(rollouts.behaviour(), bufs[(upd + 1) % len(bufs)])
        if s.cfg["anneal_lr"]:
            learner.opt.param_groups[0]["lr"] = float(s.cfg["lr"]) * (1.0 - upd / s.updates)
        tu = time.perf_counter()
        clipfrac, vloss = _ppo_update(s, learner, layout, buf, rng)
        rollouts.timers.update += time.perf_counter() - tu
        if next_rollout is not None:
            tw = time.perf_counter()
            next_rollout.result()
            rollouts.timers.rollout_wait += time.perf_counter() - tw
        evaluator.log_progress(step, rollouts.timers, rollouts.episodes, clipfrac, vloss, rollouts.cur)
        if bar is not None:
            last = evaluator.progress[-1]
            bar.update(s.batch)
            post = {"ret": f"{last['episode_return']:.1f}", "fall": f"{last['fall_rate']:.3f}"}
            if "mean_step_height" in last:
                post.update(succ=f"{last['success_rate']:.3f}", h=f"{last['mean_step_height']:.3f}")
            bar.set_postfix(post)
        if evaluator.due(step):
            evaluator.evaluate(step)
        if not s.overlap and upd + 1 < s.updates:
            rollouts.run(learner.agent, buf)
    return step


def _gae(s: _Settings, buf: Mapping[str, Any]) -> tuple[torch.Tensor, torch.Tensor]:
    """GAE(λ) advantages and return targets of a rollout; done[t] marks that the episode ended at
    step t (the next obs is a new episode's)."""
    import torch

    with torch.no_grad():
        adv = torch.zeros((s.t_steps, s.n))
        last = torch.zeros(s.n)
        for t in reversed(range(s.t_steps)):
            nv = buf["next_val"] if t == s.t_steps - 1 else buf["val"][t + 1]
            nonterm = 1.0 - buf["done"][t]
            delta = buf["rew"][t] + s.gamma * nv * nonterm - buf["val"][t]
            last = delta + s.gamma * s.lam * nonterm * last
            adv[t] = last
        ret = adv + buf["val"]
    return adv, ret


def _ppo_update(
    s: _Settings, learner: _Learner, layout: SampleLayout, buf: Mapping[str, Any], rng: np.random.Generator
) -> tuple[float, Any]:
    """One PPO update on a rollout: ``epochs`` shuffled passes of minibatch steps; returns the
    fraction of clipped ratios and the last minibatch's value loss (None without epochs)."""
    import torch

    from training.actor_critic import Minibatch, ppo_loss_grad

    adv, ret = _gae(s, buf)
    samples = buf["sample"].view(s.batch, layout.width)
    samples[:, layout.adv] = adv.reshape(s.batch)
    samples[:, layout.ret] = ret.reshape(s.batch)
    if s.switch_threads:
        torch.set_num_threads(s.update_threads)
    n_clipped = torch.zeros((), dtype=torch.int64)
    vloss = None
    for _ in range(s.epochs):
        # One gather per epoch; the minibatches are slices (views) of it.
        e = samples.index_select(0, torch.from_numpy(rng.permutation(s.batch)))
        for lo in range(0, s.batch, s.mb):
            m = e[lo : lo + s.mb]
            part = Minibatch(m[:, layout.obs], m[:, layout.act], m[:, layout.logp], m[:, layout.adv], m[:, layout.ret])
            _, vloss, clipped = ppo_loss_grad(learner.agent, part, s.clip, s.vf_coef, s.ent_coef)
            learner.agent.clip_grad_norm_(s.max_grad_norm)
            learner.opt.step()
            n_clipped += clipped
    clipfrac = float(n_clipped) / max(1, s.epochs * s.batch)
    if s.switch_threads:
        torch.set_num_threads(s.rollout_threads)
    return clipfrac, vloss


def _run_meta(s: _Settings) -> dict[str, Any]:
    """``config.json``'s contents at the start (:func:`_finish` adds the timings)."""
    return {
        "config": s.cfg,
        "env_id": s.env_id,
        "env_kwargs": s.env_kwargs,
        "train_env_kwargs": s.train_kwargs,
        "versions": versions(),
        "seeds": {
            "train_members": f"{s.seed * 10_000} + i, i < {s.n}",
            "eval": f"{EVAL_SEED_BASE} + k, k < {s.eval_eps}",
            "test_base": TEST_SEED_BASE,
        },
        "curriculum": s.curriculum,
        "command": " ".join([Path(sys.executable).name, "-m", "training.fast", *sys.argv[1:]]),
        "started": s.stamp,
    }


def _progress_bar(s: _Settings) -> Any:
    if not s.cfg["progress_bar"]:
        return None
    from tqdm import tqdm

    return tqdm(total=s.updates * s.batch, unit="step", unit_scale=True, leave=False, desc=f"fast {s.task.name}")


def _finish(s: _Settings, meta: dict[str, Any], timers: _Timers, step: int, wall: float) -> None:
    """Adds the timings to ``config.json`` and prints the run's summary line."""
    meta.update(
        {
            "wall_time_s": round(wall, 1),
            "timesteps": step,
            "steps_per_s": round(step / wall, 1),
            "env_wait_time_s": round(timers.wait, 1),
            "update_time_s": round(timers.update, 1),
            "rollout_wait_time_s": round(timers.rollout_wait, 1),
        }
    )
    (s.run_dir / "config.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    print(
        f"done: {step:,} steps in {wall:.0f} s ({step / wall:,.0f} steps/s; waiting for the env "
        f"{100 * timers.wait / wall:.0f} %, update {100 * timers.update / wall:.0f} %); "
        f"saved {s.run_dir / 'policy.npz'}",
        flush=True,
    )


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
    from hexrun_gym.eval.tasks import TASKS

    p.add_argument("--task", default="terrain", choices=list(TASKS))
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
