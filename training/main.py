"""The main job of ``make run``: on an embedded default (rough terrain), evaluate the open-loop
baseline, train a short PPO run (1.2 M steps, about 2.5 minutes on two CPU cores), and compare the two on
held-out seeds with the evaluator of ``hexrun baseline``. Nothing else needs to be started.

    python -m training.main                      # the embedded default
    python -m training.main --timesteps 2000000  # longer
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

from training.evaluate import METRICS, compare, fmt, score
from training.train import TEST_SEED_BASE, load_config, summarize, train

#: The embedded default: the rough-terrain task, shortened.
DEFAULT_TASK = "terrain"
DEFAULT_TIMESTEPS = 1_200_000
DEFAULT_EPISODES = 100


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m training.main", description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default=DEFAULT_TASK, choices=["terrain", "speed", "efficient"])
    p.add_argument("--timesteps", type=int, default=DEFAULT_TIMESTEPS)
    p.add_argument("--episodes", type=int, default=DEFAULT_EPISODES, help="held-out seeds")
    p.add_argument("--out", help="run directory (default runs/<task>-<timestamp>)")
    p.add_argument("--no-progress-bar", action="store_true")
    args = p.parse_args(argv)

    cfg = load_config(args.task)
    cfg["total_timesteps"] = args.timesteps
    cfg["eval"]["freq"] = max(args.timesteps // 4, 1)
    cfg["eval"]["episodes"] = 10
    cfg["checkpoint_freq"] = 0
    cfg["progress_bar"] = not args.no_progress_bar
    t0 = time.time()
    print(f"1/3 the open-loop gait (zero action) on {cfg['env_id']}, {args.episodes} held-out seeds", flush=True)
    base = score(cfg["env_id"], None, args.episodes, TEST_SEED_BASE, cfg["env_kwargs"], "open-loop gait")
    for key, s in summarize(base).items():
        print(f"    {METRICS.get(key, key)}: {fmt(key, s)}")
    print(f"2/3 training PPO for {args.timesteps:,} steps", flush=True)
    run_dir = train(cfg, args.out)
    print("3/3 the trained policy on the same seeds", flush=True)
    report = compare(run_dir, episodes=args.episodes, baseline=base)
    print(
        f"\n{report['env_id']}: trained {args.timesteps:,} steps; {args.episodes} held-out seeds "
        f"({report['seeds']}); mean [95 % CI]\n"
    )
    print(report["table"])
    print(f"\nsaved {run_dir}/comparison.md and comparison.json; total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
