"""The main job of ``make run``: on rough terrain (``HexRunTerrain-v2``), score the paper's gait and
the best open-loop gait (the shipped CMA-ES result), train the fast trainer's policy on top of the
best open-loop gait, and score it on the same held-out seeds with the evaluator of
``hexrun baseline``; the table ends with whether the intervals of the main metric (survival)
separate. Nothing else needs to be started.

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
DEFAULT_TIMESTEPS = 3_000_000
DEFAULT_EPISODES = 500


def separated(a: Mapping[str, Any], b: Mapping[str, Any], higher_is_better: bool) -> bool:
    """Whether metric ``a``'s 95 % interval lies entirely on the better side of ``b``'s."""
    (alo, ahi), (blo, bhi) = a["ci95"], b["ci95"]
    return bool(alo > bhi) if higher_is_better else bool(ahi < blo)


def main(argv: Sequence[str] | None = None) -> None:
    from hexrun_gym.eval import pretrained
    from hexrun_gym.eval.tasks import TASKS, get
    from training import fast

    p = argparse.ArgumentParser(prog="python -m training.main", description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default=DEFAULT_TASK, choices=list(TASKS))
    p.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS)
    p.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, help="held-out seeds")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", help="run directory (default runs/fast-<task>-<timestamp>)")
    p.add_argument("--no-progress-bar", action="store_true")
    args = p.parse_args(argv)

    task = get(args.task)
    t0 = time.time()
    cfg = fast.load_config(args.task)
    cfg.update(total_timesteps=args.timesteps, seed=args.seed, progress_bar=not args.no_progress_bar)
    print(
        f"1/2 training the fast PPO on {task.env_id} for {args.timesteps:,} steps, on top of the best open-loop gait",
        flush=True,
    )
    run_dir = fast.train(cfg, args.out)
    print(
        f"2/2 the paper gait, the best open-loop gait and the trained policy on {args.episodes} held-out seeds",
        flush=True,
    )
    pol = pretrained.load_file(run_dir / "policy.npz")
    report = pretrained.compare(args.task, args.episodes, policy=pol, progress=not args.no_progress_bar)
    (run_dir / "comparison.json").write_text(json.dumps(report, indent=1) + "\n")
    tab = pretrained.table(report)
    (run_dir / "comparison.md").write_text(tab + "\n")
    res, m = report["results"], task.metric
    print(
        f"\n{task.env_id}, trained {args.timesteps:,} steps; seeds {report['seed_base']} + i, i < {args.episodes}; "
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


if __name__ == "__main__":
    main()
