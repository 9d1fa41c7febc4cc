"""Shipped trained policies, one per task, and their comparison with the open-loop gaits.

::

    from hexrun_gym.eval import pretrained
    pol = pretrained.load("terrain")          # also "speed", "efficient"
    env = gymnasium.make(pol.env_id, **pol.env_kwargs)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(pol.act(obs))          # deterministic; one observation or a batch

A policy file (``hexrun_gym/data/pretrained/<task>/policy.npz``, written by ``training.fast``)
holds the actor's weights (a tanh MLP), the observation normalisation statistics, the open-loop
action it is a residual on (the task's best open-loop gait) and the training configuration.
Acting is plain numpy: torch is needed to train, not to run a shipped policy.

``hexrun evaluate --pretrained TASK`` scores the paper gait, the best open-loop gait and the shipped
policy with :func:`hexrun_gym.eval.evaluate.evaluate` on the same seeds (:func:`compare`);
``--ladder`` does so at every level of the task's terrain ladder, the open-loop column then the
constant gait tuned at that level (:func:`ladder`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: Where the shipped policies are.
DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "pretrained"
#: The held-out seeds of the README tables: episode i is seeded TEST_SEED_BASE + i.
TEST_SEED_BASE = 1_000_000


class Policy:
    """A trained policy: ``act(obs)`` = clip(open-loop action + MLP(normalised obs), -1, 1).
    ``env_id`` and ``env_kwargs`` are the env it was trained on, at the latest id (a policy trained
    on an out-of-date id runs on its latest id with the settings that reproduce it,
    :func:`hexrun_gym.envs.latest`)."""

    def __init__(
        self, meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray], obs_stats: tuple[np.ndarray, np.ndarray] | None
    ) -> None:
        self.meta = dict(meta)
        self.task = str(meta.get("task", ""))
        from hexrun_gym.envs import latest

        self.env_id, self.env_kwargs = latest(str(meta["env_id"]), dict(meta.get("env_kwargs") or {}))
        n = sum(1 for k in arrays if k.startswith("W"))
        self._layers = [
            (np.asarray(arrays[f"W{k}"], np.float64), np.asarray(arrays[f"b{k}"], np.float64)) for k in range(n)
        ]
        if meta.get("activation", "tanh") != "tanh":
            raise ValueError(f"activation {meta.get('activation')!r}: allowed 'tanh'")
        self._clip = float(meta.get("obs_clip", 10.0))
        self._mean: np.ndarray | None = None
        self._std: np.ndarray | None = None
        if obs_stats is not None:
            self._mean = np.asarray(obs_stats[0], np.float64)
            self._std = np.sqrt(np.asarray(obs_stats[1], np.float64) + 1e-8)
        self.open_loop: Any = None
        if meta.get("open_loop"):
            from hexrun_gym.eval.open_loop import OpenLoopPolicy

            self.open_loop = OpenLoopPolicy(meta["open_loop"])
        self.obs_dim = self._layers[0][0].shape[1]
        self.act_dim = self._layers[-1][0].shape[0]
        self.__name__ = f"trained ({self.task})"

    def act(self, obs: Any) -> np.ndarray:
        """The deterministic action for one observation (obs_dim,) or a batch (n, obs_dim)."""
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1] != self.obs_dim or o.ndim not in (1, 2):
            raise ValueError(f"obs of shape {o.shape}: expected ({self.obs_dim},) or (n, {self.obs_dim})")
        x = o
        if self._mean is not None and self._std is not None:
            x = np.clip((o - self._mean) / self._std, -self._clip, self._clip)
        for k, (w, b) in enumerate(self._layers):
            x = x @ w.T + b
            if k < len(self._layers) - 1:
                x = np.tanh(x)
        if self.open_loop is not None:
            x = x + self.open_loop.act(o)
        return np.clip(x, -1.0, 1.0).astype(np.float32)

    __call__ = act


def load_file(path: str | Path) -> Policy:
    """A policy from a ``policy.npz`` of ``training.fast``."""
    with np.load(Path(path)) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        arrays = {k: z[k] for k in z.files if k not in ("meta", "obs_mean", "obs_var")}
        stats = (z["obs_mean"], z["obs_var"]) if "obs_mean" in z.files else None
    return Policy(meta, arrays, stats)


def available() -> list[str]:
    """The tasks with a shipped policy."""
    return sorted(p.parent.name for p in DATA_DIR.glob("*/policy.npz"))


def load(task: str) -> Policy:
    """The shipped policy of ``task`` (terrain, speed or efficient)."""
    path = DATA_DIR / task / "policy.npz"
    if not path.exists():
        raise ValueError(f"task {task!r}: no shipped policy (available: {', '.join(available()) or 'none'})")
    return load_file(path)


def compare(
    task: str,
    episodes: int = 500,
    seed_base: int = TEST_SEED_BASE,
    *,
    policy: Policy | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """The paper gait (zero action), the best open-loop gait and the trained policy, each scored
    by :func:`hexrun_gym.eval.evaluate.evaluate` on episodes seeded ``seed_base + i``. Returns
    ``{"task", "env_id", "env_kwargs", "episodes", "seed_base", "results": {"paper_gait": M,
    "open_loop_best": M, "trained": M}}`` with M the evaluations' ``metrics``."""
    from hexrun_gym.eval import open_loop
    from hexrun_gym.eval.evaluate import evaluate
    from hexrun_gym.eval.tasks import get

    t = get(task)
    pol = policy if policy is not None else load(task)
    ol = open_loop.load(task)
    kw = pol.env_kwargs
    runs = {"paper_gait": None, "open_loop_best": ol.act, "trained": pol.act}
    success = t.success if t.min_speed is not None else None
    results = {
        name: evaluate(p, pol.env_id, episodes, seed_base, kw, name=name, progress=progress, success=success)["metrics"]
        for name, p in runs.items()
    }
    return {
        "task": task,
        "env_id": pol.env_id,
        "env_kwargs": kw,
        "episodes": episodes,
        "seed_base": seed_base,
        "main_metric": _main_metric(task),
        "results": results,
    }


