"""One episode of the speed task with changing targets: the target in force, and the speed of
each decision under the open-loop schedule (the best constant action for the target in force,
switched when it changes) and under the shipped policy, against time, on the same seed::

    python -m training.speed_episode docs/training/speed_episode.png --seed 1000000
    python -m training.speed_episode --table      # the four controllers on 500 held-out seeds

Each step's mean speed ẋ̄ is drawn as a horizontal segment over the step's duration; the legend
gives each controller's tracking error on this episode (hexrun_gym.eval.evaluate).

``--table`` scores the paper gait, the open-loop schedule, the hand-written frequency feedback
(:class:`hexrun_gym.eval.open_loop.FrequencyFeedback`) and the shipped policy on the held-out seeds
and checks that the reward and the metric agree: per seed, return + 50 · tracking error is the sum
of the seed's targets, the same for every controller that does not fall, so on every seed the
controllers rank by return exactly in reverse of their tracking error.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def episode(policy: Callable[[Any], Any], env_id: str, env_kwargs: dict[str, Any], seed: int) -> dict[str, np.ndarray]:
    """The decisions of one episode: start and end times, mean speed and target of each."""
    import gymnasium as gym

    import hexrun_gym  # noqa: F401  (registers the ids)

    env = gym.make(env_id, **env_kwargs)
    obs, info = env.reset(seed=seed)
    rows: list[tuple[float, float, float, float]] = []
    done = False
    while not done:
        t0 = float(info["time"])
        obs, _, term, trunc, info = env.step(policy(obs))
        rows.append((t0, float(info["time"]), float(info["x_velocity"]), float(info["target_speed"])))
        done = term or trunc
    env.close()
    a = np.asarray(rows)
    return {"t0": a[:, 0], "t1": a[:, 1], "v": a[:, 2], "target": a[:, 3]}


def _steps(ax: Any, e: dict[str, np.ndarray], key: str, **kw: Any) -> None:
    t = np.stack([e["t0"], e["t1"]], 1).ravel()
    y = np.repeat(e[key], 2)
    ax.plot(t, y, **kw)


def table(episodes: int = 500) -> None:
    """Prints each controller's tracking error, survival and mean speed (mean [95 % CI]) and the
    agreement of return and metric."""
    from hexrun_gym.eval import open_loop, pretrained
    from hexrun_gym.eval.evaluate import evaluate

    pol = pretrained.load("speed")
    sched = open_loop.load("speed")
    runs: dict[str, Any] = {
        "paper gait (zero action)": None,
        "open-loop schedule": sched.act,
        "frequency feedback": open_loop.FrequencyFeedback(sched).act,
        "trained policy": pol.act,
    }
    res = {
        k: evaluate(f, pol.env_id, episodes, pretrained.TEST_SEED_BASE, pol.env_kwargs, name=k) for k, f in runs.items()
    }

    def cell(m: dict[str, Any], d: int) -> str:
        return f"{m['mean']:.{d}f} [{m['ci95'][0]:.{d}f}, {m['ci95'][1]:.{d}f}]"

    print(f"| {episodes} held-out seeds | tracking error (main) | survival | mean speed | return |")
    print("|---|---|---|---|---|")
    for k, r in res.items():
        m = r["metrics"]
        print(
            f"| {k} | {cell(m['tracking_error'], 4)} | {cell(m['survival'], 3)} | {cell(m['mean_speed'], 3)}"
            f" | {cell(m['return'], 1)} |"
        )
    sums = {
        k: np.asarray(r["episodes_data"]["return"]) + 50 * np.asarray(r["episodes_data"]["tracking_error"])
        for k, r in res.items()
    }
    alive = np.all([np.asarray(r["episodes_data"]["survived"]) == 1 for r in res.values()], axis=0)
    first = next(iter(sums.values()))
    spread = max(float(np.max(np.abs(v[alive] - first[alive]))) for v in sums.values())
    print(
        f"\nreturn + 50 · tracking error per seed, across the controllers: max difference {spread:.2e} ({alive.sum()} seeds without a fall)"
    )


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path, nargs="?")
    p.add_argument("--seed", type=int, default=1_000_000)
    p.add_argument("--table", action="store_true", help="score the four controllers on the held-out seeds")
    p.add_argument("--episodes", type=int, default=500)
    a = p.parse_args(argv)
    if a.table:
        table(a.episodes)
    if a.out is None:
        return

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hexrun_gym.eval import open_loop, pretrained

    pol = pretrained.load("speed")
    sched = open_loop.load("speed")
    runs = {"open-loop schedule": (sched.act, "tab:orange"), "trained policy": (pol.act, "tab:blue")}
    fig, ax = plt.subplots(figsize=(7.5, 3.0), constrained_layout=True)
    target = None
    for name, (act, colour) in runs.items():
        e = episode(act, pol.env_id, pol.env_kwargs, a.seed)
        err = float(np.abs(e["v"] - e["target"]).sum() / 50)
        _steps(ax, e, "v", color=colour, lw=1.2, label=f"{name} (tracking error {err:.4f})")
        target = e
    assert target is not None
    _steps(ax, target, "target", color="k", lw=1.5, ls="--", label="target v* in force")
    ax.set_xlabel("time (sqrt(h0/g))")
    ax.set_ylabel("step mean speed (sqrt(g h0))")
    ax.set_title(f"{pol.env_id}, seed {a.seed}: a new target every 8 to 16 decisions", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
