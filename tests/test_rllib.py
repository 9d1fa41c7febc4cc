"""RLlib: the env classes take RLlib's positional ``env_config``; ``env="HexRun-v2"`` resolves in
RLlib's env runners through Ray's worker set-up hook (the snippet of docs/integrations.md, run as written on a
fresh local Ray); an env class with its ``env_config`` trains on a real local Ray."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from readme_snippets import readme_snippet

from hexrun_gym.envs import HexRunEnv, HexRunSpeedEnv, HexRunTerrainEnv
from hexrun_gym.envs.base import NUM_ACTIONS

ROOT = Path(__file__).resolve().parents[1]


class EnvContext(dict):  # type: ignore[type-arg]
    """Stands in for ``ray.rllib.env.EnvContext`` where Ray is absent: a dict with attributes."""

    worker_index = 1
    num_workers = 2


def _env_context(cfg: dict) -> dict:  # type: ignore[type-arg]
    try:
        from ray.rllib.env.env_context import EnvContext as RLlibEnvContext
    except ImportError:
        return EnvContext(cfg)
    return RLlibEnvContext(cfg, worker_index=1, num_workers=2)


@pytest.mark.parametrize("cls", [HexRunEnv, HexRunTerrainEnv, HexRunSpeedEnv])
def test_env_classes_take_a_positional_env_config(cls: type) -> None:
    cfg = {"decision": "half_stride", "healthy_reward": 2.5}
    env = cls(_env_context(cfg))
    same = cls(**cfg)
    assert env._core.config()["healthy_reward"] == 2.5
    assert env._core.config() == same._core.config()
    o1, _ = env.reset(seed=3)
    o2, _ = same.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    a = np.full(NUM_ACTIONS, 0.1, np.float32)
    np.testing.assert_array_equal(env.step(a)[0], same.step(a)[0])
    # Mapping plus keywords: both apply; the defaults stay defaults.
    both = cls({"healthy_reward": 2.5}, decision="half_stride")
    assert both._core.config() == same._core.config()
    assert cls({})._core.config() == cls()._core.config()


def test_env_config_bad_keys_raise_value_error_naming_them() -> None:
    with pytest.raises(ValueError, match=r"env_config: unknown keys \['num_envs', 'not_a_setting'\]"):
        HexRunTerrainEnv({"num_envs": 4, "not_a_setting": 1, "healthy_reward": 3.0})
    with pytest.raises(ValueError, match=r"\['healthy_reward'\] also given as keyword"):
        HexRunEnv({"healthy_reward": 2.0}, healthy_reward=3.0)
    with pytest.raises(TypeError, match="env_config must be a mapping"):
        HexRunEnv([("healthy_reward", 2.0)])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="healthy_reward"):  # a bad value still names the setting
        HexRunEnv({"healthy_reward": float("nan")})
    with pytest.raises(TypeError):  # unknown keywords keep Python's TypeError
        HexRunEnv(not_a_setting=1)


def test_readme_rllib_snippet_runs_with_ids_in_remote_env_runners(tmp_path: Path) -> None:
    pytest.importorskip("ray.rllib", reason='the [ray] extra is not installed (pip install "hexrun[ray]")')
    # As written, in a fresh process and a fresh local Ray (RAY_ADDRESS=local: never a cluster
    # that something else started on this machine). The snippet does not import hexrun_gym: the
    # worker set-up hook is what makes the id resolve in the remote env runner.
    code = readme_snippet("rllib")
    assert "import hexrun_gym" not in code and "num_env_runners=1" in code
    env = {**os.environ, "RAY_ADDRESS": "local", "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-6000:]
    steps, ret = r.stdout.strip().splitlines()[-1].split()
    assert float(steps) >= 200
    assert np.isfinite(float(ret)) and float(ret) > 0


def test_rllib_ppo_on_an_env_class_with_env_config(ray_local: object) -> None:
    pytest.importorskip("ray.rllib", reason='the [ray] extra is not installed (pip install "hexrun[ray]")')
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    config = (
        PPOConfig()
        .environment(HexRunTerrainEnv, env_config={"decision": "half_stride", "impulse_force": 0.0})
        .env_runners(num_env_runners=0, num_envs_per_env_runner=2, rollout_fragment_length=100)
        .training(train_batch_size_per_learner=200, minibatch_size=100, num_epochs=1)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[16, 16]))
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        result = algo.train()
        runner = algo.env_runner_group.local_env_runner
        envs = [e.unwrapped for e in runner.env.unwrapped.envs]
    finally:
        algo.stop()
    assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 200
    assert len(envs) == 2 and all(isinstance(e, HexRunTerrainEnv) for e in envs)
    for e in envs:
        cfg = e._core.config()
        assert cfg["decision"] == "half_stride" and cfg["impulse_force"] == 0.0
