"""Scoring policies on the hexrun environments, and ``hexrun baseline``.

:func:`evaluate` is the one scoring path: the zero-action baseline (the paper's open-loop gait)
and trained agents are scored by the same code, on the same seeds::

    from hexrun_gym.baseline import evaluate
    base = evaluate(None, "HexRunTerrain-v2", episodes=100, seed=10_000)
    agent = evaluate(lambda obs: model.predict(obs, deterministic=True)[0], "HexRunTerrain-v2",
                     episodes=100, seed=10_000)

Episode ``i`` is reset with ``seed + i``. Per episode: the return (sum of rewards), the mean speed
(distance / simulated time), the cost of transport (positive actuator work / distance, eq. 9;
``info["cost_of_transport"]`` at the episode's end), survival (not terminated by a fall before
the time limit) and the length in steps. Each metric is reported as its mean with a 95 %
confidence interval: Student's t for the means, Wilson's score interval for the survival rate.
An episode whose distance is not positive has no finite COT; the COT mean is over the others
(``n`` says how many).

``hexrun baseline`` scores the zero action on every condition of :data:`CONDITIONS` (flat
ground, rough terrain with pushes, steps only, pushes only, speed tracking; in the fixed-step mode,
a new action every 0.05 for 1000 steps, :data:`hexrun_gym.envs.CONTROL_DT`), prints a table and
writes ``baseline.json`` and ``baseline.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexrun_gym.cli import command, output_dir
from hexrun_gym.envs import CONTROL_DT

Policy = Callable[[Any], Any]

_TERRAIN: dict[str, Any] = {**CONTROL_DT, "healthy_reward": 1.0}

#: Conditions of ``hexrun baseline``: name → (env id, keyword arguments of gymnasium.make).
CONDITIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "flat": ("HexRun-v2", {**CONTROL_DT}),
    "terrain": ("HexRunTerrain-v2", {**_TERRAIN}),
    "steps": ("HexRunTerrain-v2", {**_TERRAIN, "impulse_force": 0.0}),
    "impulses": ("HexRunTerrain-v2", {**_TERRAIN, "max_step_height": 0.0}),
    "speed": ("HexRunSpeed-v3", {**CONTROL_DT, "tracking": "speed"}),
}

#: Metric names of :func:`evaluate`, in table order; the speed task adds ``speed_error``
#: (|mean speed − target speed| of each episode).
METRICS = ("return", "mean_speed", "cost_of_transport", "survival", "length")

#: The JSON schema version of :func:`evaluate`'s result.
SCHEMA = "hexrun.evaluation/1"

# Two-sided 97.5 % quantiles of Student's t for 1..30 degrees of freedom.
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip
_Z975 = 1.959963984540054


def t_quantile(df: int) -> float:
    """The 97.5 % quantile of Student's t with ``df`` degrees of freedom (table to 30, then the
    Cornish-Fisher expansion, accurate to 1e-4)."""
    if df < 1:
        return float("nan")
    if df <= 30:
        return _T975[df - 1]
    z = _Z975
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def mean_ci(values: Sequence[float]) -> dict[str, Any]:
    """Mean, sample standard deviation and the 95 % t interval of the finite values."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    n = len(v)
    if n == 0:
        return {"mean": None, "ci95": [None, None], "std": None, "n": 0}
    m = float(v.mean())
    if n == 1:
        return {"mean": m, "ci95": [m, m], "std": 0.0, "n": 1}
    s = float(v.std(ddof=1))
    h = t_quantile(n - 1) * s / math.sqrt(n)
    return {"mean": m, "ci95": [m - h, m + h], "std": s, "n": n}


def wilson_ci(successes: int, n: int) -> dict[str, Any]:
    """A rate with Wilson's 95 % score interval."""
    if n == 0:
        return {"mean": None, "ci95": [None, None], "n": 0}
    p, z = successes / n, _Z975
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    lo = 0.0 if successes == 0 else max(0.0, c - h)
    hi = 1.0 if successes == n else min(1.0, c + h)
    return {"mean": p, "ci95": [lo, hi], "n": n}


def zero_policy(action_space: Any) -> Policy:
    """The zero action: exactly the paper's open-loop feedforward gait."""
    zero = np.zeros(action_space.shape, dtype=action_space.dtype)
    return lambda obs: zero


def run_episode(env: Any, policy: Policy, seed: int) -> dict[str, float]:
    """One episode from ``env.reset(seed=seed)`` to termination or truncation."""
    obs, info = env.reset(seed=seed)
    x0, t0 = float(info["x_position"]), float(info["time"])
    ret, steps, terminated, truncated = 0.0, 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        ret += float(reward)
        steps += 1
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
        # The speed task: how far the episode's mean speed is from its target.
        row["speed_error"] = abs(speed - float(info["target_speed"]))
    return row


