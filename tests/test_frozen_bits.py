"""Bits that a refactoring must not move: rollouts of every env and decision mode (single and
vector), the research API's fixed point and the shipped policies' scores, each as a SHA-256 of its
numbers, recorded before the 0.1.0 restructuring (package layers, ids re-versioned).

A change that alters one of them alters results: it is a new env version (CONTRIBUTING.md), and
the digest here is recorded again in the same commit, saying why. Print the current digests with
``python tests/test_frozen_bits.py``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hexrun_gym
from hexrun_gym.envs import SPEED_CONSTANT, TERRAIN_TOUCHDOWN, TOUCHDOWN
from hexrun_gym.eval import pretrained
from hexrun_gym.eval.tasks import TASKS

#: Case → (id, keyword arguments): every family and decision mode, at the latest ids.
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "flat_control_dt": ("HexRun-v2", {"decision": "fixed", "max_episode_steps": 1000}),
    "terrain_control_dt": (
        "HexRunTerrain-v2",
        {"decision": "fixed", "healthy_reward": 1.0, "max_episode_steps": 1000},
    ),
    "speed_control_dt": (
        "HexRunSpeed-v4",
        {**SPEED_CONSTANT, "decision": "fixed", "tracking": "speed", "max_episode_steps": 1000},
    ),
    "flat_half_stride": ("HexRun-v2", {}),
    "terrain_half_stride": ("HexRunTerrain-v2", {}),
    "speed_half_stride": ("HexRunSpeed-v4", {**SPEED_CONSTANT, "tracking": "speed"}),
    "speed_distance": ("HexRunSpeed-v4", {**SPEED_CONSTANT}),
    "speed_commands": ("HexRunSpeed-v4", {}),
    "flat_touchdown": ("HexRun-v2", {**TOUCHDOWN}),
    "terrain_touchdown": ("HexRunTerrain-v2", {**TERRAIN_TOUCHDOWN}),
}

#: The digests (first 16 hex digits of SHA-256), recorded on the code before the restructuring with
#: the then ids (HexRun-v0/-v1, HexRunTerrain-v0/-v1, HexRunSpeed-v0/-v1/-v2) of these settings;
#: speed_commands (HexRunSpeed-v4's changing targets) and shipped/speed (its task and policy) recorded
#: when v4 was introduced; the touchdown cases (the terrain task's setting) when the terrain task
#: moved to decisions at touchdowns with 50 time units per episode rewarded per time.
EXPECTED: dict[str, str] = {
    "fixed_point": "42ca1d4a449417dc",
    "shipped/efficient": "ebd8adb7c9c6045a",
    "shipped/speed": "5e565ee7f8115d85",
    # Recorded again with the terrain ladder: a new shipped policy, trained across the ladder in
    # the task's touchdown setting (50 time units per episode), and its re-searched open-loop gait.
    "shipped/terrain": "e5e3e2cb61d1557f",
    "single/flat_control_dt": "65aae8e00b49f0de",
    "single/flat_half_stride": "39c373b4a8223d0c",
    "single/flat_touchdown": "b07e2f5a860dc4d5",
    "single/speed_control_dt": "7ad20523bef75ba6",
    "single/speed_commands": "9ab35283e34b6200",
    "single/speed_distance": "9dc97dadc6bf57ed",
    "single/speed_half_stride": "3a9f4e142f695703",
    "single/terrain_control_dt": "b80a8a55180afc5e",
    "single/terrain_half_stride": "2a5fa95434ba2d49",
    "single/terrain_touchdown": "d746e5223fd7497c",
    "vector/flat_control_dt": "be4cf171b11e5e65",
    "vector/flat_half_stride": "0ab8758c4754186d",
    "vector/flat_touchdown": "dc01a9a3317ed07e",
    "vector/speed_control_dt": "f382bd2cc2e9635c",
    "vector/speed_commands": "e22fbbfbe17b41b5",
    "vector/speed_distance": "b5d87475a2cc38a6",
    "vector/speed_half_stride": "12bfef5c162e9939",
    "vector/terrain_control_dt": "d73b63afa23f46f0",
    "vector/terrain_half_stride": "9deb2fa037c6834d",
    "vector/terrain_touchdown": "12e5ca7d5439c236",
}


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()[:16]


#: Info keys added after the digests were recorded (no result changed: the single env's info
#: gained the vector env's episode_step, the keys of both are now the same).
_NEWER_INFO_KEYS = ("episode_step",)


def _info_numbers(info: dict[str, Any]) -> list[float]:
    out: list[float] = []
    for key in sorted(info):
        if key in _NEWER_INFO_KEYS:
            continue
        v = info[key]
        if isinstance(v, bool | int | float | np.floating | np.integer):
            out.append(float(v))
        elif isinstance(v, np.ndarray) and v.dtype.kind in "fiub":
            out.extend(np.asarray(v, dtype=np.float64).ravel().tolist())
    return out


def single_rollout(env_id: str, kwargs: dict[str, Any], steps: int = 80) -> str:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(7)
    obs, info = env.reset(seed=11)
    rows: list[Any] = [obs, _info_numbers(info)]
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, env.action_space.shape)
        obs, reward, terminated, truncated, info = env.step(action)
        rows += [obs, [reward, terminated, truncated], _info_numbers(info)]
        if terminated or truncated:
            obs, info = env.reset()
            rows += [obs, _info_numbers(info)]
    env.close()
    return _digest(*rows)


def vector_rollout(env_id: str, kwargs: dict[str, Any], steps: int = 60) -> str:
    env = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    rng = np.random.default_rng(5)
    obs, _ = env.reset(seed=3)
    rows: list[Any] = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, env.action_space.shape))
        rows += [obs, reward, terminated, truncated]
    env.close()
    return _digest(*rows)


def fixed_point() -> str:
    fp = hexrun_gym.find_fixed_point()
    numbers = [fp.xd, fp.zd, fp.thd, fp.z, fp.th, fp.phase, fp.mean_speed, fp.half_period]
    numbers += [fp.half_stride_length, fp.cost_of_transport, fp.body_energy_fluctuation, fp.residual]
    return _digest(numbers, np.asarray(fp.floquet).real, np.asarray(fp.floquet).imag)


def shipped_scores(task: str) -> str:
    report = pretrained.compare(task, episodes=8)
    return hashlib.sha256(json.dumps(report["results"], sort_keys=True).encode()).hexdigest()[:16]


def current() -> dict[str, str]:
    out: dict[str, str] = {}
    for name, (env_id, kw) in CASES.items():
        out[f"single/{name}"] = single_rollout(env_id, kw)
        out[f"vector/{name}"] = vector_rollout(env_id, kw)
    out["fixed_point"] = fixed_point()
    for task in pretrained.available():
        out[f"shipped/{task}"] = shipped_scores(task)
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_rollouts_unchanged(name: str) -> None:
    env_id, kw = CASES[name]
    assert single_rollout(env_id, kw) == EXPECTED[f"single/{name}"]
    assert vector_rollout(env_id, kw) == EXPECTED[f"vector/{name}"]


def test_fixed_point_unchanged() -> None:
    assert fixed_point() == EXPECTED["fixed_point"]


@pytest.mark.parametrize("task", list(TASKS))
def test_shipped_scores_unchanged(task: str) -> None:
    assert shipped_scores(task) == EXPECTED[f"shipped/{task}"]


if __name__ == "__main__":
    json.dump(current(), sys.stdout, indent=4, sort_keys=True)
    print()
