"""The training curve of a run as a small PNG: the mean return and episode length of the training
episodes (``progress.csv``, of either trainer: ``training.train`` or ``training.fast``), the
periodic evaluations (``evaluations.csv``: return, length, survival, speed) when there are any,
and the open-loop gaits of ``comparison.json`` (the paper gait and, for a ``training.main`` run,
the best open-loop gait) as dashed lines.

    python -m training.plot runs/terrain-... docs/training/terrain.png
    python -m training.plot runs/fast-terrain-... docs/training/fast-terrain.png
    python -m training.plot runs/makerun/ladder.json docs/figures/ladder.png   # a ladder report
"""

from __future__ import annotations

import argparse
import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _read(path: Path) -> list[dict[str, float]]:
    if not path.exists():
        return []
    with open(path) as f:
        rows = []
        for r in csv.DictReader(f):
            rows.append({k: float(v) if v not in ("", None) else float("nan") for k, v in r.items()})
        return rows


#: Labels and colours of the evaluation metrics the third panel can show.
EVAL_KEYS = {
    "survival": ("survival", "tab:green"),
    "mean_speed": ("mean speed", "tab:red"),
    "cost_of_transport": ("COT", "tab:purple"),
    "speed_error": ("speed error", "tab:brown"),
    "tracking_error": ("tracking error", "tab:olive"),
}


#: The columns of the two trainers' ``progress.csv``: stable-baselines3's logger
#: (``training.train``) and the fast trainer's (``training.fast``).
PROGRESS_COLUMNS = {
    "sb3": {"steps": "time/total_timesteps", "return": "rollout/ep_rew_mean", "length": "rollout/ep_len_mean"},
    "fast": {"steps": "timesteps", "return": "episode_return", "length": "episode_length"},
}

#: Labels of the comparison's policies (``comparison.json``), drawn as dashed lines.
BASELINES = {
    "paper_gait": ("paper gait", ":"),
    "open_loop_best": ("best open-loop gait", "--"),
}


def progress_columns(rows: Sequence[dict[str, float]]) -> dict[str, str]:
    """The column names of a ``progress.csv`` (either trainer's); a ValueError if neither."""
    keys = set(rows[0]) if rows else set()
    for cols in PROGRESS_COLUMNS.values():
        if {cols["steps"], cols["return"]} <= keys:
            return cols
    raise ValueError(f"progress.csv with columns {sorted(keys)}: expected those of training.train or training.fast")


def _baselines(run_dir: Path) -> list[tuple[str, str, dict[str, Any]]]:
    """(label, line style, metrics) of the open-loop gaits in ``comparison.json``: the fast
    trainer's three-column report (paper gait, best open-loop gait), or the SB3 path's (its first
    entry, the zero action)."""
    path = run_dir / "comparison.json"
    if not path.exists():
        return []
    rep = json.loads(path.read_text())
    res = rep["results"]
    if isinstance(res, dict) and any(k in res for k in BASELINES):
        return [(label, ls, _means(res[k])) for k, (label, ls) in BASELINES.items() if k in res]
    first = next(iter(res.values())) if isinstance(res, dict) else res[0]
    return [("open-loop gait", "--", _means(first))]


def _means(metrics: dict[str, Any]) -> dict[str, Any]:
    m = metrics.get("metrics", metrics)
    return {k: v["mean"] for k, v in m.items() if isinstance(v, dict) and "mean" in v}


def plot_run(
    run_dir: str | Path,
    out: str | Path,
    title: str | None = None,
    eval_keys: Sequence[str] = ("survival", "mean_speed"),
) -> Path:
    """Writes the PNG of a run directory of either trainer; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    prog = _read(run_dir / "progress.csv")
    cols = progress_columns(prog) if prog else PROGRESS_COLUMNS["fast"]
    prog = [r for r in prog if r[cols["return"]] == r[cols["return"]]]  # rows before the first episode end
    evals = [
        {("survival" if k == "survived" else k): v for k, v in r.items()} for r in _read(run_dir / "evaluations.csv")
    ]
    bases = _baselines(run_dir)
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 2.8), constrained_layout=True)
    for ax, key, label in [
        (axes[0], "return", "episode return"),
        (axes[1], "length", "episode length (steps)"),
    ]:
        steps = [r[cols["steps"]] / 1e6 for r in prog]
        if prog and cols[key] in prog[0]:
            ax.plot(steps, [r[cols[key]] for r in prog], lw=1, label="training episodes (stochastic)")
        if evals and key in evals[0]:
            ax.plot(
                [r["timesteps"] / 1e6 for r in evals],
                [r[key] for r in evals],
                "o-",
                ms=3,
                lw=1,
                label="periodic evaluation (deterministic)",
            )
        for blabel, ls, b in bases:
            if key in b:
                ax.axhline(b[key], ls=ls, c="k", lw=1, label=f"{blabel} (held-out seeds)")
        ax.set_xlabel("env steps (millions)")
        ax.set_title(label, fontsize=9)
        ax.tick_params(labelsize=8)
    ax = axes[2]
    if evals:
        steps = [r["timesteps"] / 1e6 for r in evals]
        for key in eval_keys:
            label, c = EVAL_KEYS[key]
            if key not in evals[0]:
                continue
            ax.plot(steps, [r[key] for r in evals], "o-", ms=3, lw=1, c=c, label=f"{label} (evaluation)")
            for blabel, ls, b in bases:
                if key in b:
                    ax.axhline(b[key], ls=ls, c=c, lw=1, label=f"{label}, {blabel}")
        ax.legend(fontsize=6, loc="best")
    ax.set_xlabel("env steps (millions)")
    ax.set_title(", ".join(EVAL_KEYS[k][0] for k in eval_keys) + " (evaluation)", fontsize=9)
    ax.tick_params(labelsize=8)
    axes[0].legend(fontsize=7, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=9)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m training.plot", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="a run directory, or a ladder report (ladder.json)")
    p.add_argument("out", help="the PNG to write")
    p.add_argument("--title")
    p.add_argument(
        "--eval-keys",
        default="survival,mean_speed",
        help=f"metrics of the third panel, comma-separated ({', '.join(EVAL_KEYS)})",
    )
    args = p.parse_args(argv)
    src = Path(args.run_dir)
    if src.suffix == ".json":
        # A ladder report (training.main's ladder.json, evaluate --ladder --json): success and
        # survival against the step height, per column.
        from hexrun_gym.eval.pretrained import plot_ladder

        print("wrote", plot_ladder(json.loads(src.read_text()), args.out))
        return
    print("wrote", plot_run(args.run_dir, args.out, args.title, args.eval_keys.split(",")))


if __name__ == "__main__":
    main()
