"""The main job of ``make run``: train the fast trainer's terrain policy across the terrain ladder
(steps up to ±0.25 … ±0.95 h0, decisions at touchdowns, the curriculum of ``configs/fast.yaml``),
then score the paper's gait, the constant gait tuned at each level (the shipped CMA-ES results)
and the trained policy at every level on the same held-out seeds with the evaluator of
``hexrun baseline``; the table
ends with whether, per level, the trained policy's interval of the main metric (success: survived
at a mean speed >= 0.6) lies above both baselines'. A task without a ladder (``--task speed``)
gets the three-column table of ``hexrun evaluate --pretrained``. Nothing else needs to be started.

    python -m training.main                      # the embedded default
    python -m training.main --timesteps 5000000  # longer
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Mapping, Sequence
from typing import Any

#: The embedded default.
DEFAULT_TASK = "terrain"
DEFAULT_TIMESTEPS = None  # the task's total_timesteps in configs/fast.yaml
DEFAULT_EPISODES = 500


def separated(a: Mapping[str, Any], b: Mapping[str, Any], higher_is_better: bool) -> bool:
    """Whether metric ``a``'s 95 % interval lies entirely on the better side of ``b``'s
    (:func:`hexrun_gym.eval.pretrained.separated`)."""
    from hexrun_gym.eval.pretrained import separated as _separated

    return _separated(a, b, higher_is_better)


def main(argv: Sequence[str] | None = None) -> None:
    from hexrun_gym.eval import pretrained
    from hexrun_gym.eval.tasks import TASKS, get
    from training import fast

    p = argparse.ArgumentParser(prog="python -m training.main", description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default=DEFAULT_TASK, choices=list(TASKS))
    p.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS, help="default: configs/fast.yaml's")
    p.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, help="held-out seeds")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", help="run directory (default runs/fast-<task>-<timestamp>)")
    p.add_argument("--no-progress-bar", action="store_true")
    args = p.parse_args(argv)

    task = get(args.task)
    t0 = time.time()
    cfg = fast.load_config(args.task)
    if args.timesteps is not None:
        cfg["total_timesteps"] = args.timesteps
    cfg.update(seed=args.seed, progress_bar=not args.no_progress_bar)
    steps = int(cfg["total_timesteps"])
    on_ladder = bool(cfg.get("curriculum")) and bool(task.ladder)
    base = "on top of the best open-loop gait" if cfg["residual"] else "on top of the paper gait"
    where = f" across the ladder ±{', ±'.join(f'{h:g}' for h in task.ladder)}" if on_ladder else ""
    print(f"1/2 training the fast PPO on {task.env_id}{where} for {steps:,} steps, {base}", flush=True)
    run_dir = fast.train(cfg, args.out)
    pol = pretrained.load_file(run_dir / "policy.npz")
    if on_ladder:
        _ladder(args, run_dir, pol, steps, t0)
        return
    print(
        f"2/2 the paper gait, the best open-loop gait and the trained policy on {args.episodes} held-out seeds",
        flush=True,
    )
    report = pretrained.compare(args.task, args.episodes, policy=pol, progress=not args.no_progress_bar)
    (run_dir / "comparison.json").write_text(json.dumps(report, indent=1) + "\n")
    tab = pretrained.table(report)
    (run_dir / "comparison.md").write_text(tab + "\n")
    res, m = report["results"], task.metric
    print(
        f"\n{task.env_id}, trained {steps:,} steps; seeds {report['seed_base']} + i, i < {args.episodes}; "
        f"mean [95 % CI]\n"
    )
    print(tab)
    for other, label in (("paper_gait", "the paper gait"), ("open_loop_best", "the best open-loop gait")):
        verdict = (
            "better than"
            if separated(res["trained"][m], res[other][m], task.higher_is_better)
            else "NOT clearly better than"
        )
        print(
            f"trained {verdict} {label} on {m} (95 % intervals {'do not ' if 'NOT' not in verdict else ''}overlap"
            f"{'' if 'NOT' not in verdict else ' or are on the wrong side'})"
        )
    print(f"\nsaved {run_dir}/comparison.md and comparison.json; total {time.time() - t0:.0f} s")


def _ladder(args: argparse.Namespace, run_dir: Any, pol: Any, steps: int, t0: float) -> None:
    """Step 2/2 on the ladder: every level's three columns, the table and the per-level verdicts."""
    from hexrun_gym.eval import pretrained

    print(
        f"2/2 the paper gait, the constant gait tuned per level and the trained policy at every level, "
        f"{args.episodes} held-out seeds each",
        flush=True,
    )
    report = pretrained.ladder(args.task, args.episodes, policy=pol, progress=not args.no_progress_bar)
    (run_dir / "ladder.json").write_text(json.dumps(report, indent=1) + "\n")
    tab = pretrained.ladder_table(report)
    (run_dir / "ladder.md").write_text(tab + "\n")
    print(
        f"\n{pol.env_id} ladder, trained {steps:,} steps; seeds {report['seed_base']} + i, i < {args.episodes}; "
        "mean [95 % CI]\n"
    )
    print(tab)
    print()
    print("\n".join(pretrained.ladder_verdicts(report)))
    print(f"\nsaved {run_dir}/ladder.md and ladder.json; total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
