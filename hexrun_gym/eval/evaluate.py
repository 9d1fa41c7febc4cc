"""Scoring policies on the hexrun environments.

:func:`evaluate` is the one scoring path: the zero-action baseline (the paper's open-loop gait)
and trained agents are scored by the same code, on the same seeds::

    from hexrun_gym.eval.evaluate import evaluate
    base = evaluate(None, "HexRunTerrain-v2", episodes=100, seed=10_000)
    agent = evaluate(lambda obs: model.predict(obs, deterministic=True)[0], "HexRunTerrain-v2",
                     episodes=100, seed=10_000)

Episode ``i`` is reset with ``seed + i``. Per episode: the return (sum of rewards), the mean speed
(distance / simulated time), the cost of transport (positive actuator work / distance, eq. 9;
``info["cost_of_transport"]`` at the episode's end), survival (not terminated by a fall before
the time limit) and the length in steps. Each metric is reported as its mean with a 95 %
confidence interval: Student's t for the means, Wilson's score interval for the survival rate
(:mod:`hexrun_gym.eval.stats`).
An episode whose distance is not positive has no finite COT; the COT mean is over the others
(``n`` says how many). With ``success`` (a task's :meth:`hexrun_gym.eval.tasks.Task.success`: the
terrain task's is "survived at a mean speed >= 0.6") the metrics add ``success``, a rate with
Wilson's interval, the task's main metric::

    from hexrun_gym.eval.tasks import TASKS
    evaluate(None, "HexRunTerrain-v2", 100, 10_000, success=TASKS["terrain"].success)["metrics"]["success"]

The speed task with changing targets (``command_interval`` on, ``HexRunSpeed-v4``) adds its main
metric, ``tracking_error``: the mean over the episode's H decisions (H = ``max_episode_steps``) of
abs(ẋ̄_k − v*_k), the step's mean speed against the target in force for it, the transients after
each change included; a fall counts each of the H − n decisions it cut off as the error v* (of
the target in force at the fall), that of standing still (:func:`tracking_error`).

``hexrun baseline`` (:mod:`hexrun_gym.cli.baseline`) scores the zero action on every condition of :data:`CONDITIONS` (flat
ground, rough terrain with pushes, steps only, pushes only, speed tracking; in the fixed-step mode,
a new action every 0.05 for 1000 steps, :data:`hexrun_gym.envs.CONTROL_DT`), prints a table and
writes ``baseline.json`` and ``baseline.png``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexrun_gym.envs import CONTROL_DT
from hexrun_gym.eval.stats import mean_ci, wilson_ci

Policy = Callable[[Any], Any]
#: A task's success rule: (survived flags, mean speeds) of episodes -> 1.0 / 0.0 per episode.
Success = Callable[[Any, Any], np.ndarray]

_TERRAIN: dict[str, Any] = {**CONTROL_DT, "healthy_reward": 1.0}

#: Conditions of ``hexrun baseline``: name → (env id, keyword arguments of gymnasium.make).
CONDITIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "flat": ("HexRun-v2", {**CONTROL_DT}),
    "terrain": ("HexRunTerrain-v2", {**_TERRAIN}),
    "steps": ("HexRunTerrain-v2", {**_TERRAIN, "impulse_force": 0.0}),
    "impulses": ("HexRunTerrain-v2", {**_TERRAIN, "max_step_height": 0.0}),
    "speed": ("HexRunSpeed-v4", {**CONTROL_DT, "tracking": "speed", "command_interval": (0, 0)}),
}

#: Metric names of :func:`evaluate`, in table order; the speed task adds ``speed_error``
#: (|mean speed − target speed| of each episode) with one target per episode, ``tracking_error``
#: with changing targets.
METRICS = ("return", "mean_speed", "cost_of_transport", "survival", "length")

#: The JSON schema version of :func:`evaluate`'s result.
SCHEMA = "hexrun.evaluation/1"


def zero_policy(action_space: Any) -> Policy:
    """The zero action: exactly the paper's open-loop feedforward gait."""
    zero = np.zeros(action_space.shape, dtype=action_space.dtype)
    return lambda obs: zero


