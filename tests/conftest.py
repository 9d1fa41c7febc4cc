"""Shared fixtures of the Python tests."""

from __future__ import annotations

import os

import pytest

# Never open windows in the tests (human render mode then draws off-screen).
os.environ.pop("DISPLAY", None)
os.environ.pop("WAYLAND_DISPLAY", None)
os.environ.setdefault("MPLBACKEND", "Agg")

import hexrun_gym  # noqa: F401  (registers the ids)

ENV_IDS = ["HexRun-v0", "HexRunTerrain-v0", "HexRunSpeed-v0"]


@pytest.fixture(params=ENV_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    return str(request.param)
