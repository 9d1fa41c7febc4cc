"""``hexrun sweep``: parameter studies over grids (:mod:`hexrun_gym.research.sweep`)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from hexrun_gym.cli import command, output_dir, positive_float, positive_int, rk4_step
from hexrun_gym.research.sweep import DEFAULT_CHUNK, SweepSpec, run_sweep


@command("sweep", help="parameter study: orbits, Floquet, speed, COT, strides to settle over a grid")
def _sweep(p: argparse.ArgumentParser) -> Any:
    p.add_argument(
        "--grid",
        action="append",
        required=True,
        metavar="NAME=LO:HI:N",
        help="a grid axis (repeatable; the first outermost): a ModelParams field (k_l.hind: one "
        "position), or a start field start.xd/zd/z/dz/th/thd/phase (replacing the orbit's apex "
        "coordinate; dz added to z); values LO:HI:N or V1,V2,...",
    )
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a fixed value (repeatable)")
    p.add_argument("--out", type=output_dir, default="sweep-out", help="output directory (default: sweep-out)")
    p.add_argument("--chunk", type=positive_int, default=DEFAULT_CHUNK, help="points per chunk / Ray task")
    p.add_argument("--backend", choices=("auto", "rayon", "ray"), default="auto", help="auto: ray with an address")
    p.add_argument("--address", default=None, help="a Ray cluster's address (default: $RAY_ADDRESS)")
    p.add_argument("--cpus", type=positive_int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument("--threads", type=positive_int, default=None, help="rayon threads per chunk / Ray task")
    p.add_argument("--h", type=rk4_step, default=0.025, help="RK4 step (default 0.025)")
    p.add_argument("--tol", type=positive_float, default=1e-3, help="settle tolerance (default 1e-3)")
    p.add_argument("--max-strides", type=positive_int, default=60, help="strides to settle within (default 60)")
    p.add_argument("--fresh", action="store_true", help="discard an output directory of another sweep")
    p.add_argument("--no-plot", action="store_true", help="no sweep.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    def run(args: argparse.Namespace) -> int:
        spec = SweepSpec.from_args(
            args.grid, args.set, h=args.h, tol=args.tol, max_strides=args.max_strides, chunk=args.chunk
        )
        r = run_sweep(
            spec,
            args.out,
            backend=args.backend,
            address=args.address,
            cpus=args.cpus,
            threads=args.threads,
            fresh=args.fresh,
            progress=not args.no_progress and sys.stderr.isatty(),
            plot=not args.no_plot,
        )
        print(json.dumps(r.summary))
        if not args.no_plot and not any(f.suffix == ".png" for f in r.files):
            print("no sweep.png: plots are of 1-D and 2-D grids, and need matplotlib (hexrun[render])")
        print(
            f"{spec.n_points} points in {spec.n_chunks} chunks ({r.computed_chunks} computed, "
            f"{r.reused_chunks} reused) on {r.summary['backend']} in {r.seconds:.1f} s: "
            + ", ".join(str(f) for f in r.files)
        )
        return 0

    return run
