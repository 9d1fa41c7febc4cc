"""The ``hexrun`` command line.

Subcommands live in a registry: a module adds one with the :func:`command` decorator, and modules
named in :data:`PLUGIN_MODULES` are imported (if present) before the arguments are parsed, so
commands such as ``hexrun paper`` and ``hexrun baseline`` plug in from their own modules::

    from hexrun_gym.cli import command

    @command("paper", help="reproduce the paper's figures")
    def paper(parser):
        parser.add_argument("--out", default="paper/")
        def run(args):
            ...
            return 0
        return run
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

#: A subcommand's runner: gets the parsed arguments, returns the exit status.
Runner = Callable[[argparse.Namespace], int]
#: A subcommand's setup: adds its arguments to the parser and returns the runner.
Setup = Callable[[argparse.ArgumentParser], Runner]


@dataclass(frozen=True)
class Command:
    name: str
    help: str
    setup: Setup


#: The registered subcommands, by name.
COMMANDS: dict[str, Command] = {}

#: Modules imported before parsing so that they can register subcommands (missing ones are
#: skipped).
PLUGIN_MODULES: list[str] = ["hexrun_gym.paper", "hexrun_gym.baseline", "training.cli"]


def command(name: str, *, help: str) -> Callable[[Setup], Setup]:
    """Registers a subcommand ``hexrun NAME``."""

    def deco(setup: Setup) -> Setup:
        COMMANDS[name] = Command(name, help, setup)
        return setup

    return deco


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frequency", type=float, default=0.5, help="actuation frequency ω/2π (default 0.5)")
    p.add_argument("--phi0", type=float, default=0.175 * math.pi, help="interleg phase φ0 in rad (default 0.175π)")
    p.add_argument("--leg-damping", type=float, default=0.0, help="leg damping d_l, all legs (default 0)")
    p.add_argument("--hip-damping", type=float, default=0.0, help="hip damping d_h, all legs (default 0)")
    p.add_argument("--h", type=float, default=0.025, help="RK4 step (default 0.025)")


def _params(args: argparse.Namespace) -> Any:
    from hexrun_gym import ModelParams

    return ModelParams(frequency=args.frequency, phi0=args.phi0, d_l=args.leg_damping, d_h=args.hip_damping)


@command("fixed-point", help="the apex fixed point of the gait, its Floquet multipliers and speed")
def _fixed_point(p: argparse.ArgumentParser) -> Runner:
    _model_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym import find_fixed_point

        fp = find_fixed_point(_params(args), h=args.h)
        d = fp.to_json_dict()
        if args.json:
            print(json.dumps(d))
        else:
            print("apex (xd, zd, thd, z, th, phase):", ", ".join(f"{d[k]:.6f}" for k in ("xd", "zd", "thd", "z", "th", "phase")))
            print(f"mean speed {fp.mean_speed:.6f}, half period {fp.half_period:.6f}, COT {fp.cost_of_transport:.6f}")
            print("Floquet multipliers:", ", ".join(f"{c.real:+.4f}{c.imag:+.4f}j" for c in fp.floquet))
            print(f"spectral radius {fp.spectral_radius:.4f} ({'stable' if fp.spectral_radius < 1 else 'unstable'})")
        return 0

    return run


@command("simulate", help="simulate the open-loop gait and write a CSV of the samples")
def _simulate(p: argparse.ArgumentParser) -> Runner:
    _model_args(p)
    p.add_argument("--t-end", type=float, required=True, help="simulated time")
    p.add_argument("--dt", type=float, default=0.01, help="sampling interval (default 0.01)")
    p.add_argument(
        "--start",
        default="fixed-point",
        help="'fixed-point' (the orbit's apex) or 'z,theta,xd,zd,thd,phase' (default fixed-point)",
    )
    p.add_argument("--out", required=True, help="CSV file to write")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym import Simulator, find_fixed_point

        params = _params(args)
        sim = Simulator(params, h=args.h)
        if args.start == "fixed-point":
            sim.set_state(find_fixed_point(params, h=args.h))
        else:
            vals = [float(v) for v in args.start.split(",")]
            if len(vals) != 6:
                raise ValueError("--start takes six numbers: z,theta,xd,zd,thd,phase")
            z, th, xd, zd, thd, phase = vals
            sim.reset(z=z, theta=th, xd=xd, zd=zd, thd=thd, phase=phase)
        rec = sim.run(args.t_end, dt=args.dt)
        rec.to_csv(args.out)
        status = f"fell ({rec.failure})" if rec.failure else "ran"
        print(f"{status}: {len(rec.time)} samples to t = {rec.time[-1]:.3f}, x = {rec.x[-1]:.3f}; wrote {args.out}")
        return 0

    return run


@command("bench", help="throughput of the envs (beside Gymnasium's HalfCheetah-v5 if mujoco is installed)")
def _bench(p: argparse.ArgumentParser) -> Runner:
    p.add_argument("--steps", type=int, default=200_000, help="single-env steps per measurement")
    p.add_argument("--batch", type=int, nargs="*", default=[256, 1024, 4096], help="vector env batch sizes")
    p.add_argument("--vec-steps", type=int, default=2_000_000, help="env steps per batch measurement")
    p.add_argument("--no-mujoco", action="store_true", help="skip HalfCheetah-v5")
    p.add_argument("--json", action="store_true", help="print JSON")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym.bench import run_bench

        run_bench(args.steps, args.batch, args.vec_steps, mujoco=not args.no_mujoco, as_json=args.json)
        return 0

    return run


@command("render", help="render episodes to a GIF or MP4: one env, or the paper gait, the best open-loop gait "
         "and a trained policy side by side (--compare TASK); --bench: frames/s")
def _render(p: argparse.ArgumentParser) -> Runner:
    from hexrun_gym.rendering import add_render_arguments, render_command

    add_render_arguments(p)
    return render_command


def _load_plugins() -> None:
    for name in PLUGIN_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name is None or not (name == e.name or name.startswith(e.name + ".")):
                raise


def build_parser() -> argparse.ArgumentParser:
    _load_plugins()
    parser = argparse.ArgumentParser(prog="hexrun", description="The hexapod runner: analysis, simulation, RL envs.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for cmd in COMMANDS.values():
        sp = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        sp.set_defaults(_run=cmd.setup(sp))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args))
    except ValueError as e:
        print(f"hexrun {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
