"""``hexrun train``, ``hexrun evaluate`` and ``hexrun tune``: the training scripts as subcommands of the ``hexrun``
command. ``training/pyproject.toml`` declares this module in the entry-point group ``hexrun.commands``,
which ``hexrun_gym.cli`` reads (``make develop`` installs it: ``pip install --no-deps -e training``)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from hexrun_gym.cli import command


@command("train", help="train a policy with stable-baselines3 (PPO or SAC) on a hexrun task")
def _train(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    from training import train

    train.add_arguments(p)

    def run(args: argparse.Namespace) -> int:
        try:
            cfg = train.config_from_args(args)
        except ValueError as e:
            p.error(str(e))
        train.train(cfg, args.out)
        return 0

    return run


@command("evaluate", help="score a trained policy against the zero-action gait on held-out seeds")
def _evaluate(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    from training import evaluate

    evaluate.add_arguments(p)

    def run(args: argparse.Namespace) -> int:
        try:
            evaluate.check_args(args)
        except ValueError as e:
            p.error(str(e))
        evaluate.run(args)
        return 0

    return run


@command("tune", help="seeds × config overrides of a training task as trials on Ray Tune (the [ray] extra)")
def _tune(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    from training import tune

    tune.add_arguments(p)

    def run(args: argparse.Namespace) -> int:
        try:
            rows = tune.run(args)
        except ValueError as e:
            p.error(str(e))
        return 1 if any(r.get("error") for r in rows) else 0

    return run


def _wrap_bench() -> None:
    """Adds ``--train`` to ``hexrun bench`` (registered by ``hexrun_gym.cli``): the training
    throughput of the SB3 path and of the fast trainer (``training.bench``)."""
    from hexrun_gym.cli import COMMANDS

    base = COMMANDS.get("bench")
    if base is None:
        return

    def setup(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
        run_env = base.setup(p)
        p.add_argument(
            "--train",
            action="store_true",
            help="instead: training env-steps/s of SB3 PPO (terrain.yaml) and of the fast trainer",
        )
        p.add_argument("--sb3-steps", type=int, default=200_000, help="SB3 steps of --train (default 200,000)")
        p.add_argument("--fast-steps", type=int, default=1_000_000, help="fast trainer steps of --train (default 1 M)")

        def run(args: argparse.Namespace) -> int:
            if not args.train:
                return run_env(args)
            from training.bench import run_train_bench

            run_train_bench(args.sb3_steps, args.fast_steps, as_json=args.json)
            return 0

        return run

    command("bench", help=base.help + "; --train: training throughput")(setup)


_wrap_bench()
