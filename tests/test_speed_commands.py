"""The speed task's changing targets (HexRunSpeed-v4): the target sequence is the seed's, alike in
the single and the vector env and whatever the policy does; the observation holds the target in
force, the distance lag and the age; the tracking error counts falls as documented; the reward and
the metric agree; HexRunSpeed-v3 is still the env it was."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from test_frozen_bits import EXPECTED, single_rollout, vector_rollout

from hexrun_gym.envs.base import NUM_ACTIONS
from hexrun_gym.eval import open_loop, pretrained
from hexrun_gym.eval.evaluate import batch_rollout, evaluate, tracking_error

ID = "HexRunSpeed-v4"
H = 50


def _episode(env: gym.Env, seed: int, policy: Any) -> dict[str, np.ndarray]:
    """One episode's per-decision rows: the observation before it, the target scored, the speed,
    the reward, start and end time and x, and whether it ended in a fall."""
    obs, info = env.reset(seed=seed)
    rows: dict[str, list[Any]] = {k: [] for k in ("obs", "target", "v", "r", "t0", "t1", "x0", "x1")}
    term = trunc = False
    while not (term or trunc):
        t0, x0 = float(info["time"]), float(info["x_position"])
        rows["obs"].append(obs)
        obs, r, term, trunc, info = env.step(policy(obs))
        rows["target"].append(info["target_speed"])
        rows["v"].append(info["x_velocity"])
        rows["r"].append(r)
        rows["t0"].append(t0)
        rows["t1"].append(info["time"])
        rows["x0"].append(x0)
        rows["x1"].append(info["x_position"])
    out = {k: np.asarray(v, dtype=np.float64) for k, v in rows.items()}
    out["fell"] = np.asarray(bool(term))
    out["last_obs"] = np.asarray(obs)
    return out


def _zero(obs: Any) -> np.ndarray:
    return np.zeros(NUM_ACTIONS, np.float32)


def test_the_targets_are_the_seeds_whatever_the_policy() -> None:
    env = gym.make(ID)
    a = _episode(env, 123, _zero)
    b = _episode(env, 123, _zero)
    sched = open_loop.load("speed")
    c = _episode(env, 123, sched.act)
    d = _episode(env, 124, _zero)
    env.close()
    assert not a["fell"] and not c["fell"] and len(a["target"]) == len(c["target"]) == H
    # Same seed: the same episode bit for bit.
    assert np.array_equal(a["obs"], b["obs"]) and np.array_equal(a["r"], b["r"])
    # Another policy moves the body differently but meets the same targets at the same decisions.
    assert not np.array_equal(a["v"], c["v"])
    assert np.array_equal(a["target"], c["target"])
    # Another seed, other targets; each held for 8 to 16 decisions, drawn in (0.6, 1.2).
    assert not np.array_equal(a["target"], d["target"])
    for e in (a, d):
        starts = np.flatnonzero(np.diff(e["target"]) != 0) + 1
        runs = np.diff(np.r_[0, starts])  # the last run may be cut by the horizon
        assert len(starts) >= 2 and np.all((runs >= 8) & (runs <= 16)), runs
        assert np.all((e["target"] >= 0.6) & (e["target"] <= 1.2))


def test_the_vector_env_meets_the_single_envs_targets_bit_for_bit() -> None:
    env = gym.make(ID)
    rng = np.random.default_rng(4)
    actions = rng.uniform(-0.3, 0.3, (2 * H + 7, 3, NUM_ACTIONS)).astype(np.float32)
    venv = gym.make_vec(ID, num_envs=3)
    vo, vinfo = venv.reset(seed=[31, 32, 33])  # type: ignore[arg-type]
    # Each member against a single env seeded alike, through an autoreset (next-step mode).
    singles = [gym.make(ID) for _ in range(3)]
    so = [s.reset(seed=31 + i)[0] for i, s in enumerate(singles)]
    pending = [False] * 3
    for t in range(len(actions)):
        vo, vr, vterm, vtrunc, vinfo = venv.step(actions[t])
        for i, s in enumerate(singles):
            if pending[i]:
                so[i], _ = s.reset()
                pending[i] = False
                assert np.array_equal(vo[i], so[i])
                continue
            so[i], r, term, trunc, info = s.step(actions[t, i])
            assert np.array_equal(vo[i], so[i]) and vr[i] == r and vterm[i] == term and vtrunc[i] == trunc
            assert vinfo["target_speed"][i] == info["target_speed"]
            pending[i] = term or trunc
    venv.close()
    for s in singles:
        s.close()
    env.close()


def test_the_observation_holds_the_target_in_force_its_lag_and_its_age() -> None:
    env = gym.make(ID)
    u = env.unwrapped
    names = list(u.observation_names)  # type: ignore[attr-defined]
    assert names[-3:] == ["target_speed", "distance_lag", "command_age"]
    k = names.index("target_speed")
    space = env.observation_space
    assert (space.low[k : k + 3] == [0.0, -10.0, 0.0]).all()  # type: ignore[index]
    assert (space.high[k : k + 3] == [50.0, 10.0, 1000.0]).all()  # type: ignore[index]
    e = _episode(env, 7, open_loop.load("speed").act)
    env.close()
    obs = e["obs"]
    # The observation before each decision shows the target that decision is scored against.
    assert np.array_equal(obs[:, k], e["target"])
    # At the reset and at every change: age 0 and lag 0; otherwise the age is the time since the
    # change and the lag v*·(t − t_c) − (x − x_c).
    change = np.r_[True, np.diff(e["target"]) != 0]
    tc = xc = 0.0
    for j in range(len(obs)):
        if change[j]:
            tc, xc = e["t0"][j], e["x0"][j]
            assert obs[j, k + 1] == 0.0 and obs[j, k + 2] == 0.0
            continue
        t, x = e["t0"][j], e["x0"][j]
        assert obs[j, k + 2] == pytest.approx(t - tc, abs=1e-12)
        assert obs[j, k + 1] == pytest.approx(e["target"][j] * (t - tc) - (x - xc), abs=1e-12)
    assert change.sum() >= 3
    # One target per episode: no lag with the step's speed tracked, no age.
    one = gym.make(ID, command_interval=(0, 0))
    assert list(one.unwrapped.observation_names)[-1] == "target_speed"  # type: ignore[attr-defined]
    assert one.observation_space.shape == (space.shape[0] - 2,)  # type: ignore[index]
    one.close()


def test_the_reward_is_the_target_less_the_speed_error() -> None:
    env = gym.make(ID)
    e = _episode(env, 9, _zero)
    env.close()
    assert np.allclose(e["r"], e["target"] - np.abs(e["v"] - e["target"]), rtol=0, atol=1e-12)
    # The decision's mean speed is its distance over its duration.
    assert np.allclose(e["v"], (e["x1"] - e["x0"]) / (e["t1"] - e["t0"]), rtol=0, atol=1e-12)


def _falling(seed: int) -> Any:
    """Extreme random actions: most episodes fall within the horizon."""
    rng = np.random.default_rng(seed)
    return lambda obs: rng.choice([-1.0, 1.0], size=(*np.shape(obs)[:-1], NUM_ACTIONS)).astype(np.float32)


def test_a_fall_counts_each_lost_decision_as_the_error_v_star() -> None:
    env = gym.make(ID)
    seeds = range(200, 216)
    fallen = []
    for s in seeds:
        e = _episode(env, s, _falling(s))
        if e["fell"]:
            fallen.append((s, e))
    env.close()
    assert sum(len(e["target"]) < H for _, e in fallen) >= 3, "too few falls before the horizon"
    for s, e in fallen:
        n = len(e["target"])
        errors = np.abs(e["v"] - e["target"])
        expected = (errors.sum() + (H - n) * e["target"][-1]) / H
        got = evaluate(_falling(s), ID, episodes=1, seed=s)["episodes_data"]
        assert got["survived"][0] == 0.0 and got["length"][0] == n
        assert got["tracking_error"][0] == pytest.approx(expected, abs=1e-12)
        # The return is what the decisions before the fall earned: the targets less the errors, and
        # return + H · error adds the fallen decisions at the target in force at the fall.
        assert got["return"][0] == pytest.approx(e["r"].sum(), abs=1e-9)
        assert got["return"][0] + H * got["tracking_error"][0] == pytest.approx(
            e["target"].sum() + (H - n) * e["target"][-1], abs=1e-9
        )
    # The helper itself: a fall at decision n of H adds (H − n)·v*; a time-out adds nothing.
    assert tracking_error(1.0, 10, True, 0.8, 50) == pytest.approx((1.0 + 40 * 0.8) / 50)
    assert tracking_error(1.0, 50, False, 0.8, 50) == pytest.approx(1.0 / 50)
    te = tracking_error(np.array([1.0, 1.0]), np.array([10, 50]), np.array([True, False]), np.array([0.8, 0.8]), 50)
    assert np.allclose(te, [(1.0 + 32.0) / 50, 0.02])


def test_the_batch_rollout_scores_falls_as_the_single_env() -> None:
    seeds = list(range(200, 216))
    rng = np.random.default_rng(11)
    actions = rng.choice([-1.0, 1.0], size=(H, len(seeds), NUM_ACTIONS)).astype(np.float32)
    step = iter(range(10**6))

    def batch_policy(obs: Any) -> np.ndarray:
        return actions[min(next(step), H - 1)]

    b = batch_rollout(batch_policy, ID, seeds)
    assert b["survived"].min() == 0.0 and np.isnan(b["speed_error"]).all()
    env = gym.make(ID)
    for i, s in enumerate(seeds):
        t = iter(range(H))
        e = _episode(env, s, lambda o, i=i, t=t: actions[next(t), i])
        n = len(e["target"])
        lost = (H - n) if e["fell"] else 0
        expected = (np.abs(e["v"] - e["target"]).sum() + lost * e["target"][-1]) / H
        assert b["length"][i] == n and b["survived"][i] == float(not e["fell"])
        assert b["tracking_error"][i] == pytest.approx(expected, abs=1e-12)
        assert b["return"][i] == pytest.approx(e["r"].sum(), abs=1e-9)
    env.close()


def test_reward_and_metric_agree_on_the_shipped_policy() -> None:
    # Per seed, return + H · tracking error is the sum of the seed's targets, the same for every
    # controller that does not fall: the controllers rank by return exactly in reverse of their
    # tracking error. On 16 held-out seeds, the shipped policy against the schedule and the paper gait.
    pol = pretrained.load("speed")
    assert (pol.env_id, pol.env_kwargs) == (ID, {})
    sched = open_loop.load("speed")
    seeds = range(pretrained.TEST_SEED_BASE, pretrained.TEST_SEED_BASE + 16)
    res = {
        name: evaluate(p, ID, len(seeds), seeds[0])["episodes_data"]
        for name, p in {"paper": None, "schedule": sched.act, "policy": pol.act}.items()
    }
    for r in res.values():
        assert np.all(np.asarray(r["survived"]) == 1.0)
    sums = {k: np.asarray(r["return"]) + H * np.asarray(r["tracking_error"]) for k, r in res.items()}
    assert np.allclose(sums["policy"], sums["schedule"], rtol=0, atol=1e-9)
    assert np.allclose(sums["policy"], sums["paper"], rtol=0, atol=1e-9)
    # Its return is above the schedule's exactly where its error is below, which is on most seeds;
    # on these 16 the mean is 0.53 of the schedule's (0.49 on the 500 of docs/training.md).
    te = {k: np.asarray(r["tracking_error"]) for k, r in res.items()}
    ret = {k: np.asarray(r["return"]) for k, r in res.items()}
    assert np.array_equal(te["policy"] < te["schedule"], ret["policy"] > ret["schedule"])
    assert np.sum(te["policy"] < te["schedule"]) >= 14
    assert te["policy"].mean() < 0.6 * te["schedule"].mean()


def test_speed_v3_is_still_the_env_of_0_1_0() -> None:
    # The digests of tests/test_frozen_bits.py's speed_distance case were recorded on 0.1.0's
    # code with the id of these settings (then HexRunSpeed-v2, in 0.1.0 HexRunSpeed-v3, bit for
    # bit): the old id itself still gives them.
    with pytest.warns(DeprecationWarning):
        assert single_rollout("HexRunSpeed-v3", {}) == EXPECTED["single/speed_distance"]
    with pytest.warns(DeprecationWarning):
        assert vector_rollout("HexRunSpeed-v3", {}) == EXPECTED["vector/speed_distance"]
    with pytest.warns(DeprecationWarning):
        v3 = gym.make("HexRunSpeed-v3")
    assert list(v3.unwrapped.observation_names)[-2:] == ["target_speed", "distance_lag"]  # type: ignore[attr-defined]
    v3.close()


def test_bad_command_intervals_are_refused_naming_the_setting() -> None:
    for bad in [(0, 3), (1.5, 3), (2, 3.5), (4, 3), (-1, 2), (1, 2e6)]:
        with pytest.raises(ValueError, match="command_interval"):
            gym.make(ID, command_interval=bad)
