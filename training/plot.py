"""The training curve of a run as a small PNG: the mean return and episode length of the training
episodes (``progress.csv``), the periodic evaluations (``evaluations.csv``: return, length,
survival, speed) when there are any, and the zero-action baseline of ``comparison.json`` as
dashed lines.

    python -m training.plot runs/terrain-... docs/training/terrain.png
"""

from __future__ import annotations

import argparse
import csv
import json
from collections.abc import Sequence
from pathlib import Path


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
}


def plot_run(
    run_dir: str | Path,
    out: str | Path,
    title: str | None = None,
    eval_keys: Sequence[str] = ("survival", "mean_speed"),
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    prog = [r for r in _read(run_dir / "progress.csv") if r.get("rollout/ep_rew_mean") == r.get("rollout/ep_rew_mean")]
    evals = _read(run_dir / "evaluations.csv")
    base = None
    if (run_dir / "comparison.json").exists():
        rep = json.loads((run_dir / "comparison.json").read_text())
        base = next(iter(rep["results"].values()))
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 2.8), constrained_layout=True)
    for ax, key, ekey, bkey, label in [
        (axes[0], "rollout/ep_rew_mean", "return", "return", "episode return"),
        (axes[1], "rollout/ep_len_mean", "length", "length", "episode length (steps)"),
    ]:
        steps = [r["time/total_timesteps"] / 1e6 for r in prog]
        ax.plot(steps, [r[key] for r in prog], lw=1, label="training episodes (stochastic)")
        if evals:
            ax.plot(
                [r["timesteps"] / 1e6 for r in evals],
                [r[ekey] for r in evals],
                "o-",
                ms=3,
                lw=1,
                label="periodic evaluation (deterministic)",
            )
        if base is not None:
            ax.axhline(base[bkey]["mean"], ls="--", c="k", lw=1, label="open-loop gait (held-out seeds)")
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
            if base is not None:
                ax.axhline(base[key]["mean"], ls="--", c=c, lw=1, label=f"{label}, open-loop gait")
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
    p.add_argument("run_dir")
    p.add_argument("out", help="the PNG to write")
    p.add_argument("--title")
    p.add_argument(
        "--eval-keys",
        default="survival,mean_speed",
        help=f"metrics of the third panel, comma-separated ({', '.join(EVAL_KEYS)})",
    )
    args = p.parse_args(argv)
    print("wrote", plot_run(args.run_dir, args.out, args.title, args.eval_keys.split(",")))


if __name__ == "__main__":
    main()