#: The columns of every comparison, in order, with their labels.
COLUMNS = {
    "paper_gait": "paper gait (zero action)",
    "open_loop_best": "best open-loop gait",
    "trained": "trained policy",
}


def ladder(
    task: str = "terrain",
    episodes: int = 500,
    seed_base: int = TEST_SEED_BASE,
    *,
    policy: Policy | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """At every level h of the task's ladder (:attr:`hexrun_gym.eval.tasks.Task.ladder`): the paper
    gait, the constant gait tuned at that level (:func:`hexrun_gym.eval.open_loop.load_level`) and
    the trained policy (the shipped one, or ``policy``), each scored by
    :func:`hexrun_gym.eval.evaluate.evaluate` on episodes seeded ``seed_base + i`` in the env made
    with the level's settings. Returns ``{"task", "episodes", "seed_base", "main_metric",
    "levels": [{"max_step_height": h, "env_id", "env_kwargs", "results": {"paper_gait": M,
    "open_loop_best": M, "trained": M}}, ...]}``, M an evaluation's ``metrics``."""
    from hexrun_gym.eval import open_loop
    from hexrun_gym.eval.evaluate import evaluate
    from hexrun_gym.eval.tasks import get

    t = get(task)
    if not t.ladder:
        raise ValueError(f"task {task!r} has no ladder (allowed: terrain)")
    pol = policy if policy is not None else load(task)
    success = t.success if t.min_speed is not None else None
    levels = []
    for h in t.ladder:
        kw = {**pol.env_kwargs, **t.level_kwargs(h)}
        runs = {"paper_gait": None, "open_loop_best": open_loop.load_level(task, h).act, "trained": pol.act}
        results = {
            name: evaluate(
                p, pol.env_id, episodes, seed_base, kw, name=f"{name} ±{h:g}", progress=progress, success=success
            )["metrics"]
            for name, p in runs.items()
        }
        levels.append({"max_step_height": h, "env_id": pol.env_id, "env_kwargs": kw, "results": results})
    return {"task": task, "episodes": episodes, "seed_base": seed_base, "main_metric": t.metric, "levels": levels}


def ladder_table(report: Mapping[str, Any]) -> str:
    """A markdown table of a :func:`ladder` report: per level and column the main metric, survival,
    mean speed and COT (mean [95 % CI])."""
    main = str(report.get("main_metric") or "success")
    keys = [(main, 3), ("survival", 3), ("mean_speed", 3), ("cost_of_transport", 4)]
    head = (
        f"| steps up to ±h (h0) | {report['episodes']} held-out seeds | {main} (main) | survival | mean speed | COT |"
    )
    lines = [head, "|---|---|---|---|---|---|"]
    for lv in report["levels"]:
        for c, label in COLUMNS.items():
            m = lv["results"][c]
            cells = [_cell(m[k], d) if k in m else "—" for k, d in keys]
            lines.append(f"| {lv['max_step_height']:g} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def separated(a: Mapping[str, Any], b: Mapping[str, Any], higher_is_better: bool = True) -> bool:
    """Whether metric ``a``'s 95 % interval lies entirely on the better side of ``b``'s."""
    (alo, ahi), (blo, bhi) = a["ci95"], b["ci95"]
    return bool(alo > bhi) if higher_is_better else bool(ahi < blo)


def ladder_verdicts(report: Mapping[str, Any]) -> list[str]:
    """One line per level: whether the trained policy's interval of the main metric lies above
    both baselines' (the ladder's target from ±0.35 up)."""
    main = str(report.get("main_metric") or "success")
    out = []
    for lv in report["levels"]:
        r = lv["results"]
        above = [c for c in ("paper_gait", "open_loop_best") if separated(r["trained"][main], r[c][main])]
        word = "above both baselines" if len(above) == 2 else f"above {', '.join(above) or 'neither baseline'}"
        out.append(f"±{lv['max_step_height']:g}: trained {main} {r['trained'][main]['mean']:.3f}, {word}")
    return out


def plot_ladder(report: Mapping[str, Any], path: str | Path) -> Path:
    """Success and survival against the step height, one line per column with its 95 % interval
    (the matplotlib extra)."""
    from hexrun_gym.optional import require

    matplotlib = require("matplotlib", "the ladder plot")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    main = str(report.get("main_metric") or "success")
    hs = [lv["max_step_height"] for lv in report["levels"]]
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.2), constrained_layout=True, sharey=True)
    for ax, key in zip(axes, (main, "survival")):
        for c, label in COLUMNS.items():
            ms = [lv["results"][c][key] for lv in report["levels"]]
            mu = np.array([m["mean"] for m in ms], float)
            lo = np.array([m["ci95"][0] for m in ms], float)
            hi = np.array([m["ci95"][1] for m in ms], float)
            (line,) = ax.plot(hs, mu, marker="o", label=label)
            ax.fill_between(hs, lo, hi, color=line.get_color(), alpha=0.2)
        ax.set_xlabel("steps up to ±h (h0)")
        ax.set_title(f"{key} ({report['episodes']} held-out seeds, 95 % CI)", fontsize=9)
        ax.set_ylim(0.0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower left")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _main_metric(task: str) -> str:
    from hexrun_gym.eval.tasks import get

    return get(task).metric


def table(report: Mapping[str, Any]) -> str:
    """A markdown table of a :func:`compare` report: one row per metric, mean [95 % CI]."""
    labels = {
        "success": "success (survived at mean speed >= 0.6)",
        "survival": "survival",
        "tracking_error": "tracking error, mean abs(ẋ̄ − v*) per decision",
        "speed_error": "speed error abs(v̄ − v*)",
        "cost_of_transport": "COT",
        "mean_speed": "mean speed",
        "return": "return",
        "length": "episode length (decisions)",
    }
    cols = {
        "paper_gait": "paper gait (zero action)",
        "open_loop_best": "best open-loop gait",
        "trained": "trained policy",
    }
    res = report["results"]
    main = str(report.get("main_metric") or "return")
    keys = [main] + [k for k in labels if k != main and all(k in res[c] for c in cols)]
    lines = [
        "| " + f"{report['episodes']} held-out seeds, mean [95 % CI] | " + " | ".join(cols.values()) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for k in keys:
        if not all(k in res[c] for c in cols):
            continue
        digits = {
            "return": 1,
            "length": 1,
            "survival": 3,
            "speed_error": 4,
            "tracking_error": 4,
            "cost_of_transport": 4,
        }.get(k, 3)

        cells = [_cell(res[c][k], digits) for c in cols]
        name = labels[k] + (" (main)" if k == main else "")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cell(m: Mapping[str, Any], digits: int) -> str:
    if m["mean"] is None:
        return "—"
    lo, hi = m["ci95"]
    return f"{m['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def report(
    task: str, episodes: int = 500, seed_base: int = TEST_SEED_BASE, as_json: bool = False, ladder_mode: bool = False
) -> dict[str, Any]:
    """Runs :func:`compare` and prints its table (or, with ``as_json``, one JSON object
    ``{"task", ..., "results": {"paper_gait": M, "open_loop_best": M, "trained": M}}``); with
    ``ladder_mode`` :func:`ladder` and its table (or its JSON object ``{"task", "levels": [...]}``)."""
    if ladder_mode:
        lad = ladder(task, episodes, seed_base, progress=not as_json)
        if as_json:
            print(json.dumps(lad))
        else:
            print(f"{task} ladder: seeds {seed_base} + i, i < {episodes} at every level\n")
            print(ladder_table(lad))
            print("\n" + "\n".join(ladder_verdicts(lad)))
        return lad
    rep = compare(task, episodes, seed_base, progress=not as_json)
    if as_json:
        print(json.dumps(rep))
    else:
        print(f"{task}: {rep['env_id']} {rep['env_kwargs'] or ''}, seeds {seed_base} + i, i < {episodes}\n")
        print(table(rep))
    return rep
