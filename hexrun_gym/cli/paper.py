"""``hexrun paper``: the paper's section III results as PNG + CSV (:mod:`hexrun_gym.research.paper`)."""

from __future__ import annotations

import argparse
import time
from typing import Any

from hexrun_gym.cli import command, output_dir
from hexrun_gym.research import paper
from hexrun_gym.research.paper import FIGURES, Grid


@command("paper", help="regenerate the paper's section III results as PNG + CSV")
def _paper(p: argparse.ArgumentParser) -> Any:
    p.add_argument("--out", type=output_dir, default="paper-figures", help="output directory (default: paper-figures)")
    p.add_argument(
        "--only",
        action="append",
        default=None,
        metavar="FIG",
        help=f"only this figure (repeatable, or comma-separated): {', '.join(FIGURES)}",
    )
    p.add_argument("--quick", action="store_true", help="the reduced grid of the tests (seconds)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    def run(args: argparse.Namespace) -> int:
        only = [n.strip() for o in args.only for n in o.split(",") if n.strip()] if args.only else None
        t0 = time.perf_counter()
        s = paper.run(args.out, only, Grid.quick() if args.quick else None, progress=not args.no_progress)
        for name in s["_run"]["figures"]:
            print(f"{name}: {', '.join(s[name]['files'])} ({s[name]['seconds']:.1f} s)")
        print(f"wrote {args.out}/ in {time.perf_counter() - t0:.1f} s")
        return 0

    return run
