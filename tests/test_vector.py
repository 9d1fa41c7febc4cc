"""The native vector env and the SB3 adapter: equal to single envs bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from hexrun_gym.vector import HexRunVectorEnv


def test_make_vec_uses_the_native_batch() -> None:
    venv = gym.make_vec("HexRun-v0", num_envs=3)
    assert isinstance(venv.unwrapped, HexRunVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (3, 21) and venv.action_space.shape == (3, 8)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, 21) and obs.dtype == np.float64
    obs2, rew, te, tr, info = venv.step(venv.action_space.sample())
    assert rew.shape == (3,) and te.dtype == bool and tr.dtype == bool
    assert info["contacts"].shape == (3, 6) and info["_x_position"].all()
    assert not np.shares_memory(obs, obs2)
    venv.close()


def test_vector_env_equals_single_envs(env_id: str) -> None:
    n, max_steps = 4, 60
    native = gym.make_vec(env_id, num_envs=n, max_episode_steps=max_steps)
    sync = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"copy": True}, max_episode_steps=max_steps
    )
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(3)
    keys = [
        "x_position",
        "x_velocity",
        "reward_forward",
        "reward_ctrl",
        "reward_healthy",
        "cost_of_transport",
        "contacts",
        "slip",
    ]
    ends = 0
    for k in range(200):
        a = rng.uniform(-1.5, 1.5, (n, 8)).astype(np.float32)
        o1, r1, te1, tr1, i1 = native.step(a)
        o2, r2, te2, tr2, i2 = sync.step(a)
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {k}")
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)
        for key in keys:
            np.testing.assert_array_equal(i1[key], i2[key], err_msg=key)
        ends += int((te1 | tr1).sum())
    assert ends >= n  # autoreset was exercised
    native.close()
    sync.close()


def test_vector_partial_reset_and_errors() -> None:
    venv = HexRunVectorEnv(num_envs=3)
    obs, _ = venv.reset(seed=[1, None, 3])
    before = obs.copy()
    obs, _ = venv.reset(options={"reset_mask": np.array([True, False, False])})
    np.testing.assert_array_equal(obs[1:], before[1:])
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 8), np.float32))
    with pytest.raises(ValueError, match="not finite"):
        venv.step(np.full((3, 8), np.nan, np.float32))
    state = venv.get_state(0)
    o1, *_ = venv.step(np.zeros((3, 8), np.float32))
    venv.set_state(0, state)
    o2, *_ = venv.step(np.zeros((3, 8), np.float32))
    np.testing.assert_array_equal(o1[0], o2[0])
    frames = HexRunVectorEnv(num_envs=2, render_mode="rgb_array", width=64, height=48)
    frames.reset(seed=0)
    imgs = frames.render()
    assert imgs is not None and len(imgs) == 2 and imgs[0].shape == (48, 64, 3)


def test_sb3_adapter_matches_single_envs_and_trains() -> None:
    pytest.importorskip("stable_baselines3", reason="the [sb3] extra is not installed")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from hexrun_gym.sb3 import HexRunSB3VecEnv

    n, max_steps = 3, 40
    venv = HexRunSB3VecEnv("HexRun-v0", num_envs=n, seed=5, max_episode_steps=max_steps)
    singles = [gym.make("HexRun-v0", max_episode_steps=max_steps) for _ in range(n)]
    obs = venv.reset()
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=5 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    for _ in range(100):
        a = rng.uniform(-1, 1, (n, 8)).astype(np.float32)
        obs, rew, dones, infos = venv.step(a)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(a[i])
            assert np.float32(r) == rew[i]
            assert dones[i] == (te or tr)
            if te or tr:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["TimeLimit.truncated"] == (tr and not te)
                o, _ = e.reset()
            np.testing.assert_array_equal(obs[i], o)
    model = PPO(
        "MlpPolicy",
        VecMonitor(HexRunSB3VecEnv("HexRun-v0", num_envs=4, seed=0)),
        n_steps=32,
        batch_size=64,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
    model.learn(256)
    assert venv.get_attr("dt") == [0.05] * n
    assert len(venv.env_method("get_state")) == n
