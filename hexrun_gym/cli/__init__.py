"""The ``hexrun`` command line: the top layer of hexrun_gym (it imports everything, nothing imports it).

Subcommands live in a registry: a module adds one with the :func:`command` decorator. Before the
arguments are parsed, the command modules of this package (:data:`BUILTIN_MODULES`) are imported,
then the modules that installed distributions declare in the entry-point group ``hexrun.commands``
(:data:`ENTRY_POINT_GROUP`; the repository's ``training/`` declares ``hexrun train``, ``evaluate``,
``tune`` and ``bench --train`` so). A command registered later replaces one of the same name::

    # mypackage/hexrun_commands.py, declared in mypackage's pyproject.toml as
    #   [project.entry-points."hexrun.commands"]
    #   mypackage = "mypackage.hexrun_commands"
    from hexrun_gym.cli import command

    @command("hello", help="say hello")
    def hello(parser):
        parser.add_argument("--name", default="world")
        def run(args):
            print("hello", args.name)
            return 0
        return run
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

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

#: The command modules of this package, imported in this order (the order of ``hexrun --help``).
BUILTIN_MODULES: tuple[str, ...] = (
    "hexrun_gym.cli.research",
    "hexrun_gym.cli.bench",
    "hexrun_gym.cli.render",
    "hexrun_gym.cli.paper",
    "hexrun_gym.cli.baseline",
    "hexrun_gym.cli.evaluate",
    "hexrun_gym.cli.sweep",
)
#: The entry-point group whose modules add commands (each entry point names a module; importing it
#: registers its commands).
ENTRY_POINT_GROUP = "hexrun.commands"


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
    from hexrun_gym.params import h_range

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
        # Permissions do not say everything (a read-only or special file system): open it, before
        # any work, and leave no file behind.
        existed = path.exists()
        try:
            with open(path, "ab"):
                pass
        except OSError as e:
            raise argparse.ArgumentTypeError(f"{text}: not writable ({e.strerror or e})") from None
        if not existed:
            path.unlink(missing_ok=True)
        return path

    return check


def pixels(text: str) -> int:
    """A frame side in pixels, in the renderer's range (``hexrun_gym.envs.base.PIXEL_RANGE``)."""
    from hexrun_gym.envs.base import PIXEL_RANGE

    return _int(text, *PIXEL_RANGE)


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


def env_or_condition(conditions: Sequence[str]) -> Callable[[str], str]:
    """A registered env id or one of ``conditions`` (names of env settings, e.g. ``hexrun
    baseline``'s)."""

    def check(text: str) -> str:
        if text in conditions:
            return text
        try:
            return env_id(text)
        except argparse.ArgumentTypeError as e:
            raise argparse.ArgumentTypeError(f"{e}; conditions: {', '.join(conditions)}") from None

    return check


def _load_commands() -> None:
    """Imports the command modules (once: the parser may be built many times in one process)."""
    if getattr(_load_commands, "done", False):
        return
    _load_commands.done = True  # type: ignore[attr-defined]
    for name in BUILTIN_MODULES:
        importlib.import_module(name)
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except ImportError as e:
            dist = ep.dist.name if ep.dist is not None else "?"
            print(f"hexrun: the commands of {dist} ({ep.value}) are not available: {e}", file=sys.stderr)


def _unavailable(name: str, why: str) -> Setup:
    def setup(p: argparse.ArgumentParser) -> Runner:
        p.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)

        def run(args: argparse.Namespace) -> int:
            raise Unavailable(why)

        return run

    return setup


def _missing_module(e: ModuleNotFoundError) -> str:
    """Why a subcommand cannot be set up: the missing package, and the extra that brings it."""
    from hexrun_gym.optional import EXTRAS, missing

    top = (e.name or "").partition(".")[0]
    if top in EXTRAS:
        return str(missing(top, "it"))
    return f"needs the {top or 'a'} package, which is not installed ({e})"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    _load_commands()
    parser = Parser(prog="hexrun", description="The hexapod runner: analysis, simulation, RL envs.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for cmd in COMMANDS.values():
        # A command's help is %-formatted in the command list, its description is not.
        sp = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help.replace("%%", "%"))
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
