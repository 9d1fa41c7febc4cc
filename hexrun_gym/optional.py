"""Optional dependencies: which extra of the ``hexrun`` package brings each, and one way to import
them that says so when one is missing (``gymnasium.error.DependencyNotInstalled``, whose message
names the ``pip install "hexrun[EXTRA]"`` that fixes it).

>>> from hexrun_gym.optional import require
>>> plt = require("matplotlib.pyplot", "hexrun render --bench")  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from types import ModuleType

from gymnasium.error import DependencyNotInstalled

#: Top-level module → (distribution on the package index, the extra of ``hexrun`` that pulls it).
#: The extras themselves are declared in pyproject.toml (a test checks that they agree).
EXTRAS: dict[str, tuple[str, str]] = {
    "matplotlib": ("matplotlib", "render"),
    "imageio": ("imageio", "render"),
    "imageio_ffmpeg": ("imageio-ffmpeg", "render"),
    "moviepy": ("moviepy", "render"),
    "stable_baselines3": ("stable-baselines3", "sb3"),
    "cma": ("cma", "optimize"),
    "ray": ("ray", "ray"),
}


def missing(module: str, what: str) -> DependencyNotInstalled:
    """The error for ``module`` (a dotted name; its top-level package is looked up in
    :data:`EXTRAS`) missing, for ``what`` (the feature that needs it)."""
    top = module.partition(".")[0]
    dist, extra = EXTRAS[top]
    return DependencyNotInstalled(f'{what} needs {dist}, which is not installed: pip install "hexrun[{extra}]"')


def require(module: str, what: str) -> ModuleType:
    """Imports ``module``; raises :func:`missing`'s error if its package is not installed."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        top = module.partition(".")[0]
        if e.name is not None and (e.name == top or e.name.startswith(top + ".")):
            raise missing(module, what) from e
        raise
