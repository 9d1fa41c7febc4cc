"""The native vector env: equal to Gymnasium's SyncVectorEnv over single envs, bit for bit, in each
autoreset mode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from ids import fixed_step

from hexrun_gym.envs.base import NUM_ACTIONS
from hexrun_gym.envs.vector import HexRunVectorEnv


def test_make_vec_uses_the_native_batch() -> None:
    venv = gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=3))
    assert isinstance(venv.unwrapped, HexRunVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (3, 21) and venv.action_space.shape == (3, NUM_ACTIONS)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, 21) and obs.dtype == np.float64
    obs2, rew, te, tr, info = venv.step(venv.action_space.sample())
    assert rew.shape == (3,) and te.dtype == bool and tr.dtype == bool
    assert info["contacts"].shape == (3, 6) and info["_x_position"].all()
    assert not np.shares_memory(obs, obs2)
    venv.close()


def test_vector_env_equals_single_envs(env_id: str) -> None:
    n, max_steps = 4, 60
    native = gym.make_vec(env_id, **fixed_step(env_id, num_envs=n, max_episode_steps=max_steps))
    sync = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"copy": True},
        **fixed_step(env_id, max_episode_steps=max_steps),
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
        a = rng.uniform(-1.5, 1.5, (n, NUM_ACTIONS)).astype(np.float32)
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
        venv.step(np.zeros((2, NUM_ACTIONS), np.float32))
    with pytest.raises(ValueError, match="not finite"):
        venv.step(np.full((3, NUM_ACTIONS), np.nan, np.float32))
    state = venv.get_state(0)
    o1, *_ = venv.step(np.zeros((3, NUM_ACTIONS), np.float32))
    venv.set_state(0, state)
    o2, *_ = venv.step(np.zeros((3, NUM_ACTIONS), np.float32))
    np.testing.assert_array_equal(o1[0], o2[0])
    frames = HexRunVectorEnv(num_envs=2, render_mode="rgb_array", width=64, height=48)
    frames.reset(seed=0)
    imgs = frames.render()
    assert imgs is not None and len(imgs) == 2 and imgs[0].shape == (48, 64, 3)


def _assert_infos_equal(a: dict, b: dict, where: str) -> None:
    # Every key of the native info is in the sync one and equal where its mask says so.
    for key, value in a.items():
        if key.startswith("_"):
            continue
        assert key in b, f"{where}: {key}"
        if isinstance(value, dict):
            _assert_infos_equal(value, b[key], f"{where}/{key}")
            continue
        mask = a[f"_{key}"]
        np.testing.assert_array_equal(mask, b[f"_{key}"], err_msg=f"{where}: _{key}")
        if key == "final_obs":
            for i in np.flatnonzero(mask):
                np.testing.assert_array_equal(value[i], b[key][i], err_msg=f"{where}: final_obs[{i}]")
        else:
            np.testing.assert_array_equal(value[mask], b[key][mask], err_msg=f"{where}: {key}")


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_autoreset_modes_equal_sync_vector_env(mode: AutoresetMode) -> None:
    n, max_steps = 4, 30
    kw = {"max_episode_steps": max_steps, "max_pitch": 0.2}  # pitch ≈ −0.12 at the apex: some falls
    native = gym.make_vec("HexRunTerrain-v2", **fixed_step("HexRunTerrain-v2", num_envs=n, autoreset_mode=mode, **kw))
    sync = gym.make_vec(
        "HexRunTerrain-v2",
        num_envs=n,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **fixed_step("HexRunTerrain-v2", **kw),
    )
    assert native.autoreset_mode == mode and native.metadata["autoreset_mode"] == mode
    assert sync.metadata["autoreset_mode"] == mode
    o1, i1 = native.reset(seed=7)
    o2, i2 = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    _assert_infos_equal(i1, i2, "reset")
    rng = np.random.default_rng(1)
    ends = falls = 0
    for k in range(150):
        a = rng.uniform(-1.5, 1.5, (n, NUM_ACTIONS)).astype(np.float32)
        o1, r1, te1, tr1, i1 = native.step(a)
        o2, r2, te2, tr2, i2 = sync.step(a)
        where = f"{mode.name} step {k}"
        np.testing.assert_array_equal(o1, o2, err_msg=where)
        np.testing.assert_array_equal(r1, r2, err_msg=where)
        np.testing.assert_array_equal(te1, te2, err_msg=where)
        np.testing.assert_array_equal(tr1, tr2, err_msg=where)
        _assert_infos_equal(i1, i2, where)
        if mode == AutoresetMode.SAME_STEP:
            assert ("final_obs" in i1) == bool((te1 | tr1).any())
        done = te1 | tr1
        ends += int(done.sum())
        falls += int(te1.sum())
        if mode == AutoresetMode.DISABLED and done.any():
            with pytest.raises(ValueError, match="autoreset disabled"):
                native.step(a)
            o1, i1 = native.reset(options={"reset_mask": done})
            o2, i2 = sync.reset(options={"reset_mask": done})
            np.testing.assert_array_equal(o1, o2, err_msg=where)
            _assert_infos_equal(i1, i2, f"{where} reset")
    assert ends >= n and falls >= 1  # autoreset and a fall's termination_reason were exercised
    native.close()
    sync.close()


def test_autoreset_mode_argument() -> None:
    v = gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2, autoreset_mode="SameStep"))
    assert v.autoreset_mode is AutoresetMode.SAME_STEP
    assert HexRunVectorEnv(num_envs=2).autoreset_mode is AutoresetMode.NEXT_STEP
    with pytest.raises(ValueError, match=r"autoreset_mode = 'same_step': allowed AutoresetMode\.NEXT_STEP"):
        HexRunVectorEnv(num_envs=2, autoreset_mode="same_step")
    # Gymnasium passes no vector_kwargs to a vector entry point (docs/envs.md says to use the
    # keyword): if a Gymnasium version starts to, this fails and docs/envs.md should say so.
    with pytest.raises(gym.error.Error, match="vector_kwargs"):
        gym.make_vec(
            "HexRun-v2",
            num_envs=2,
            vectorization_mode="vector_entry_point",
            vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        )


def test_vector_info_events_opt_in() -> None:
    plain = gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2))
    with_events = gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2, info_events=True))
    plain.reset(seed=0)
    with_events.reset(seed=0)
    for _ in range(20):
        *_, info = plain.step(np.zeros((2, NUM_ACTIONS), np.float32))
        *_, info_e = with_events.step(np.zeros((2, NUM_ACTIONS), np.float32))
        assert "events" not in info
        assert all(v.dtype != object for k, v in info.items() if k != "termination_reason")
        assert [len(e) for e in info_e["events"]] == list(info_e["num_events"])
        assert info_e["events"][1] == with_events.unwrapped.events(1)
