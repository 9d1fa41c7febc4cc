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


@pytest.fixture(scope="module")
def ray_local():  # type: ignore[no-untyped-def]
    """A real local Ray for the test module (2 CPUs, no dashboard), never a cluster that something
    else started on this machine, shut down after it (other modules start their own); skips where
    the [ray] extra is not installed."""
    ray = pytest.importorskip("ray", reason='the [ray] extra is not installed (pip install "hexrun[ray]")')
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
