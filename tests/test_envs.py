"""The Gymnasium environments: checkers, determinism, the zero action, errors, fuzz, rendering."""

from __future__ import annotations

import copy
import inspect
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from ids import FLAT, fixed_step

import hexrun_gym
from hexrun_gym import ModelParams, Simulator
from hexrun_gym.envs import LATEST_IDS
from hexrun_gym.envs.base import NUM_ACTIONS, OBS_INDEX, OBS_SLICES
from hexrun_gym.envs.rendering import NoWindowWarning

HEIGHT, PITCH, X_VELOCITY = (OBS_INDEX[n] for n in ("height", "pitch", "x_velocity"))


def rollout(env: gym.Env, seed: int, steps: int, act_seed: int = 0) -> list[tuple]:
    rng = np.random.default_rng(act_seed)
    out = []
    obs, info = env.reset(seed=seed)
    out.append((obs, info))
    for _ in range(steps):
        a = rng.uniform(-1.2, 1.2, env.action_space.shape).astype(np.float32)
        obs, r, te, tr, info = env.step(a)
        out.append((obs, r, te, tr, info))
        if te or tr:
            obs, info = env.reset()
            out.append((obs, info))
    return out


def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id, **fixed_step(env_id))
    check_env(env.unwrapped, skip_render_check=True)  # render modes: tests/test_render.py
    env.close()


def test_fixed_target_speed_is_a_valid_box() -> None:
    # A constant target (low = high) is a task, not a degenerate observation bound.
    env = gym.make("HexRunSpeed-v4", **fixed_step("HexRunSpeed-v4", target_speed_range=(0.902, 0.902)))
    check_env(env.unwrapped, skip_render_check=True)  # render modes: tests/test_render.py
    assert env.observation_space.low[-1] < env.observation_space.high[-1]
    with pytest.raises(ValueError, match="target_speed_range"):
        gym.make("HexRunSpeed-v4", **fixed_step("HexRunSpeed-v4", target_speed_range=(-1.0, 2.0)))


def test_sb3_check_env(env_id: str) -> None:
    pytest.importorskip("stable_baselines3", reason="the [sb3] extra is not installed")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(gym.make(env_id, **fixed_step(env_id)).unwrapped, warn=True)


def test_same_seed_same_rollout(env_id: str) -> None:
    a = rollout(gym.make(env_id, **fixed_step(env_id, max_episode_steps=120)), 123, 600)
    b = rollout(gym.make(env_id, **fixed_step(env_id, max_episode_steps=120)), 123, 600)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert data_equivalence(x, y, exact=True)
    c = rollout(gym.make(env_id, **fixed_step(env_id, max_episode_steps=120)), 124, 50)
    assert not np.array_equal(a[0][0], c[0][0])


def test_zero_action_is_the_engines_open_loop_gait() -> None:
    env = gym.make("HexRun-v2", **fixed_step("HexRun-v2", reset_noise_scale=0.0))
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    sig = inspect.signature(type(u)).parameters
    h, ev = sig["h"].default, sig["event_location"].default
    sim = Simulator(ModelParams.paper(), h=h, event_location=ev)
    sim.set_state(u.start_state)
    fp = hexrun_gym.find_fixed_point(h=h, event_location=ev)
    assert sim.get_state() == fp.state == u.sim_state
    zero = np.zeros(NUM_ACTIONS, np.float32)
    for _ in range(400):
        obs, _r, te, _tr, info = env.step(zero)
        sim.step(0.05)
        assert not te
        assert u.sim_state == sim.get_state()
        x, z, th, xd, _zd, _thd = sim.body
        assert (obs[HEIGHT], obs[PITCH], obs[X_VELOCITY]) == (z, th, xd) and info["x_position"] == x
    assert np.all(obs[OBS_SLICES["feedforward"]] == 0.0)
    np.testing.assert_array_equal(u.feedforward, [0.5, 0.175 * math.pi, 0.25, 0.25, 0.25, *np.radians([35, 35, 45])])
    # The paper gait's mean speed (SPEC §9: about 0.90).
    assert abs(info["x_position"] / info["time"] - 0.90) < 0.01


def test_start_state_is_the_paper_apex() -> None:
    env = gym.make("HexRun-v2", **fixed_step("HexRun-v2", reset_noise_scale=0.0))
    env.reset(seed=0)
    st = env.unwrapped.sim_state
    x, z, th, xd, zd, thd = st.body
    want = (0.931054, 0.002222, 1.051092, -0.121116, 2.523704)
    assert np.allclose((xd, thd, z, th, st.phase), want, atol=2e-5)
    assert x == 0.0 and zd == 0.0


