"""The package's layers: importing ``hexrun_gym`` only registers the ids (no command line, no
plotting, no torch), and neither does importing a library module. The import direction
itself is the import-linter contract of pyproject.toml (``lint-imports``, in ``make test``)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: Modules that importing the library must not load: the command line and the heavy optional ones.
HEAVY = ("argparse", "matplotlib", "torch", "hexrun_gym.cli")


def _loaded_after(code: str) -> list[str]:
    probe = f"import sys, json\n{code}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return [m for m in json.loads(out.splitlines()[-1]) if any(m == h or m.startswith(h + ".") for h in HEAVY)]


def test_importing_hexrun_gym_only_registers_the_ids() -> None:
    assert _loaded_after("import hexrun_gym") == []
    code = "import gymnasium as gym, hexrun_gym\nassert 'HexRun-v2' in gym.registry"
    assert _loaded_after(code) == []


@pytest.mark.parametrize(
    "module",
    [
        "hexrun_gym.eval.evaluate",
        "hexrun_gym.eval.pretrained",
        "hexrun_gym.eval.open_loop",
        "hexrun_gym.eval.videos",
        "hexrun_gym.research.sweep",
        "hexrun_gym.research.paper",
        "hexrun_gym.envs.rendering",
        "hexrun_gym.envs.vector",
    ],
)
def test_library_modules_do_not_load_the_command_line(module: str) -> None:
    assert _loaded_after(f"import {module}") == []
