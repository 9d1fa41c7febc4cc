"""Shared fixtures of the Python tests."""

from __future__ import annotations

import os

import pytest

# Never open windows in the tests (human render mode then raises, saying why).
os.environ.pop("DISPLAY", None)
os.environ.pop("WAYLAND_DISPLAY", None)
os.environ.setdefault("MPLBACKEND", "Agg")

import hexrun_gym  # noqa: F401  (registers the ids)

ENV_IDS = ["HexRun-v0", "HexRunTerrain-v0", "HexRunSpeed-v0"]


@pytest.fixture(params=ENV_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    return str(request.param)


def readme_snippet(name: str) -> str:
    """The code block that follows ``<!-- snippet: NAME -->`` in README.md, as written."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    marker = f"<!-- snippet: {name} -->"
    if marker not in text:
        raise LookupError(f"README.md has no {marker}")
    after = text.split(marker, 1)[1].lstrip()
    if not after.startswith("```"):
        raise LookupError(f"README.md: no code block right after {marker}")
    return after.split("\n", 1)[1].split("\n```", 1)[0] + "\n"


@pytest.fixture(scope="module")
def ray_local():  # type: ignore[no-untyped-def]
    """A real local Ray for the test module (2 CPUs, no dashboard), never a cluster that something
    else started on this machine, shut down after it (other modules start their own); skips where
    the [ray] extra is not installed."""
    ray = pytest.importorskip("ray", reason='the [ray] extra is not installed (pip install "hexrun[ray]")')
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