@pytest.mark.parametrize(
    "action",
    [
        np.full(NUM_ACTIONS, np.nan, np.float32),
        np.array([0, 0, 0, np.inf, 0, 0, 0, 0], np.float64),
        np.zeros(7, np.float32),
        np.zeros((1, NUM_ACTIONS), np.float32),
        np.zeros((), np.float32),
        [0.0] * 9,
        "forward",
    ],
)
def test_bad_actions_raise_value_error(action: object) -> None:
    env = gym.make("HexRun-v2", **FLAT).unwrapped
    env.reset(seed=0)
    # Wrong values and shapes: ValueError; not numbers at all (a str): TypeError.
    with pytest.raises(TypeError if isinstance(action, str) else ValueError):
        env.step(action)


def test_out_of_range_actions_are_clipped() -> None:
    big = np.array([5, -5, 2, 2, 2, -3, -3, -3], np.float32)
    a = gym.make("HexRun-v2", **FLAT).unwrapped
    b = gym.make("HexRun-v2", **FLAT).unwrapped
    a.reset(seed=1)
    b.reset(seed=1)
    ra = a.step(big)
    rb = b.step(np.clip(big, -1, 1))
    assert data_equivalence(ra, rb, exact=True)
    ff = a.feedforward
    assert ff[0] == 0.75 and math.isclose(ff[1], 0.025 * math.pi)
    # Lists and float64 arrays work too.
    a.step([0.0] * NUM_ACTIONS)
    a.step(np.zeros(NUM_ACTIONS))