def changing_commands(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> bool:
    """Whether ``env_id`` made with ``env_kwargs`` changes its target within the episode (the
    speed task's ``command_interval`` on): then :func:`evaluate` reports ``tracking_error``."""
    import gymnasium as gym

    import hexrun_gym  # noqa: F401  (registers the ids)

    kw = {**gym.spec(env_id).kwargs, **dict(env_kwargs or {})}
    return float(tuple(kw.get("command_interval") or (0, 0))[1]) > 0


def horizon(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> int:
    """The episode's decisions without a fall: ``max_episode_steps`` (the kwargs' or the id's)."""
    import gymnasium as gym

    kw = dict(env_kwargs or {})
    return int(kw.get("max_episode_steps") or gym.spec(env_id).max_episode_steps or 1000)


def tracking_error(error_sum: Any, steps: Any, terminated: Any, last_target: Any, h: int) -> Any:
    """The episode's mean tracking error over its ``h`` decisions: the sum of the decisions'
    abs(ẋ̄ − v*) over the ``steps`` taken, plus, after a fall, ``last_target`` for each of the
    h − steps decisions lost, over h (scalars or arrays)."""
    lost = np.where(terminated, np.maximum(h - np.asarray(steps), 0), 0)
    return (np.asarray(error_sum) + lost * np.asarray(last_target)) / h


def run_episode(env: Any, policy: Policy, seed: int) -> dict[str, float]:
    """One episode from ``env.reset(seed=seed)`` to termination or truncation."""
    obs, info = env.reset(seed=seed)
    x0, t0 = float(info["x_position"]), float(info["time"])
    ret, steps, terminated, truncated = 0.0, 0, False, False
    errors = 0.0
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        ret += float(reward)
        steps += 1
        if "target_speed" in info:
            errors += abs(float(info["x_velocity"]) - float(info["target_speed"]))
    dx, dt = float(info["x_position"]) - x0, float(info["time"]) - t0
    cot = float(info["cost_of_transport"])
    speed = dx / dt if dt > 0 else 0.0
    row = {
        "return": ret,
        "mean_speed": speed,
        "cost_of_transport": cot if math.isfinite(cot) and dx > 0 else float("nan"),
        "survived": float(not terminated),
        "length": float(steps),
        "distance": dx,
    }
    if "target_speed" in info:
        spec = env.spec
        if spec is not None and changing_commands(spec.id, spec.kwargs):
            # Changing targets: the decisions' errors against the target in force.
            h = int(spec.max_episode_steps or steps)
            row["tracking_error"] = float(tracking_error(errors, steps, terminated, float(info["target_speed"]), h))
        else:
            # One target: how far the episode's mean speed is from it.
            row["speed_error"] = abs(speed - float(info["target_speed"]))
    return row


def batch_rollout(
    policy: Policy,
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: Mapping[str, Any] | None = None,
    success: Success | None = None,
) -> dict[str, np.ndarray]:
    """The first episode from each seed, all at once in one native batch (``gymnasium.make_vec``;
    member i is bit for bit the single env seeded ``seeds[i]``, so the values equal those of
    :func:`run_episode`). ``policy`` maps the (n, obs) batch to (n, act) actions. Returns arrays of
    shape (n,): survived, length, mean_speed, cost_of_transport (NaN without forward progress),
    speed_error (NaN outside the speed task and with changing targets), return; with changing
    targets also tracking_error; with ``success`` (a task's rule) also success."""
    import gymnasium as gym

    import hexrun_gym  # noqa: F401  (registers the ids)

    n = len(seeds)
    env = gym.make_vec(env_id, num_envs=n, **dict(env_kwargs or {}))
    try:
        # The hexrun batch takes one seed per member.
        obs, info = env.reset(seed=[int(x) for x in seeds])  # type: ignore[arg-type]
        x0, t0 = info["x_position"].copy(), info["time"].copy()
        done = np.zeros(n, bool)
        out = {k: np.full(n, np.nan) for k in ("survived", "x", "t", "cot", "target")}
        steps, ret, errors = np.zeros(n), np.zeros(n), np.zeros(n)
        fell = np.zeros(n, bool)
        while not done.all():
            obs, reward, term, trunc, info = env.step(np.asarray(policy(obs), dtype=np.float32))
            steps += ~done
            ret += np.where(done, 0.0, reward)
            if "target_speed" in info:
                errors += np.where(done, 0.0, np.abs(info["x_velocity"] - info["target_speed"]))
            new = (term | trunc) & ~done
            if new.any():
                out["survived"][new] = (~term[new]).astype(float)
                fell[new] = term[new]
                out["x"][new] = info["x_position"][new]
                out["t"][new] = info["time"][new]
                out["cot"][new] = info["cost_of_transport"][new]
                if "target_speed" in info:
                    out["target"][new] = info["target_speed"][new]
                done |= new
    finally:
        env.close()
    dx, dt = out["x"] - x0, out["t"] - t0
    speed = np.where(dt > 0, dx / np.where(dt > 0, dt, 1.0), 0.0)
    res = {
        "survived": out["survived"],
        "length": steps,
        "mean_speed": speed,
        "cost_of_transport": np.where(np.isfinite(out["cot"]) & (dx > 0), out["cot"], np.nan),
        "speed_error": np.abs(speed - out["target"]),
        "return": ret,
    }
    if changing_commands(env_id, env_kwargs):
        # The episode's mean speed against its last target means nothing with changing targets.
        res["speed_error"] = np.full(n, np.nan)
        res["tracking_error"] = tracking_error(errors, steps, fell, out["target"], horizon(env_id, env_kwargs))
    if success is not None:
        res["success"] = np.asarray(success(res["survived"], speed), float)
    return res


def evaluate(
    policy: Policy | None = None,
    env_id: str = "HexRun-v2",
    episodes: int = 100,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    name: str | None = None,
    max_episode_steps: int | None = None,
    progress: bool = False,
    success: Success | None = None,
) -> dict[str, Any]:
    """Scores ``policy`` (obs → action; None: the zero action) on ``episodes`` episodes of
    ``env_id`` made with ``env_kwargs``, episode i seeded ``seed + i``. Returns a JSON-ready dict:
    the settings, ``metrics`` (each metric of :data:`METRICS` with ``mean``, ``ci95`` = [lo, hi],
    ``n``; ``std`` for the means; ``success`` too with a task's ``success`` rule) and
    ``episodes_data`` (the per-episode values)."""
    import gymnasium as gym

    import hexrun_gym  # noqa: F401  (registers the ids)

    if episodes < 1:
        raise ValueError(f"episodes = {episodes}: allowed >= 1")
    kwargs = dict(env_kwargs or {})
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    env = gym.make(env_id, **kwargs)
    pol = policy if policy is not None else zero_policy(env.action_space)
    rows = []
    t_start = time.perf_counter()
    it: Any = range(episodes)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"{name or env_id}", unit="ep", leave=False)
    try:
        for i in it:
            rows.append(run_episode(env, pol, seed + i))
    finally:
        env.close()
    col = {k: [r[k] for r in rows] for k in rows[0]}
    if success is not None:
        col["success"] = [float(v) for v in success(col["survived"], col["mean_speed"])]
    metrics = {
        "return": mean_ci(col["return"]),
        "mean_speed": mean_ci(col["mean_speed"]),
        "cost_of_transport": mean_ci(col["cost_of_transport"]),
        "survival": wilson_ci(int(sum(col["survived"])), len(rows)),
        "length": mean_ci(col["length"]),
    }
    if "speed_error" in col:
        metrics["speed_error"] = mean_ci(col["speed_error"])
    if "tracking_error" in col:
        metrics["tracking_error"] = mean_ci(col["tracking_error"])
    if "success" in col:
        metrics["success"] = wilson_ci(int(sum(col["success"])), len(rows))
    return {
        "schema": SCHEMA,
        "name": name or env_id,
        "env_id": env_id,
        "env_kwargs": {k: v for k, v in kwargs.items()},
        "policy": "zero action (open-loop gait)" if policy is None else getattr(policy, "__name__", "policy"),
        "episodes": episodes,
        "seed": seed,
        "metrics": metrics,
        "episodes_data": {
            k: [None if isinstance(v, float) and math.isnan(v) else v for v in vs] for k, vs in col.items()
        },
        "seconds": round(time.perf_counter() - t_start, 3),
    }


def _fmt(m: Mapping[str, Any], digits: int = 3) -> str:
    if m["mean"] is None:
        return "n/a"
    lo, hi = m["ci95"]
    return f"{m['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def table(results: Sequence[Mapping[str, Any]]) -> str:
    """A plain-text table of results (mean [95 % CI])."""
    head = ["condition", "env", "return", "mean speed", "COT", "survival", "length"]
    rows = [head]
    for r in results:
        m = r["metrics"]
        rows.append(
            [
                r["name"],
                r["env_id"],
                _fmt(m["return"], 1),
                _fmt(m["mean_speed"]),
                _fmt(m["cost_of_transport"]),
                _fmt(m["survival"], 2),
                _fmt(m["length"], 0),
            ]
        )
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def plot(results: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """Bar charts of each metric with its 95 % interval, one bar per condition."""
    from hexrun_gym.optional import require

    matplotlib = require("matplotlib", "the baseline plot")

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [r["name"] for r in results]
    fig, axes = plt.subplots(1, len(METRICS), figsize=(2.4 * len(METRICS), 3.0), constrained_layout=True)
    labels = {
        "return": "return",
        "mean_speed": "mean speed",
        "cost_of_transport": "COT",
        "survival": "survival rate",
        "length": "episode length",
    }
    for ax, key in zip(axes, METRICS):
        means: list[float] = []
        err: list[list[float]] = [[], []]
        for r in results:
            m = r["metrics"][key]
            mu = m["mean"] if m["mean"] is not None else float("nan")
            lo, hi = (v if v is not None else mu for v in m["ci95"])
            means.append(mu)
            err[0].append(max(0.0, mu - lo))
            err[1].append(max(0.0, hi - mu))
        ax.bar(range(len(names)), means, yerr=err, capsize=3, color="tab:blue", alpha=0.8)
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right")
        ax.set_title(labels[key], fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle("Open-loop baseline (zero action), mean and 95 % CI", fontsize=9)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def select(env: str | None) -> dict[str, tuple[str, dict[str, Any]]]:
    """The conditions for ``--env``: all, one condition by name, or every condition of an id
    (an id without a condition is used as is)."""
    if env is None:
        return dict(CONDITIONS)
    if env in CONDITIONS:
        return {env: CONDITIONS[env]}
    chosen = {k: v for k, v in CONDITIONS.items() if v[0] == env}
    return chosen or {env: (env, {})}
