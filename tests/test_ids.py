"""The ids as Gymnasium means them: the latest version of each family passes Gymnasium's
``check_env`` with warnings as errors, and every out-of-date id, which Gymnasium warns about, is
bit for bit its latest id with the settings it named (``hexrun_gym.envs.OUT_OF_DATE_IDS``)."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

from hexrun_gym.envs import ENV_IDS, LATEST_IDS, OUT_OF_DATE_IDS

_OUT_OF_DATE = r"is out of date\. You should consider upgrading to version"


@pytest.mark.parametrize("env_id", LATEST_IDS)
def test_check_env_passes_on_every_latest_id_with_warnings_as_errors(
    env_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Gymnasium's check_env with its defaults, on a headless machine: the render check makes every
    # render mode, "human" too, which then warns once that it shows nothing (and raises nothing).
    from hexrun_gym.envs.rendering import NoWindowWarning

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("error")
        warnings.simplefilter("always", NoWindowWarning)
        env = gym.make(env_id)
        check_env(env.unwrapped)
        env.close()
        venv = gym.make_vec(env_id, num_envs=2)
        venv.reset(seed=0)
        venv.close()
    assert [w.category for w in caught] == [NoWindowWarning]
    assert "render_mode='human' shows nothing here: no display" in str(caught[0].message)


def test_every_id_is_latest_or_out_of_date() -> None:
    assert set(ENV_IDS) == set(LATEST_IDS) | set(OUT_OF_DATE_IDS)
    assert not set(LATEST_IDS) & set(OUT_OF_DATE_IDS)
    for old, (new, _) in OUT_OF_DATE_IDS.items():
        assert new in LATEST_IDS and old.split("-v")[0] == new.split("-v")[0], old
        assert int(old.rsplit("-v", 1)[1]) < int(new.rsplit("-v", 1)[1]), old


def _rollout(env: gym.Env, seed: int, steps: int) -> list[Any]:
    rng = np.random.default_rng(seed)
    out: list[Any] = [env.reset(seed=seed)]
    for _ in range(steps):
        step = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


@pytest.mark.parametrize("old", sorted(OUT_OF_DATE_IDS))
def test_out_of_date_ids_warn_and_equal_their_latest_id_with_its_settings(old: str) -> None:
    new, kwargs = OUT_OF_DATE_IDS[old]
    with pytest.warns(DeprecationWarning, match=_OUT_OF_DATE):
        a = gym.make(old)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b = gym.make(new, **kwargs)
    assert a.spec is not None and b.spec is not None
    assert a.spec.max_episode_steps == b.spec.max_episode_steps
    assert a.observation_space == b.observation_space and a.action_space == b.action_space
    steps = int(a.spec.max_episode_steps or 0) + 10  # through a truncation and a reset
    ra, rb = _rollout(a, 7, steps), _rollout(b, 7, steps)
    assert len(ra) == len(rb)
    for x, y in zip(ra, rb):
        assert data_equivalence(x, y, exact=True)
    a.close()
    b.close()
    # The native batch too (its entry point gets the same settings).
    with pytest.warns(DeprecationWarning, match=_OUT_OF_DATE):
        va = gym.make_vec(old, num_envs=3)
    vb = gym.make_vec(new, num_envs=3, **kwargs)
    rng = np.random.default_rng(3)
    assert data_equivalence(va.reset(seed=11), vb.reset(seed=11), exact=True)
    for _ in range(60):
        act = rng.uniform(-1, 1, va.action_space.shape).astype(np.float32)
        assert data_equivalence(va.step(act), vb.step(act), exact=True)
    va.close()
    vb.close()
