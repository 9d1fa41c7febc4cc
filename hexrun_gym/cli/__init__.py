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
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from gymnasium.error import DependencyNotInstalled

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
PLUGIN_MODULES: list[str] = ["hexrun_gym.paper", "hexrun_gym.baseline", "training.cli", "hexrun_gym.sweep"]

#: Subcommands of the repository's ``training/`` package (``training.cli``), which the wheel does
#: not ship: without it they are still listed, and say so in one line when run.
REPO_COMMANDS: dict[str, str] = {
    "train": "train a policy with stable-baselines3 (PPO or SAC) on a hexrun task",
    "evaluate": "score a trained policy against the zero-action gait on held-out seeds",
    "tune": "seeds x config overrides of the training tasks on Ray Tune",
}
_NEEDS_REPO = (
    "needs the repository's training/ package, which the hexrun wheel does not ship: run it from the root "
    "of a clone of the hexrun repository"
)


class Unavailable(Exception):
    """A subcommand (or an option of one) that cannot run in this installation, and why."""


def command(name: str, *, help: str) -> Callable[[Setup], Setup]:
    """Registers a subcommand ``hexrun NAME``."""

    def deco(setup: Setup) -> Setup:
        COMMANDS[name] = Command(name, help, setup)
        return setup

    return deco


# ---- Argument types: every bad argument is an error before any work ----------------------------


