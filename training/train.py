"""Trains a policy that modulates the feedforward gait: stable-baselines3 (PPO by default, SAC as an
option) on the native vector env through the SB3 adapter.

    python -m training.train --task terrain                  # configs/terrain.yaml
    python -m training.train --config my.yaml --total-timesteps 200000 --algo sac
    python -m training.train --task efficient --set ppo.learning_rate=1e-4 --set num_envs=16

A run writes to ``runs/<task>-<timestamp>/``:

- ``config.yaml``: the resolved configuration, the seeds, the library versions and the wall time;
- ``model.zip`` (final), ``best_model.zip`` (best periodic evaluation), ``vecnormalize.pkl``
  (observation/reward statistics when ``normalize`` is on), ``checkpoints/``;
- ``progress.csv`` and ``tb/`` (TensorBoard: ``tensorboard --logdir runs``), ``evaluations.csv``
  (the periodic evaluations with the shared evaluator of ``hexrun baseline``).

Seeds: the training batch is seeded with ``seed`` (member i gets ``seed·10000 + i``, autoreset
continues each member's stream); the periodic evaluation uses the seeds ``EVAL_SEED_BASE + k``;
the held-out test seeds of ``training.evaluate`` (``TEST_SEED_BASE + k``) are never seen in
training.
"""

from __future__ import annotations

import argparse
import copy
import csv
import datetime as _dt
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

#: Where the per-task default configurations live: ``<task>.yaml`` for each task of the task table
#: (``hexrun_gym.eval.tasks.TASKS``).
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
#: Seeds of the periodic evaluation during training (never the held-out test seeds).
EVAL_SEED_BASE = 500_000
#: Seeds of the held-out test episodes (``training.evaluate``).
TEST_SEED_BASE = 1_000_000

#: The defaults every configuration starts from.
DEFAULTS: dict[str, Any] = {
    "task": "efficient",
    # None: the task's env (hexrun_gym.eval.tasks.TASKS[task]); env_kwargs add to the task's.
    "env_id": None,
    "env_kwargs": {},
    "algo": "ppo",
    "total_timesteps": 1_000_000,
    "num_envs": 32,
    "seed": 1,
    "device": "auto",
    "threads": 1,
    "normalize": True,
    "policy_kwargs": {"net_arch": [128, 128]},
    "ppo": {
        "n_steps": 256,
        "batch_size": 2048,
        "n_epochs": 5,
        "learning_rate": 3e-4,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "max_grad_norm": 0.5,
    },
    "sac": {
        "learning_rate": 3e-4,
        "buffer_size": 1_000_000,
        "learning_starts": 10_000,
        "batch_size": 256,
        "tau": 0.005,
        "gamma": 0.99,
        "train_freq": 1,
        "gradient_steps": 4,
    },
    # Periodic evaluation: every `freq` env steps, `episodes` episodes (seeds EVAL_SEED_BASE + k),
    # at most `max_episode_steps` steps each (None: the registration's limit).
    "eval": {"freq": 100_000, "episodes": 20, "max_episode_steps": None},
    "checkpoint_freq": 500_000,
    "runs_dir": "runs",
    "progress_bar": True,
}


# ---- configuration ------------------------------------------------------------------------------


