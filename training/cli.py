"""``hexrun train`` and ``hexrun evaluate``: the training scripts as subcommands of the ``hexrun``
command (``hexrun_gym.cli`` imports this module when it is importable)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from hexrun_gym.cli import command


@command("train", help="train a policy with stable-baselines3 (PPO or SAC) on a hexrun task")
def _train(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    from training import train

    train.add_arguments(p)

    def run(args: argparse.Namespace) -> int:
        train.train(train.config_from_args(args), args.out)
        return 0

    return run


@command("evaluate", help="score a trained policy against the zero-action gait on held-out seeds")
def _evaluate(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    from training import evaluate

    evaluate.add_arguments(p)

    def run(args: argparse.Namespace) -> int:
        evaluate.run(args)
        return 0

    return run
