"""``hexrun evaluate --pretrained TASK [--ladder]``: a shipped policy against the paper gait and the
best open-loop gait (:func:`hexrun_gym.eval.pretrained.report`), with ``--ladder`` at every level of
the terrain ladder. The repository's ``training/``, where
installed, replaces it with its own ``hexrun evaluate``, which also scores run directories."""

from __future__ import annotations

import argparse
from typing import Any

from hexrun_gym.cli import command, positive_int, seed_int
from hexrun_gym.eval.pretrained import TEST_SEED_BASE, report
from hexrun_gym.eval.tasks import TASKS


def check_ladder(task: str, ladder: bool) -> None:
    """``--ladder`` only for a task with a ladder (ValueError)."""
    if ladder and not TASKS[task].ladder:
        with_ladder = ", ".join(k for k, t in TASKS.items() if t.ladder)
        raise ValueError(f"--ladder: task {task!r} has no ladder (allowed: {with_ladder})")


@command("evaluate", help="score a shipped policy against the paper gait and the best open-loop gait")
def _evaluate(p: argparse.ArgumentParser) -> Any:
    p.add_argument("--pretrained", required=True, choices=list(TASKS))
    p.add_argument("--episodes", type=positive_int, default=500, help="held-out seeds (default 500)")
    p.add_argument("--seed-base", type=seed_int, default=TEST_SEED_BASE)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--ladder", action="store_true", help="at every level of the task's terrain ladder (terrain), per level"
    )

    def run(args: argparse.Namespace) -> int:
        check_ladder(args.pretrained, args.ladder)
        report(args.pretrained, args.episodes, args.seed_base, args.json, args.ladder)
        return 0

    return run
