"""Decisions at events (``decision="touchdown"``) and mode independence: on the ``control_dt``
time grid a constant action runs the same trajectory, bit for bit, whatever the decision mode, in
the single env, the native vector env and the SB3 adapter; the terrain task's landing
observations; per-member terrain settings of a batch."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from hexrun_gym.envs import TERRAIN_TOUCHDOWN, TOUCHDOWN
from hexrun_gym.envs.base import NUM_ACTIONS

MODES = ("fixed", "half_stride", "touchdown")
#: The terrain task with pushes every 1 to 3 time units, ground and pushes on their own streams.
PUSHED: dict[str, Any] = {"streams": "split", "impulse_interval": (1.0, 3.0)}


def _zero_action_run(env_id: str, mode: str, horizon: float, **kw: Any) -> tuple[list[Any], dict[float, Any]]:
    """Every engine event of a zero-action episode up to ``horizon`` (or its fall), and the
    engine state at every step end, by time."""
    env = gym.make(env_id, decision=mode, time_grid="control_dt", max_episode_steps=None, **kw).unwrapped
    env.reset(seed=4)
    events: list[Any] = []
    ends: dict[float, Any] = {}
    zero = np.zeros(NUM_ACTIONS)
    while True:
        _, _, terminated, _, info = env.step(zero)
        events += env.events()
        ends[info["time"]] = env.sim_state
        if terminated or info["time"] >= horizon:
            return events, ends


@pytest.mark.parametrize(("env_id", "kw"), [("HexRun-v2", {}), ("HexRunTerrain-v2", PUSHED)])
def test_zero_action_runs_the_same_trajectory_in_every_decision_mode(env_id: str, kw: dict[str, Any]) -> None:
    runs = {mode: _zero_action_run(env_id, mode, 30.0, **kw) for mode in MODES}
    events = runs["fixed"][0]
    assert len(events) > 150
    for mode in MODES[1:]:
        other = runs[mode][0]
        n = min(len(other), len(events))
        assert n > 150
        assert other[:n] == events[:n], mode
    # The step ends of the two event modes at the same times hold the same states (the apexes).
    half, touch = runs["half_stride"][1], runs["touchdown"][1]
    common = sorted(set(half) & set(touch))
    assert len(common) > len(half) // 2
    assert all(half[t] == touch[t] for t in common)
    assert len(touch) > 1.5 * len(half)


def _ground(mode: str, seed: int, **kw: Any) -> tuple[Any, float]:
    """The terrain task's ground over x in [0, 80] after a zero-action run of 40 time units, and
    how far it is generated for sure (25 ahead of the body)."""
    env = gym.make("HexRunTerrain-v2", decision=mode, max_episode_steps=None, impulse_interval=(1.0, 3.0), **kw)
    core = env.unwrapped
    core.reset(seed=seed)
    while core.sim_state.t < 40.0 and core.sim_state.failure is None:
        core.step(np.zeros(NUM_ACTIONS))
    d = core._core.render_data(0.0, 80.0, 4001)
    return d["terrain_z"], float(d["body"][0]) + 25.0


def _same_ground(seed: int, **kw: Any) -> bool:
    (a, xa), (b, xb) = _ground("fixed", seed, **kw), _ground("half_stride", seed, **kw)
    k = int(min(xa, xb) / 80.0 * 4000)
    return bool(np.array_equal(a[:k], b[:k]))


def test_split_streams_make_the_ground_independent_of_the_decision_mode() -> None:
    # With one stream (the v2 default) the pushes' draws interleave with the ground's at step
    # ends, so another decision mode can run on another ground; with streams="split" it cannot.
    differ = [s for s in range(12) if not _same_ground(s)]
    assert differ
    assert all(_same_ground(s, streams="split") for s in differ)


def test_touchdown_steps_end_at_a_landing_or_an_apex() -> None:
    env = gym.make("HexRunTerrain-v2", **TERRAIN_TOUCHDOWN)
    names = env.unwrapped.observation_names
    k = names.index("landed_LF")
    assert names[k:] == [
        *(f"landed_{leg}" for leg in ("LF", "RM", "LH", "RF", "LM", "RH")),
        *(f"compression_{leg}" for leg in ("LF", "RM", "LH", "RF", "LM", "RH")),
        "since_landing_left",
        "since_landing_right",
        "ended_at_touchdown",
        "ended_at_apex",
    ]
    assert env.observation_space.shape == (len(names),)
    obs, _ = env.reset(seed=1)
    kinds = []
    for _ in range(60):
        obs, _, terminated, _, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        if terminated:
            break
        t, kind, leg = env.unwrapped.events()[-1]
        kinds.append(kind)
        assert t == info["time"]
        assert (obs[names.index("ended_at_touchdown")], obs[names.index("ended_at_apex")]) == (
            (1.0, 0.0) if kind == "touchdown" else (0.0, 1.0)
        )
        if kind == "touchdown":
            tripod = "left" if leg in ("LF", "RM", "LH") else "right"
            assert obs[names.index(f"since_landing_{tripod}")] == 0.0
            assert obs[names.index(f"compression_{leg}")] == pytest.approx(0.0, abs=1e-9)
    assert kinds.count("touchdown") > 20 and kinds.count("apex") > 20
    assert set(kinds) == {"touchdown", "apex"}


def test_the_latest_ids_keep_their_observation() -> None:
    # The new components come with the setting only: HexRunTerrain-v2 keeps its 31.
    assert gym.make("HexRunTerrain-v2").observation_space.shape == (31,)
    assert gym.make("HexRunTerrain-v2", **TERRAIN_TOUCHDOWN).observation_space.shape == (47,)
    assert gym.make("HexRun-v2", **TOUCHDOWN).observation_space.shape == (21,)


@pytest.mark.parametrize("autoreset", ["NextStep", "SameStep", "Disabled"])
def test_touchdown_vector_env_equals_single_envs(autoreset: str) -> None:
    from gymnasium.vector import AutoresetMode

    n, kw = 3, {**TERRAIN_TOUCHDOWN, "max_episode_steps": 30, "max_step_height": 0.45, "max_level": 1.35}
    mode = getattr(AutoresetMode, {"NextStep": "NEXT_STEP", "SameStep": "SAME_STEP", "Disabled": "DISABLED"}[autoreset])
    native = gym.make_vec("HexRunTerrain-v2", n, autoreset_mode=mode, **kw)
    sync = gym.make_vec(
        "HexRunTerrain-v2", n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode, "copy": True}, **kw
    )
    o1, _ = native.reset(seed=7)
    o2, _ = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ends = 0
    for k in range(90):
        a = rng.uniform(-1, 1, (n, NUM_ACTIONS)).astype(np.float32)
        o1, r1, te1, tr1, i1 = native.step(a)
        o2, r2, te2, tr2, i2 = sync.step(a)
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {k}")
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(te1 | tr1, te2 | tr2)
        np.testing.assert_array_equal(i1["time"], i2["time"])
        done = te1 | tr1
        ends += int(done.sum())
        if autoreset == "Disabled" and done.any():
            native.reset(options={"reset_mask": done})
            sync.reset(options={"reset_mask": done})
    assert ends >= n
    native.close()
    sync.close()


@pytest.mark.parametrize("mode", MODES)
def test_an_episode_lasts_its_time_however_often_the_policy_decides(mode: str) -> None:
    """With ``max_episode_time`` an episode is truncated when its simulated time is up, in every
    decision mode, the single env and the native batch alike; the fastest pattern (frequency +1:
    more decisions per time unit) runs exactly as long as the zero action, and with
    ``reward_per="time"`` the healthy terms add up to the same total for both."""
    kw = {"decision": mode, "time_grid": "control_dt", "max_episode_time": 6.0, "reward_per": "time"}
    kw["max_episode_steps"] = 10_000
    fast = np.zeros(NUM_ACTIONS, np.float32)
    fast[0] = 1.0
    runs = []
    for action in (np.zeros(NUM_ACTIONS, np.float32), fast):
        env = gym.make("HexRun-v2", **kw)
        env.reset(seed=2)
        steps, healthy, truncated = 0, 0.0, False
        while not truncated:
            _, _, terminated, truncated, info = env.step(action)
            assert not terminated
            steps, healthy = steps + 1, healthy + info["reward_healthy"]
        assert info["time"] == pytest.approx(6.0, abs=1e-9)
        runs.append((steps, healthy))
        # The batch truncates its member at the same step, with the same observation.
        venv = gym.make_vec("HexRun-v2", 2, **kw)
        venv.reset(seed=2)
        for k in range(steps):
            _, _, te, tr, _ = venv.step(np.stack([action, action]))
            assert not te.any() and tr.tolist() == [k == steps - 1] * 2, k
        venv.close()
    (n0, h0), (n1, h1) = runs
    assert h1 == pytest.approx(h0, rel=1e-9) and h0 == pytest.approx(6.0 / 0.05, rel=1e-9)
    if mode != "fixed":
        assert n1 > n0  # more decisions, the same time
    # Without the setting nothing is truncated by the env (Gymnasium's step limit does it).
    env = gym.make("HexRun-v2", decision=mode, max_episode_steps=10_000)
    env.reset(seed=2)
    for _ in range({"fixed": 200, "half_stride": 8, "touchdown": 16}[mode]):
        _, _, _, truncated, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        assert not truncated
    assert info["time"] > 6.0


def test_touchdown_sb3_adapter_equals_single_envs() -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    n, kw = 2, {**TERRAIN_TOUCHDOWN, "max_episode_steps": 25}
    venv = HexRunSB3VecEnv("HexRunTerrain-v2", num_envs=n, seed=3, **kw)
    singles = [gym.make("HexRunTerrain-v2", **kw) for _ in range(n)]
    obs = venv.reset()
    for i, e in enumerate(singles):
        np.testing.assert_array_equal(obs[i], e.reset(seed=3 + i)[0])
    rng = np.random.default_rng(2)
    for _ in range(60):
        a = rng.uniform(-1, 1, (n, NUM_ACTIONS)).astype(np.float32)
        obs, _, dones, _ = venv.step(a)
        for i, e in enumerate(singles):
            o, _, te, tr, _ = e.step(a[i])
            assert dones[i] == (te or tr)
            if te or tr:
                o, _ = e.reset()
            np.testing.assert_array_equal(obs[i], o)


def test_a_member_takes_its_own_terrain_level_at_reset() -> None:
    kw = {**TERRAIN_TOUCHDOWN, "max_step_height": 0.55, "max_level": 1.65}
    venv = gym.make_vec("HexRunTerrain-v2", 3, **kw)
    levels = [(0.25, 0.75), None, (0.45, 1.35)]
    obs, _ = venv.reset(seed=[5, 6, 7], options={"terrain": levels})
    singles = [
        gym.make("HexRunTerrain-v2", **{**kw, "max_step_height": lv[0], "max_level": lv[1]} if lv else kw)
        for lv in levels
    ]
    for i, e in enumerate(singles):
        np.testing.assert_array_equal(obs[i], e.reset(seed=5 + i)[0])
    rng = np.random.default_rng(0)
    for _ in range(150):  # autoresets keep the members' levels
        a = rng.uniform(-1, 1, (3, NUM_ACTIONS)).astype(np.float32)
        obs, *_ = venv.step(a)
        for i, e in enumerate(singles):
            if getattr(e, "_pending_reset", False):
                o, _ = e.reset()
                e._pending_reset = False  # type: ignore[attr-defined]
            else:
                o, _, t1, t2, _ = e.step(a[i])
                e._pending_reset = t1 or t2  # type: ignore[attr-defined]
            np.testing.assert_array_equal(obs[i], o)
    # Errors name the parameter and change nothing.
    before = venv.unwrapped.get_state(0)
    with pytest.raises(
        ValueError, match=r"terrain\[1\]: observation terrain_0.20 would range over \[-4, 4\], outside the batch"
    ):
        venv.reset(options={"terrain": [None, (0.5, 2.0), None]})
    with pytest.raises(ValueError, match=r"terrain\[0\]: max_step_height = 1.5: allowed \[0, 1\]"):
        venv.reset(options={"terrain": [(1.5, 1.5), None, None]})
    with pytest.raises(ValueError, match=r"terrain\[2\]: max_level = 0.2 must be >= max_step_height"):
        venv.reset(options={"terrain": [None, None, (0.3, 0.2)]})
    assert venv.unwrapped.get_state(0) == before
    with pytest.raises(ValueError, match="only the terrain task"):
        gym.make_vec("HexRun-v2", 2).reset(options={"terrain": [None, None]})
