"""``hexrun baseline``: the zero-action gait scored on every condition, and ``--optimize``, the best
open-loop gait of a task (:mod:`hexrun_gym.eval.evaluate`, :mod:`hexrun_gym.eval.open_loop`)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

from hexrun_gym.cli import command, env_or_condition, output_dir, positive_float, positive_int, seed_int
from hexrun_gym.eval.evaluate import CONDITIONS, SCHEMA, evaluate, plot, select, table
from hexrun_gym.eval.tasks import TASKS


@command("baseline", help="score the zero-action open-loop gait on the envs (mean and 95 %% CI)")
def _baseline(p: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    p.add_argument(
        "--env",
        type=env_or_condition(list(CONDITIONS)),
        default=None,
        help=f"an env id or a condition ({', '.join(CONDITIONS)}); default: all",
    )
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes per condition (default 100)")
    p.add_argument("--seed", type=seed_int, default=0, help="episode i is seeded seed + i (default 0)")
    p.add_argument("--out", type=output_dir, default="baseline", help="directory for baseline.json and baseline.png")
    p.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    p.add_argument("--no-plot", action="store_true", help="skip baseline.png")
    g = p.add_argument_group("the best open-loop gait (CMA-ES over the constant action, training seeds only)")
    g.add_argument(
        "--optimize",
        metavar="TASK",
        choices=list(TASKS),
        help=f"tune the constant action of a task ({', '.join(TASKS)})",
    )
    g.add_argument(
        "--budget",
        type=positive_int,
        default=300,
        help="candidates to score (per target speed for speed; whole CMA-ES generations: at least one, of "
        "4 + 3 ln n candidates for n components, 10 for all 8; default 300)",
    )
    g.add_argument(
        "--seeds-per-candidate", type=positive_int, default=64, help="training episodes per candidate (default 64)"
    )
    g.add_argument(
        "--validation-seeds", type=positive_int, default=256, help="episodes of the final re-scoring (default 256)"
    )
    g.add_argument("--actions", default=None, help="comma-separated components to tune (default all; others stay 0)")
    g.add_argument("--sigma0", type=positive_float, default=0.3, help="CMA-ES initial step size, > 0 (default 0.3)")
    g.add_argument(
        "--result",
        default=None,
        help="result file, resumed if it exists (default <out>/open_loop/<task>.json; with --ladder a directory, "
        "default <out>/open_loop/ladder)",
    )
    g.add_argument(
        "--ladder",
        action="store_true",
        help="one search per level of the task's ladder (terrain), each at that level's step height",
    )

    def run(args: argparse.Namespace) -> int:
        if args.ladder and not args.optimize:
            raise ValueError("--ladder goes with --optimize TASK")
        if args.optimize:
            from hexrun_gym.eval.open_loop import optimize, optimize_ladder

            subset = [a.strip() for a in args.actions.split(",")] if args.actions else None
            kwargs = dict(
                budget=args.budget,
                seeds=args.seeds_per_candidate,
                validation_seeds=args.validation_seeds,
                subset=subset,
                sigma0=args.sigma0,
                progress=not args.json,
                seed=args.seed or 1,
            )
            if args.ladder:
                directory = Path(args.result) if args.result else Path(args.out) / "open_loop" / "ladder"
                docs = optimize_ladder(args.optimize, directory, **kwargs)
                if args.json:
                    print(json.dumps({"task": args.optimize, "levels": docs}))
                else:
                    for d in docs:
                        print(
                            f"±{d['settings']['max_step_height']:g}: {d['action']} (validation {d.get('validation')})"
                        )
                    print(f"wrote {directory}")
                return 0
            result = Path(args.result) if args.result else Path(args.out) / "open_loop" / f"{args.optimize}.json"
            doc = optimize(args.optimize, out=result, **kwargs)  # type: ignore[arg-type]
            if args.json:
                print(json.dumps(doc))
            else:
                print(
                    f"{args.optimize}: best constant action {doc['action']} (validation {doc.get('validation')}); "
                    f"wrote {result}"
                )
            return 0
        results = []
        for name, (env_id, kw) in select(args.env).items():
            results.append(evaluate(None, env_id, args.episodes, args.seed, kw, name=name, progress=not args.json))
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        doc = {"schema": SCHEMA, "results": results}
        (out / "baseline.json").write_text(json.dumps(doc, indent=2) + "\n")
        if not args.no_plot:
            plot(results, out / "baseline.png")
        if args.json:
            print(json.dumps(doc, indent=2))
        else:
            print(table(results))
            print(f"\nwrote {out / 'baseline.json'}" + ("" if args.no_plot else f" and {out / 'baseline.png'}"))
        return 0

    return run
