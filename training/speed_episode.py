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
controllers rank by return exactly in reverse of their tracking error; then each controller's
speed error by the decisions since the change.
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
        f"\nreturn + 50 · tracking error per seed, across the controllers: max difference {spread:.2e}"
        f" ({alive.sum()} seeds without a fall)"
    )
    te = {k: np.asarray(r["episodes_data"]["tracking_error"]) for k, r in res.items()}
    ret = {k: np.asarray(r["episodes_data"]["return"]) for k, r in res.items()}
    a, b = "trained policy", "open-loop schedule"
    agree = np.mean((te[a] < te[b]) == (ret[a] > ret[b]))
    print(
        f"seeds where the policy's error is below the schedule's: {np.mean(te[a] < te[b]):.3f};"
        f" where its return is above: {np.mean(ret[a] > ret[b]):.3f}; the two agree on {agree:.3f} of the seeds"
    )
    ages = by_age({k: f for k, f in runs.items() if f is not None}, pol.env_id, pol.env_kwargs, episodes)
    print("\n| mean abs(ẋ̄ − v*) by decisions since the change | " + " | ".join(ages) + " |")
    print("|---" * (len(ages) + 1) + "|")
    labels = [f"{k}" if k < AGES - 1 else f"{k}+" for k in range(AGES)]
    for j, lab in enumerate(labels):
        print(f"| {lab} | " + " | ".join(f"{v[j]:.4f}" for v in ages.values()) + " |")


#: Decisions since the change shown by :func:`by_age`: 0, 1, ..., AGES - 2 and the rest.
AGES = 5


def by_age(runs: dict[str, Any], env_id: str, env_kwargs: dict[str, Any], episodes: int) -> dict[str, np.ndarray]:
    """Each controller's mean speed error abs(ẋ̄ − v*) by the decisions since the target in force came
    in force (0: the decision of the change, or the first), on the held-out seeds (one native batch;
    decisions after a fall are left out)."""
    import gymnasium as gym

    from hexrun_gym.eval import pretrained

    out: dict[str, np.ndarray] = {}
    seeds = [pretrained.TEST_SEED_BASE + i for i in range(episodes)]
    for name, act in runs.items():
        env = gym.make_vec(env_id, num_envs=episodes, **env_kwargs)
        obs, _ = env.reset(seed=seeds)  # type: ignore[arg-type]
        sums, counts = np.zeros(AGES), np.zeros(AGES)
        age = np.zeros(episodes, int)
        last = np.full(episodes, np.nan)
        done = np.zeros(episodes, bool)
        while not done.all():
            obs, _, term, trunc, info = env.step(np.asarray(act(obs), np.float32))
            target = np.asarray(info["target_speed"])
            age = np.where(target == last, age + 1, 0)
            last = target
            k = np.minimum(age, AGES - 1)
            err = np.abs(np.asarray(info["x_velocity"]) - target)
            np.add.at(sums, k[~done], err[~done])
            np.add.at(counts, k[~done], 1)
            done |= term | trunc
        env.close()
        out[name] = sums / np.maximum(counts, 1)
    return out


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