def batch_rollout(
    policy: Policy, env_id: str, seeds: Sequence[int], env_kwargs: Mapping[str, Any] | None = None
) -> dict[str, np.ndarray]:
    """The first episode from each seed, all at once in one native batch (``gymnasium.make_vec``;
    member i is bit for bit the single env seeded ``seeds[i]``, so the values equal those of
    :func:`run_episode`). ``policy`` maps the (n, obs) batch to (n, act) actions. Returns arrays of
    shape (n,): survived, length, mean_speed, cost_of_transport (NaN without forward progress),
    speed_error (NaN outside the speed task), return."""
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
        steps, ret = np.zeros(n), np.zeros(n)
        while not done.all():
            obs, reward, term, trunc, info = env.step(np.asarray(policy(obs), dtype=np.float32))
            steps += ~done
            ret += np.where(done, 0.0, reward)
            new = (term | trunc) & ~done
            if new.any():
                out["survived"][new] = (~term[new]).astype(float)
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
    return {
        "survived": out["survived"],
        "length": steps,
        "mean_speed": speed,
        "cost_of_transport": np.where(np.isfinite(out["cot"]) & (dx > 0), out["cot"], np.nan),
        "speed_error": np.abs(speed - out["target"]),
        "return": ret,
    }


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
) -> dict[str, Any]:
    """Scores ``policy`` (obs → action; None: the zero action) on ``episodes`` episodes of
    ``env_id`` made with ``env_kwargs``, episode i seeded ``seed + i``. Returns a JSON-ready dict:
    the settings, ``metrics`` (each metric of :data:`METRICS` with ``mean``, ``ci95`` = [lo, hi],
    ``n``; ``std`` for the means) and ``episodes_data`` (the per-episode values)."""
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
    metrics = {
        "return": mean_ci(col["return"]),
        "mean_speed": mean_ci(col["mean_speed"]),
        "cost_of_transport": mean_ci(col["cost_of_transport"]),
        "survival": wilson_ci(int(sum(col["survived"])), len(rows)),
        "length": mean_ci(col["length"]),
    }
    if "speed_error" in col:
        metrics["speed_error"] = mean_ci(col["speed_error"])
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


@command("baseline", help="score the zero-action open-loop gait on the envs (mean and 95 %% CI)")
def _baseline(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    p.add_argument("--env", default=None, help=f"an env id or a condition ({', '.join(CONDITIONS)}); default: all")
    p.add_argument("--episodes", type=int, default=100, help="episodes per condition (default 100)")
    p.add_argument("--seed", type=int, default=0, help="episode i is seeded seed + i (default 0)")
    p.add_argument("--out", type=output_dir, default="baseline", help="directory for baseline.json and baseline.png")
    p.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    p.add_argument("--no-plot", action="store_true", help="skip baseline.png")
    g = p.add_argument_group("the best open-loop gait (CMA-ES over the constant action, training seeds only)")
    g.add_argument("--optimize", metavar="TASK", help="tune the constant action of a task (terrain, speed, efficient)")
    g.add_argument(
        "--budget", type=int, default=300, help="candidates to score (per target speed for speed; default 300)"
    )
    g.add_argument("--seeds-per-candidate", type=int, default=64, help="training episodes per candidate (default 64)")
    g.add_argument("--validation-seeds", type=int, default=256, help="episodes of the final re-scoring (default 256)")
    g.add_argument("--actions", default=None, help="comma-separated components to tune (default all; others stay 0)")
    g.add_argument("--sigma0", type=float, default=0.3, help="CMA-ES initial step size (default 0.3)")
    g.add_argument(
        "--result", default=None, help="result file, resumed if it exists (default <out>/open_loop/<task>.json)"
    )

    def run(args: argparse.Namespace) -> int:
        if args.optimize:
            from hexrun_gym.open_loop import optimize

            result = Path(args.result) if args.result else Path(args.out) / "open_loop" / f"{args.optimize}.json"
            subset = [a.strip() for a in args.actions.split(",")] if args.actions else None
            doc = optimize(
                args.optimize,
                budget=args.budget,
                seeds=args.seeds_per_candidate,
                validation_seeds=args.validation_seeds,
                subset=subset,
                sigma0=args.sigma0,
                out=result,
                progress=not args.json,
                seed=args.seed or 1,
            )
            if args.json:
                print(json.dumps(doc))
            else:
                print(
                    f"{args.optimize}: best constant action {doc['action']} (validation {doc.get('validation')}); "
                    f"wrote {result}"
                )
            return 0
        results = []
        for name, (env_id, kw) in select(args.env).items():
            results.append(evaluate(None, env_id, args.episodes, args.seed, kw, name=name, progress=not args.json))
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        doc = {"schema": SCHEMA, "results": results}
        (out / "baseline.json").write_text(json.dumps(doc, indent=2) + "\n")
        if not args.no_plot:
            plot(results, out / "baseline.png")
        if args.json:
            print(json.dumps(doc, indent=2))
        else:
            print(table(results))
            print(f"\nwrote {out / 'baseline.json'}" + ("" if args.no_plot else f" and {out / 'baseline.png'}"))
        return 0

    return run


def _register_pretrained() -> None:
    from hexrun_gym import pretrained

    pretrained._register()


_register_pretrained()