def finite_float(text: str) -> float:
    """A finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text} must be > 0")
    return v


def _int(text: str, lo: int, hi: int | None = None) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < lo or (hi is not None and v > hi):
        raise argparse.ArgumentTypeError(f"{v} not in [{lo}, {'inf' if hi is None else hi}]")
    return v


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _int(text, 1)


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    return _int(text, 0)


def seed_int(text: str) -> int:
    """A seed: an integer in [0, 2**64)."""
    return _int(text, 0, 2**64 - 1)


def rk4_step(text: str) -> float:
    """The RK4 step h, in the range of the env setting ``h``."""
    from hexrun_gym.envs.base import h_range

    v = finite_float(text)
    lo, hi, allowed = h_range()
    if not lo <= v <= hi:
        raise argparse.ArgumentTypeError(f"h = {v}: allowed {allowed}")
    return v


def output_file(*suffixes: str) -> Callable[[str], Path]:
    """A file to write: its directory exists and is writable, its suffix one of ``suffixes``."""

    def check(text: str) -> Path:
        path = Path(text)
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: the file must end in {' or '.join(suffixes)}")
        parent = path.parent if str(path.parent) else Path(".")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a directory")
        if not parent.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: directory {parent} does not exist")
        if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
            raise argparse.ArgumentTypeError(f"{text}: not writable")
        return path

    return check


def pixels(text: str) -> int:
    """A frame size in pixels, [1, 8192]."""
    return _int(text, 1, 8192)


def batch_size(text: str) -> int:
    """A vector env batch size, [1, 65536] (the native vector env's limit)."""
    return _int(text, 1, 65536)


def output_dir(text: str) -> Path:
    """A directory to write into: it exists and is writable, or can be created (its nearest
    existing parent is a writable directory)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} exists and is not a directory")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text}: {probe} is not a writable directory")
    return path


def env_id(text: str) -> str:
    """A registered env id."""
    import gymnasium as gym

    import hexrun_gym  # noqa: F401  (registers the ids)

    if text not in gym.registry:
        ids = ", ".join(k for k in gym.registry if k.startswith("HexRun"))
        raise argparse.ArgumentTypeError(f"unknown env id {text!r}; hexrun ids: {ids}")
    return text


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frequency", type=finite_float, default=0.5, help="actuation frequency ω/2π (default 0.5)")
    p.add_argument(
        "--phi0", type=finite_float, default=0.175 * math.pi, help="interleg phase φ0 in rad (default 0.175π)"
    )
    p.add_argument("--leg-damping", type=finite_float, default=0.0, help="leg damping d_l, all legs (default 0)")
    p.add_argument("--hip-damping", type=finite_float, default=0.0, help="hip damping d_h, all legs (default 0)")
    p.add_argument("--h", type=rk4_step, default=0.025, help="RK4 step (default 0.025)")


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
            print(
                "apex (xd, zd, thd, z, th, phase):",
                ", ".join(f"{d[k]:.6f}" for k in ("xd", "zd", "thd", "z", "th", "phase")),
            )
            print(f"mean speed {fp.mean_speed:.6f}, half period {fp.half_period:.6f}, COT {fp.cost_of_transport:.6f}")
            print("Floquet multipliers:", ", ".join(f"{c.real:+.4f}{c.imag:+.4f}j" for c in fp.floquet))
            print(f"spectral radius {fp.spectral_radius:.4f} ({'stable' if fp.spectral_radius < 1 else 'unstable'})")
        return 0

    return run


@command("simulate", help="simulate the open-loop gait and write a CSV of the samples")
def _simulate(p: argparse.ArgumentParser) -> Runner:
    _model_args(p)
    p.add_argument("--t-end", type=positive_float, required=True, help="simulated time")
    p.add_argument("--dt", type=positive_float, default=0.01, help="sampling interval (default 0.01)")
    p.add_argument(
        "--start",
        default="fixed-point",
        help="'fixed-point' (the orbit's apex) or 'z,theta,xd,zd,thd,phase' (default fixed-point)",
    )
    p.add_argument("--out", type=output_file(".csv"), required=True, help="CSV file to write")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym import Simulator, _hexrun, find_fixed_point

        samples = args.t_end / args.dt + 1
        if samples > _hexrun.MAX_RECORD_SAMPLES:
            raise ValueError(
                f"--t-end {args.t_end} / --dt {args.dt} is {samples:.3g} samples; at most "
                f"{_hexrun.MAX_RECORD_SAMPLES:.0e}: raise --dt"
            )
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
    p.add_argument("--steps", type=positive_int, default=200_000, help="single-env steps per measurement")
    p.add_argument("--batch", type=batch_size, nargs="*", default=[256, 1024, 4096], help="vector env batch sizes")
    p.add_argument("--vec-steps", type=positive_int, default=2_000_000, help="env steps per batch measurement")
    p.add_argument("--no-mujoco", action="store_true", help="skip HalfCheetah-v5")
    p.add_argument("--json", action="store_true", help="print JSON")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym.bench import run_bench

        run_bench(args.steps, args.batch, args.vec_steps, mujoco=not args.no_mujoco, as_json=args.json)
        return 0

    return run


def frame_size(text: str) -> tuple[int, int]:
    """WxH in pixels, each side a :func:`pixels`."""
    w, sep, h = text.lower().partition("x")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WxH, e.g. 480x240")
    return pixels(w), pixels(h)


@command(
    "render",
    help="render episodes to a GIF or MP4: one env, or the paper gait, the best open-loop gait and a trained policy "
    "side by side (--compare TASK); --bench: frames/s",
)
def _render(p: argparse.ArgumentParser) -> Runner:
    p.add_argument(
        "--out",
        type=output_file(".gif", ".mp4", ".png"),
        help="output .gif or .mp4 (or .png: --frames frames side by side)",
    )
    p.add_argument(
        "--frames", type=positive_int, default=5, help="with a .png: frames equally spaced in time (default 5)"
    )
    p.add_argument(
        "--compare",
        choices=["terrain", "speed", "efficient"],
        help="the paper gait, the best open-loop gait and the trained policy of the task on the same seed, stacked "
        "(those that exist)",
    )
    p.add_argument(
        "--env", type=env_id, default="HexRunTerrain-v2", help="env id without --compare (default HexRunTerrain-v2)"
    )
    p.add_argument(
        "--decision",
        choices=["fixed", "half_stride"],
        default="half_stride",
        help="without --compare (default half_stride)",
    )
    p.add_argument("--open-loop", metavar="JSON", help="an open-loop result (a constant action) to run instead")
    p.add_argument("--seed", type=seed_int, default=0)
    p.add_argument("--time", type=positive_float, default=12.0, help="simulated time to show (default 12)")
    p.add_argument("--fps", type=positive_float, help="frames per simulated time unit = video frames/s (default 25)")
    p.add_argument("--size", type=frame_size, help="WxH of each panel (default 480x480, 480x240 with --compare)")
    p.add_argument("--bench", action="store_true", help="print frames/s of the Rust rasterizer and matplotlib")
    p.add_argument("--no-matplotlib", action="store_true", help="--bench without the matplotlib reference")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym.rendering import render_command

        return render_command(args)

    return run


def _load_plugins() -> None:
    for name in PLUGIN_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name is None or not (name == e.name or name.startswith(e.name + ".")):
                raise
            if name == "training.cli":
                _register_repo_placeholders()


def _unavailable(name: str, why: str) -> Setup:
    def setup(p: argparse.ArgumentParser) -> Runner:
        p.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)

        def run(args: argparse.Namespace) -> int:
            raise Unavailable(why)

        return run

    return setup


def _register_repo_placeholders() -> None:
    """Without ``training/``: its subcommands say why they cannot run, and so does ``bench --train``
    (once: the parser may be built many times in one process)."""
    if getattr(_register_repo_placeholders, "done", False):
        return
    _register_repo_placeholders.done = True  # type: ignore[attr-defined]
    for name, text in REPO_COMMANDS.items():
        if name not in COMMANDS:
            command(name, help=f"{text} ({_NEEDS_REPO.split(':')[0]})")(_unavailable(name, _NEEDS_REPO))
    bench = COMMANDS.get("bench")
    if bench is None:
        return

    def setup(p: argparse.ArgumentParser) -> Runner:
        run_env = bench.setup(p)
        p.add_argument("--train", action="store_true", help=f"training throughput ({_NEEDS_REPO.split(':')[0]})")

        def run(args: argparse.Namespace) -> int:
            if args.train:
                raise Unavailable(f"--train {_NEEDS_REPO}")
            return run_env(args)

        return run

    command("bench", help=bench.help)(setup)


def _missing_module(e: ModuleNotFoundError) -> str:
    """Why a subcommand cannot be set up: the missing package, and the extra that brings it."""
    from hexrun_gym.optional import EXTRAS, missing

    top = (e.name or "").partition(".")[0]
    if top == "training":
        return _NEEDS_REPO
    if top in EXTRAS:
        return str(missing(top, "it"))
    return f"needs the {top or 'a'} package, which is not installed ({e})"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    _load_plugins()
    parser = Parser(prog="hexrun", description="The hexapod runner: analysis, simulation, RL envs.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for cmd in COMMANDS.values():
        sp = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help)
        try:
            run = cmd.setup(sp)
        except ModuleNotFoundError as e:
            # A subcommand whose setup imports an optional package still lists, and says why.
            run = _unavailable(cmd.name, _missing_module(e))(sp)
        sp.set_defaults(_run=run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args))
    except (ValueError, TypeError, OSError, MemoryError, Unavailable, DependencyNotInstalled) as e:
        msg = " ".join(str(e).split()) or type(e).__name__
        print(f"hexrun {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