def test_action_subset_and_ranges() -> None:
    env = gym.make(
        "HexRun-v2", **fixed_step("HexRun-v2", actions=["frequency", "phi0"], action_half_ranges={"frequency": 0.1})
    )
    assert env.action_space.shape == (2,)
    env.reset(seed=0)
    env.step(np.array([1.0, 0.0], np.float32))
    ff = env.unwrapped.feedforward
    assert math.isclose(ff[0], 0.6) and ff[2] == 0.25
    assert env.unwrapped.action_names == ["frequency", "phi0"]
    with pytest.raises(ValueError, match="unknown action"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", actions=["speed"]))
    with pytest.raises(ValueError, match="frequency"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", action_half_ranges={"frequency": 0.6}))


def test_bad_parameters_raise_documented_errors() -> None:
    with pytest.raises(ValueError, match=r"legs\.front\.k_l = -1 is out of range: allowed \(0, 1000\]"):
        ModelParams(k_l=-1.0)
    with pytest.raises(ValueError, match=r"legs\.hind\.d_l"):
        ModelParams(d_l=(0.0, 0.0, -0.5))
    with pytest.raises(ValueError, match="frequency"):
        ModelParams(frequency=float("nan"))
    with pytest.raises(TypeError, match="unknown model parameter"):
        ModelParams(stiffness=1.0)
    with pytest.raises(ValueError, match="control_dt"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", control_dt=-0.1))
    with pytest.raises(ValueError, match="reset_noise_scale"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", reset_noise_scale=2.0))
    with pytest.raises(ValueError, match="decision"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", decision="sometimes"))
    with pytest.raises(ValueError, match="max_step_height"):
        gym.make("HexRunTerrain-v2", **fixed_step("HexRunTerrain-v2", max_step_height=-1.0))
    with pytest.raises(TypeError):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", no_such_argument=1))
    env = gym.make("HexRun-v2", **FLAT).unwrapped
    with pytest.raises(ValueError, match="already fallen"):
        env.reset(options={"initial_state": {"z": 0.1, "theta": 0, "xd": 0, "zd": 0, "thd": 0, "phase": 0}})
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(options={"initial_state": {"z": 1.0}})


def test_model_params_defaults_and_round_trip() -> None:
    p = ModelParams()
    assert p.j == 0.6944 and p.frequency == 0.5 and p.phi0 == 0.0
    assert np.allclose(p.l0, (1.1547, 1.0154, 1.0154), atol=5e-5)
    assert p.k_l == (2.9358,) * 3
    assert np.allclose(p.theta0, np.radians([60, 80, 100]))
    q = ModelParams.paper()
    assert math.isclose(q.phi0, 0.175 * math.pi)
    assert pickle.loads(pickle.dumps(q)) == q
    assert q.replace(d_l=0.1).d_l == (0.1, 0.1, 0.1)
    assert "ModelParams(" in repr(q)


def test_initial_state_option_is_exact() -> None:
    env = gym.make("HexRun-v2", **FLAT)
    s = {"x": 0.5, "z": 1.1, "theta": -0.05, "xd": 1.0, "zd": 0.1, "thd": 0.0, "phase": 2.0}
    obs, info = env.reset(seed=0, options={"initial_state": s})
    st = env.unwrapped.sim_state
    assert st.body == (0.5, 1.1, -0.05, 1.0, 0.1, 0.0) and st.phase == 2.0
    assert obs[HEIGHT] == 1.1 and info["x_position"] == 0.5


def test_info_has_every_term(env_id: str) -> None:
    env = gym.make(env_id, **fixed_step(env_id, info_events=True))
    _, info0 = env.reset(seed=0)
    env.action_space.seed(0)  # unseeded, one random action in ~12 ends the terrain episode before an apex
    _, r, _, _, info = env.step(env.action_space.sample())
    assert set(info0) == set(info)
    for k in [
        "reward_forward",
        "reward_ctrl",
        "reward_healthy",
        "x_position",
        "x_velocity",
        "contacts",
        "events",
        "slip",
        "cost_of_transport",
        "actuator_power",
        "time",
    ]:
        assert k in info
    terms = info["reward_forward"] + info["reward_ctrl"] + info["reward_healthy"] + info.get("reward_tracking", 0.0)
    assert math.isclose(r, terms, rel_tol=1e-12, abs_tol=1e-12)
    assert info["contacts"].shape == (6,) and info["contacts"].dtype == bool
    # Events over a stride: touchdowns and lift-offs of all six legs and apexes.
    kinds = set()
    for _ in range(40):
        _, _, _, _, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        kinds |= {k for _, k, _ in info["events"]}
        assert info["events"] == env.unwrapped.events() and info["num_events"] == len(info["events"])
    assert {"touchdown", "liftoff", "apex"} <= kinds


@pytest.mark.parametrize("env_id", ["HexRun-v2", "HexRunSpeed-v4"])
def test_info_keys_in_order_with_their_types(env_id: str) -> None:
    # The binding builds info from a template of the task's keys: the keys, their order and the
    # type of every value are pinned here.
    speed = env_id == "HexRunSpeed-v4"
    floats = ["reward_forward", *(["reward_tracking"] if speed else []), "reward_ctrl", "reward_healthy"]
    floats += ["x_position", "x_velocity", "actuator_power", "cost_of_transport", "duration", "time"]
    floats += ["target_speed"] if speed else []
    keys = [*floats, "slip", "num_events", "episode_step", "contacts"]
    env = gym.make(env_id, **fixed_step(env_id, info_events=False))
    _, info = env.reset(seed=0)
    for k in range(3):
        assert list(info) == keys
        assert all(type(info[f]) is float for f in floats)
        assert type(info["slip"]) is bool and type(info["num_events"]) is int
        assert type(info["contacts"]) is np.ndarray and info["contacts"].dtype == bool
        assert type(info["episode_step"]) is int and info["episode_step"] == k
        env.unwrapped._core.info_events = k == 1
        *_, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        if k == 1:
            assert list(info) == [*keys, "events"] and type(info["events"]) is tuple
            info.pop("events")
    env.unwrapped._core.info_events = True
    env.reset(options={"initial_state": {"z": 0.8, "theta": 0.5, "xd": 0, "zd": -1, "thd": 3, "phase": 0}})
    te = False
    while not te:
        *_, te, _, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
    assert list(info) == [*keys, "events", "termination_reason"] and info["termination_reason"] in _FALLS


def test_a_subclass_step_is_the_one_called() -> None:
    # Without a Python step of its own an env steps straight into Rust; a subclass's step stays.
    class Counting(hexrun_gym.envs.HexRunEnv):
        calls = 0

        def step(self, action: object) -> tuple[object, ...]:  # type: ignore[override]
            type(self).calls += 1
            return super().step(action)  # type: ignore[arg-type]

    env = gym.make("HexRun-v2", **FLAT)
    counting = Counting()
    for e in (env, counting):
        e.reset(seed=3)
    a = np.full(NUM_ACTIONS, 0.3, np.float32)
    assert data_equivalence(env.step(a), counting.step(a), exact=True)
    assert Counting.calls == 1


def test_info_values_have_fixed_shapes_by_default(env_id: str) -> None:
    # Without info_events every info value is a number or a fixed-shape array, step after step
    # (what torchrl's spec readers need); termination_reason (a str) only where an episode ends.
    env = gym.make(env_id, **fixed_step(env_id))
    _, info0 = env.reset(seed=0)
    shapes = {k: np.shape(v) for k, v in info0.items()}
    assert "events" not in info0
    for _ in range(30):
        *_, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        assert {k: np.shape(v) for k, v in info.items() if k != "termination_reason"} == shapes
        assert all(np.asarray(v).dtype.kind in "biuf" for k, v in info.items() if k != "termination_reason")
    assert info["num_events"] == len(env.unwrapped.events())
    with pytest.raises(TypeError, match="info_events"):
        gym.make(env_id, **fixed_step(env_id, info_events=1))


#: The values of info["termination_reason"] on a fall.
_FALLS = {"height_out_of_bounds", "pitch_out_of_bounds", "hip_below_ground"}


def test_fall_terminates_with_reason() -> None:
    env = gym.make("HexRun-v2", **FLAT)
    env.reset(seed=0, options={"initial_state": {"z": 0.8, "theta": 0.5, "xd": 0, "zd": -1, "thd": 3, "phase": 0}})
    for _ in range(200):
        _, _r, te, _tr, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        if te:
            break
    assert te and info["termination_reason"] in _FALLS
    assert info["reward_healthy"] == 0.0
    with pytest.raises(ValueError, match="terminated"):
        env.unwrapped.step(np.zeros(NUM_ACTIONS, np.float32))


def test_half_stride_decisions() -> None:
    env = gym.make("HexRun-v2", **fixed_step("HexRun-v2", decision="half_stride", reset_noise_scale=0.0))
    assert env.unwrapped.dt == 1.0 and env.metadata["render_fps"] == 1
    env.reset(seed=0)
    for _ in range(6):
        obs, _, te, _, _ = env.step(np.zeros(NUM_ACTIONS, np.float32))
        assert not te
        assert env.unwrapped.events()[-1][1] == "apex"
        assert abs(obs[OBS_INDEX["z_velocity"]]) < 1e-6  # ż = 0 at the apex
    # The paper gait's apex repeats (period-1 orbit seen through the tripod swap).
    assert abs(obs[X_VELOCITY] - 0.931054) < 1e-4 and abs(obs[HEIGHT] - 1.051092) < 1e-4


def test_get_set_state_and_pickle_continue_bit_for_bit(env_id: str) -> None:
    env = gym.make(env_id, **fixed_step(env_id)).unwrapped
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(50):
        if env.step(rng.uniform(-0.3, 0.3, NUM_ACTIONS).astype(np.float32))[2]:
            env.reset()
    saved = env.get_state()
    clone = pickle.loads(pickle.dumps(env))
    deep = copy.deepcopy(env)
    acts = rng.uniform(-0.3, 0.3, (100, NUM_ACTIONS)).astype(np.float32)
    ref = [env.step(a) for a in acts]
    env.set_state(saved)
    for other in (env, clone, deep):
        for a, want in zip(acts, ref):
            got = other.step(a)
            assert data_equivalence(got, want, exact=True)
            if got[2]:
                break


def test_fuzz_random_params_and_actions_never_crash() -> None:
    rng = np.random.default_rng(2024)
    steps = 0
    for trial in range(12):
        env_id = LATEST_IDS[trial % 3]
        params = ModelParams.paper().replace(
            frequency=float(rng.uniform(0.3, 1.2)),
            phi0=float(rng.uniform(0.0, 0.3 * math.pi)),
            d_l=float(rng.uniform(0.0, 0.3)),
            d_h=float(rng.uniform(0.0, 0.1)),
            k_l=float(rng.uniform(1.5, 6.0)),
            k_h=float(rng.uniform(0.3, 1.5)),
            slip=bool(rng.integers(2)),
        )
        kwargs = {"params": params, "reset_noise_scale": float(rng.uniform(0, 0.1))}
        if trial % 4 == 3:
            kwargs["decision"] = "half_stride"
        env = gym.make(env_id, **fixed_step(env_id, max_episode_steps=300, **kwargs))
        obs, _ = env.reset(seed=trial)
        space = env.observation_space
        for _ in range(400):
            a = rng.uniform(-3, 3, env.action_space.shape).astype(np.float32)
            obs, r, te, tr, _info = env.step(a)
            steps += 1
            assert np.all(np.isfinite(obs)) and space.contains(obs)
            assert math.isfinite(r)
            if te or tr:
                obs, _ = env.reset()
                assert space.contains(obs)
    assert steps >= 4000


def test_rendering_shape(env_id: str) -> None:
    env = gym.make(env_id, **fixed_step(env_id, render_mode="rgb_array", width=320, height=240))
    env.reset(seed=0)
    env.step(np.zeros(NUM_ACTIONS, np.float32))
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.min() < 100 and frame.max() == 255
    env.close()
    with pytest.warns(NoWindowWarning, match="DISPLAY"):  # no display in the tests (conftest)
        gym.make(env_id, **fixed_step(env_id, render_mode="human"))
    assert gym.make(env_id, **fixed_step(env_id)).metadata["render_fps"] == 20
