"""The stable-baselines3 adapter: equal to single envs bit for bit, with every step's info terms."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from ids import fixed_step

from hexrun_gym.envs.base import NUM_ACTIONS
from hexrun_gym.envs.sb3 import HexRunSB3VecEnv


def test_sb3_adapter_matches_single_envs_and_trains() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    n, max_steps = 3, 40
    venv = HexRunSB3VecEnv("HexRun-v2", **fixed_step("HexRun-v2", num_envs=n, seed=5, max_episode_steps=max_steps))
    singles = [gym.make("HexRun-v2", **fixed_step("HexRun-v2", max_episode_steps=max_steps)) for _ in range(n)]
    obs = venv.reset()
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=5 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    for _ in range(100):
        a = rng.uniform(-1, 1, (n, NUM_ACTIONS)).astype(np.float32)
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
        VecMonitor(HexRunSB3VecEnv("HexRun-v2", **fixed_step("HexRun-v2", num_envs=4, seed=0))),
        n_steps=32,
        batch_size=64,
        n_epochs=1,
        device="cpu",
        seed=0,
    )
    model.learn(256)
    assert venv.get_attr("dt") == [0.05] * n
    assert len(venv.env_method("get_state")) == n


def test_sb3_infos_are_the_single_envs_and_feed_vec_monitor() -> None:
    from stable_baselines3.common.vec_env import VecMonitor

    n, max_steps = 3, 40
    kw = {"max_pitch": 0.14}  # pitch ≈ −0.12 at the apex: some episodes fall
    keys = ("x_velocity", "cost_of_transport", "reward_forward", "termination_reason")
    venv = VecMonitor(
        HexRunSB3VecEnv(
            "HexRunTerrain-v2", **fixed_step("HexRunTerrain-v2", num_envs=n, seed=3, max_episode_steps=max_steps, **kw)
        ),
        info_keywords=keys,
    )
    singles = [
        gym.make("HexRunTerrain-v2", **fixed_step("HexRunTerrain-v2", max_episode_steps=max_steps, **kw))
        for _ in range(n)
    ]
    venv.reset()
    for i, e in enumerate(singles):
        e.reset(seed=3 + i)
    rng = np.random.default_rng(2)
    episodes = []
    for _ in range(120):
        a = rng.uniform(-1.5, 1.5, (n, NUM_ACTIONS)).astype(np.float32)
        *_, infos = venv.step(a)
        for i, e in enumerate(singles):
            _, _, te, tr, info = e.step(a[i])
            got = infos[i]
            for key, value in info.items():
                if key == "contacts":
                    np.testing.assert_array_equal(got[key], value)
                else:
                    assert got[key] == value, key
            # At a time-out the adapter adds termination_reason "" (TimeLimit is outside the
            # single env, whose info has the key only on a fall).
            timeout = {"termination_reason"} if tr and not te else set()
            assert set(got) - {"terminal_observation", "TimeLimit.truncated", "episode"} == set(info) | timeout
            if te or tr:
                episodes.append(got["episode"])
                e.reset()
    reasons = [ep["termination_reason"] for ep in episodes]
    assert len(episodes) >= n and "" in reasons and any(r != "" for r in reasons), reasons
    assert all(set(keys) <= set(ep) for ep in episodes)