def deep_update(base: dict[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``new``, recursing into nested dicts (a copy)."""
    out = copy.deepcopy(base)
    for k, v in new.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = deep_update(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def yaml_value(raw: str) -> Any:
    """A command-line value parsed as YAML, with YAML 1.1's strings that are numbers in YAML 1.2
    and Python (``1e-4``, ``3E5``) read as floats, in lists and mappings too."""

    def fix(v: Any) -> Any:
        if isinstance(v, str):
            try:
                return float(v) if v.strip().lower() not in ("nan", "inf", "-inf", "+inf", "infinity") else v
            except ValueError:
                return v
        if isinstance(v, list):
            return [fix(x) for x in v]
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        return v

    return fix(yaml.safe_load(raw))


def set_dotted(cfg: dict[str, Any], assignment: str) -> None:
    """Applies ``a.b=value`` (the value parsed by :func:`yaml_value`) to ``cfg`` in place."""
    if "=" not in assignment:
        raise ValueError(f"--set expects key=value, got {assignment!r}")
    key, raw = assignment.split("=", 1)
    node = cfg
    parts = key.strip().split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = yaml_value(raw)


def load_config(task: str | None = None, path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The defaults, updated by a task's YAML (``task``) or by a YAML file (``path``)."""
    cfg = copy.deepcopy(DEFAULTS)
    if path is None and task is not None:
        from hexrun_gym.eval.tasks import TASKS

        if task not in TASKS:
            raise ValueError(f"task {task!r}: allowed {sorted(TASKS)}")
        path = CONFIG_DIR / f"{task}.yaml"
    if path is not None:
        with open(path) as f:
            try:
                loaded = yaml.safe_load(f)
            except yaml.YAMLError as e:
                raise ValueError(f"--config {path}: not valid YAML ({' '.join(str(e).split())})") from None
        if loaded is not None and not isinstance(loaded, Mapping):
            raise ValueError(
                f"--config {path}: a configuration is a YAML mapping (key: value lines), not a {type(loaded).__name__}"
            )
        cfg = deep_update(cfg, loaded or {})
    if cfg.get("env_id") is None:
        from hexrun_gym.eval.tasks import get

        t = get(cfg["task"])
        cfg["env_id"] = t.env_id
        cfg["env_kwargs"] = {**t.env_kwargs, **dict(cfg.get("env_kwargs") or {})}
    return cfg


#: The configuration's integer entries and their lowest allowed values (``eval.*``: in ``eval``).
_INT_ENTRIES: dict[str, int] = {
    "total_timesteps": 1,
    "num_envs": 1,
    "seed": 0,
    "threads": 1,
    "checkpoint_freq": 0,
    "eval.freq": 0,
    "eval.episodes": 1,
}


def check_config(cfg: Mapping[str, Any]) -> None:
    """Refuses a configuration that would not train as asked (before any work): the integer
    entries of :data:`_INT_ENTRIES` must be integers at or above their lowest value."""
    for key, lo in _INT_ENTRIES.items():
        node: Any = cfg
        for part in key.split("."):
            node = node.get(part) if isinstance(node, Mapping) else None
        if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or node < lo:
            raise ValueError(f"{key} = {node!r}: allowed an integer >= {lo}")
    if cfg.get("algo", "ppo") not in ("ppo", "sac"):
        raise ValueError(f"algo {cfg.get('algo')!r}: allowed 'ppo', 'sac'")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m training.train", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command-line flags of training (also used by ``hexrun train``)."""
    from hexrun_gym.cli import batch_size, nonnegative_int, positive_int
    from hexrun_gym.eval.tasks import TASKS

    p.add_argument("--task", choices=sorted(TASKS), help="use configs/<task>.yaml")
    p.add_argument("--config", help="a YAML configuration (overrides --task's file)")
    p.add_argument("--algo", choices=["ppo", "sac"])
    p.add_argument("--total-timesteps", type=positive_int)
    p.add_argument("--num-envs", type=batch_size)
    p.add_argument("--seed", type=nonnegative_int)
    p.add_argument("--device", choices=["auto", "cpu", "cuda"])
    p.add_argument("--threads", type=positive_int, help="torch intra-op threads (default 1: 2-core machines)")
    p.add_argument("--eval-freq", type=nonnegative_int, help="env steps between evaluations (0: none)")
    p.add_argument("--eval-episodes", type=positive_int)
    p.add_argument("--checkpoint-freq", type=nonnegative_int, help="env steps between checkpoints (0: none)")
    p.add_argument("--normalize", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=None)
    p.add_argument("--runs-dir", help="parent of the run directory (default runs/)")
    p.add_argument("--out", help="exact run directory (default <runs-dir>/<task>-<timestamp>)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any config entry, e.g. ppo.n_epochs=10 or env_kwargs.ctrl_cost_weight=1",
    )


def config_from_args(args: argparse.Namespace) -> dict[str, Any]:
    cfg = load_config(args.task, args.config)
    flags = {
        "algo": args.algo,
        "total_timesteps": args.total_timesteps,
        "num_envs": args.num_envs,
        "seed": args.seed,
        "device": args.device,
        "threads": args.threads,
        "checkpoint_freq": args.checkpoint_freq,
        "normalize": args.normalize,
        "progress_bar": args.progress_bar,
        "runs_dir": args.runs_dir,
    }
    cfg.update({k: v for k, v in flags.items() if v is not None})
    if args.eval_freq is not None:
        cfg["eval"]["freq"] = args.eval_freq
    if args.eval_episodes is not None:
        cfg["eval"]["episodes"] = args.eval_episodes
    for s in args.set:
        set_dotted(cfg, s)
    check_config(cfg)
    return cfg


# ---- environments and policies ------------------------------------------------------------------


def make_vec_env(env_id: str, num_envs: int, seed: int, env_kwargs: Mapping[str, Any] | None = None) -> Any:
    """The native vector env as an SB3 ``VecEnv`` (the adapter of ``hexrun_gym.envs.sb3``), seeded."""
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    return HexRunSB3VecEnv(env_id, num_envs=num_envs, seed=seed, **dict(env_kwargs or {}))


def policy_fn(model: Any, vecnorm: Any = None, deterministic: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """The policy as a callable obs -> action (one observation or a batch) for the shared
    evaluator, with the observation scaled by the run's VecNormalize statistics if it has them."""

    def act(obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs)
        if vecnorm is not None:
            o = vecnorm.normalize_obs(o)
        a, _ = model.predict(o, deterministic=deterministic)
        return np.asarray(a, dtype=np.float32)

    return act


def setup_torch(device: str, threads: int) -> str:
    """Sets torch's thread count; resolves ``auto`` to cuda when available, else cpu."""
    import torch

    torch.set_num_threads(max(1, int(threads)))
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda: no CUDA device is available")
    return device


def versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    import hexrun_gym

    try:
        import subprocess

        root = Path(__file__).resolve().parent.parent
        commit = (
            subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5
            ).stdout.strip()
            or "unknown"
        )
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    ext = Path(hexrun_gym._hexrun.__file__)
    return {
        "git_commit": commit,
        "extension_built": _dt.datetime.fromtimestamp(ext.stat().st_mtime).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "hexrun_gym": hexrun_gym.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
    }


# ---- periodic evaluation with the shared evaluator -----------------------------------------------


def _periodic_eval_callback(cfg: dict[str, Any], run_dir: Path, vecnorm_getter: Callable[[], Any]) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    from hexrun_gym.eval.evaluate import evaluate

    freq = int(cfg["eval"]["freq"])
    episodes = int(cfg["eval"]["episodes"])

    class SharedEvalCallback(BaseCallback):
        """Every ``freq`` env steps scores the deterministic policy with ``hexrun_gym.eval.evaluate``'s
        evaluator on fixed seeds; logs to TensorBoard and ``evaluations.csv``; keeps the best."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = freq
            self.best = -np.inf
            self.rows: list[dict[str, float]] = []

        def _run(self) -> None:
            res = evaluate(
                policy_fn(self.model, vecnorm_getter()),
                cfg["env_id"],
                episodes,
                EVAL_SEED_BASE,
                cfg["env_kwargs"],
                name="periodic evaluation",
                max_episode_steps=cfg["eval"].get("max_episode_steps"),
            )
            summary = summarize(res)
            row = {"timesteps": float(self.num_timesteps), "wall_time": time.time() - self.t0}
            for k, v in summary.items():
                row[k] = v["mean"]
                self.logger.record(f"eval/{k}", v["mean"])
            self.rows.append(row)
            write_csv(run_dir / "evaluations.csv", self.rows)
            if row["return"] > self.best:
                self.best = row["return"]
                self.model.save(run_dir / "best_model.zip")
                vn = vecnorm_getter()
                if vn is not None:
                    vn.save(str(run_dir / "best_vecnormalize.pkl"))
            self.logger.dump(self.num_timesteps)

        def _on_training_start(self) -> None:
            self.t0 = time.time()

        def _on_step(self) -> bool:
            if freq > 0 and self.num_timesteps >= self.next_eval:
                self.next_eval += freq
                self._run()
            return True

        def _on_training_end(self) -> None:
            if freq > 0:
                self._run()

    return SharedEvalCallback()


def summarize(result: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """The metrics of a ``hexrun_gym.eval.evaluate.evaluate`` result as {metric: {mean, low, high, n}}
    (NaN where a metric has no finite value)."""
    out = {}
    for k, m in result["metrics"].items():
        lo, hi = m["ci95"]
        nan = float("nan")
        out[k] = {
            "mean": nan if m["mean"] is None else float(m["mean"]),
            "low": nan if lo is None else float(lo),
            "high": nan if hi is None else float(hi),
            "n": int(m["n"]),
        }
    return out


def write_csv(path: Path, rows: Sequence[Mapping[str, float]]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


# ---- training -----------------------------------------------------------------------------------


def train(cfg: dict[str, Any], out: str | os.PathLike[str] | None = None) -> Path:
    """Trains with ``cfg`` (see :data:`DEFAULTS`); returns the run directory."""
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    cfg = copy.deepcopy(cfg)
    check_config(cfg)
    algo = cfg["algo"].lower()
    if algo not in ("ppo", "sac"):
        raise ValueError(f"algo {algo!r}: allowed 'ppo', 'sac'")
    device = setup_torch(cfg["device"], cfg["threads"])
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(out) if out else Path(cfg["runs_dir"]) / f"{cfg['task']}-{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)
    seed = int(cfg["seed"])
    set_random_seed(seed)

    venv = make_vec_env(cfg["env_id"], int(cfg["num_envs"]), seed * 10_000, cfg["env_kwargs"])
    venv = VecMonitor(venv)
    vecnorm = None
    if cfg["normalize"]:
        gamma = cfg[algo].get("gamma", 0.99)
        vecnorm = venv = VecNormalize(venv, norm_obs=True, norm_reward=algo == "ppo", gamma=gamma)

    policy_kwargs = dict(cfg.get("policy_kwargs") or {})
    common: dict[str, Any] = dict(
        policy="MlpPolicy", env=venv, seed=seed, device=device, verbose=0, policy_kwargs=policy_kwargs
    )
    model: PPO | SAC
    if algo == "ppo":
        model = PPO(**common, **cfg["ppo"])
    else:
        model = SAC(**common, **cfg["sac"])
    # progress.csv and the TensorBoard event files both go to the run directory.
    model.set_logger(configure(str(run_dir), ["csv", "tensorboard"]))

    callbacks: list[Any] = []
    n = int(cfg["num_envs"])
    if int(cfg["checkpoint_freq"]) > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, int(cfg["checkpoint_freq"]) // n),
                save_path=str(run_dir / "checkpoints"),
                name_prefix="model",
                save_vecnormalize=vecnorm is not None,
            )
        )
    if int(cfg["eval"]["freq"]) > 0:
        callbacks.append(_periodic_eval_callback(cfg, run_dir, lambda: vecnorm))

    meta: dict[str, Any] = {
        "config": cfg,
        "seeds": {
            "train": seed,
            "train_members": f"{seed * 10_000} + i, i < {n}",
            "eval": f"{EVAL_SEED_BASE} + k, k < {cfg['eval']['episodes']}",
            "test_base": TEST_SEED_BASE,
        },
        "device": device,
        "versions": versions(),
        "command": " ".join([Path(sys.executable).name, "-m", "training.train", *sys.argv[1:]]),
        "started": stamp,
    }
    _write_yaml(run_dir / "config.yaml", meta)
    print(
        f"training {algo.upper()} on {cfg['env_id']} for {cfg['total_timesteps']:,} steps "
        f"({n} envs, seed {seed}, {device}); run dir {run_dir}",
        flush=True,
    )
    t0 = time.time()
    model.learn(
        total_timesteps=int(cfg["total_timesteps"]),
        callback=CallbackList(callbacks),
        progress_bar=bool(cfg["progress_bar"]),
    )
    wall = time.time() - t0
    model.logger.close()
    model.save(run_dir / "model.zip")
    if vecnorm is not None:
        vecnorm.save(str(run_dir / "vecnormalize.pkl"))
    meta["wall_time_s"] = round(wall, 1)
    meta["timesteps"] = int(model.num_timesteps)
    meta["steps_per_s"] = round(model.num_timesteps / wall, 1)
    _write_yaml(run_dir / "config.yaml", meta)
    venv.close()
    print(
        f"done: {model.num_timesteps:,} steps in {wall:.0f} s ({model.num_timesteps / wall:,.0f} steps/s); "
        f"saved {run_dir / 'model.zip'}",
        flush=True,
    )
    return run_dir


def _write_yaml(path: Path, data: Any) -> None:
    with open(path, "w") as f:
        yaml.safe_dump(json.loads(json.dumps(data, default=str)), f, sort_keys=False)


def load_run(run_dir: str | os.PathLike[str], which: str = "model") -> tuple[Any, Any, dict[str, Any]]:
    """Loads ``<which>.zip`` of a run with its VecNormalize statistics (or None) and its config.

    The statistics are unpickled without attaching an env: scoring needs only ``normalize_obs``,
    and SB3's ``VecNormalize.load`` would reject a run whose env's observation bounds have changed
    since (the bounds clip, they do not enter the normalisation)."""
    import pickle

    from stable_baselines3 import PPO, SAC

    run_dir = Path(run_dir)
    with open(run_dir / "config.yaml") as f:
        meta = yaml.safe_load(f)
    cfg = meta["config"]
    cls = PPO if cfg["algo"].lower() == "ppo" else SAC
    model = cls.load(run_dir / f"{which}.zip", device="cpu")
    vn_path = run_dir / ("vecnormalize.pkl" if which == "model" else f"{which.replace('_model', '')}_vecnormalize.pkl")
    vecnorm = None
    if vn_path.exists():
        with open(vn_path, "rb") as f:
            vecnorm = pickle.load(f)  # written by VecNormalize.save (the env is not pickled)
        vecnorm.training = False
        vecnorm.norm_reward = False
    return model, vecnorm, meta


def main(argv: Sequence[str] | None = None) -> None:
    p = build_parser()
    args = p.parse_args(argv)
    try:
        cfg = config_from_args(args)
    except (ValueError, OSError) as e:
        p.error(str(e))
    train(cfg, args.out)


if __name__ == "__main__":
    main()
