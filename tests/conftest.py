"""Shared fixtures of the Python tests."""

from __future__ import annotations

import os

import pytest

# Never open windows in the tests (human render mode then warns once and shows nothing).
os.environ.pop("DISPLAY", None)
os.environ.pop("WAYLAND_DISPLAY", None)
os.environ.setdefault("MPLBACKEND", "Agg")

import hexrun_gym  # noqa: F401  (registers the ids)
from hexrun_gym.envs import LATEST_IDS


@pytest.fixture(autouse=True, scope="session")
def _sb3_log_dir(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Stable-Baselines3 makes a log folder (``SB3-<time>`` in the system's temp folder) for every
    ``learn`` without a logger of its own: keep the tests' in pytest's temporary folders."""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))


@pytest.fixture(params=LATEST_IDS)
def env_id(request: pytest.FixtureRequest) -> str:
    """Each latest id; the tests make it with ``ids.FIXED_STEP[env_id]`` (or with its own
    settings where they say so)."""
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


@pytest.fixture
def tiny_fast_run(tmp_path):  # type: ignore[no-untyped-def]
    """Trains ``training.fast`` on the terrain task for 4 × 256 steps (16 envs × 16, 2 epochs of 2
    minibatches, a 16-16 net, no evaluation) with ``overrides``; returns the run's ``config.json``
    and the policy file's arrays (its metadata left out)."""
    import json

    import numpy as np

    from training import fast

    def run(name: str, **overrides):  # type: ignore[no-untyped-def]
        cfg = fast.load_config("terrain")
        cfg.update(total_timesteps=4 * 256, num_envs=16, n_steps=16, epochs=2, minibatches=2, progress_bar=False)
        cfg.update(hidden=[16, 16], **overrides)
        cfg["eval"] = {"freq": 0, "episodes": 1}
        out = fast.train(cfg, tmp_path / name)
        meta = json.loads((out / "config.json").read_text())
        with np.load(out / "policy.npz") as z:
            return meta, {k: z[k] for k in z.files if k != "meta"}

    return run
