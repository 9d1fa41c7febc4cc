"""Settings, states and calls that must not leave an env jammed or changed: terrain settings
that would start fallen are refused at build, a rejected reset changes nothing (not even the
random generator), a batch shared between threads waits instead of failing, reward weights
cannot overflow the reward, the derived leg length stays in range, and a saved state must be
one the model can be in."""

from __future__ import annotations

import math
import struct
import threading
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from ids import fixed_step

import hexrun_gym
from hexrun_gym.envs.base import NUM_ACTIONS

#: Terrain settings within every range whose first step edge can rise under the start.
ROUGH_START = {"flat_start": 0.0, "max_step_height": 1.0, "max_level": 1.0}


def _unwrapped(env_id: str = "HexRun-v2", **kw: Any) -> Any:
    return gym.make(env_id, **fixed_step(env_id, **kw)).unwrapped


# ---- terrain settings that can start fallen ------------------------------------------------------


def test_terrain_settings_that_can_start_fallen_are_refused_at_build() -> None:
    with pytest.raises(ValueError, match=r"flat_start = 0.*max_step_height = 1.*allowed: flat_start >"):
        gym.make("HexRunTerrain-v2", **ROUGH_START)
    for mode in AutoresetMode:
        with pytest.raises(ValueError, match="flat_start"):
            gym.make_vec("HexRunTerrain-v2", num_envs=2, autoreset_mode=mode, **ROUGH_START)
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    with pytest.raises(ValueError, match="flat_start"):
        HexRunSB3VecEnv("HexRunTerrain-v2", num_envs=2, **ROUGH_START)


@pytest.mark.parametrize(
    "kw",
    [
        {"flat_start": 0.0},  # the default step height: the start never falls
        {"flat_start": 0.9, "max_step_height": 1.0, "max_level": 1.0},  # edges beyond the hips
        {"flat_start": 0.0, "max_step_height": 0.5, "max_level": 0.5},
    ],
)
def test_accepted_rough_starts_always_reset(kw: dict[str, float]) -> None:
    env = gym.make("HexRunTerrain-v2", **kw)
    for s in range(300):
        env.reset(seed=s)
    v = gym.make_vec("HexRunTerrain-v2", num_envs=4, autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    v.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(60):  # many autoresets (episodes of a few half strides)
        v.step(rng.uniform(-1, 1, (4, NUM_ACTIONS)).astype(np.float32))


# ---- a rejected reset changes nothing -----------------------------------------------------------


def _rng_state(env: Any) -> Any:
    return env.np_random.bit_generator.state


def test_a_rejected_reset_keeps_the_generator_and_the_state() -> None:
    a, twin = _unwrapped(), _unwrapped()
    a.reset(seed=5)
    twin.reset(seed=5)
    with pytest.raises(TypeError):
        a.reset(seed=123, options={"initial_state": "junk"})
    with pytest.raises(ValueError):
        a.reset(seed=123, options={"initial_state": {"z": 0.1, "theta": 0, "xd": 0, "zd": 0, "thd": 0, "phase": 0}})
    assert _rng_state(a) == _rng_state(twin)
    assert a.np_random_seed == twin.np_random_seed
    assert a.get_state() == twin.get_state()
    # The next unseeded reset continues as the twin's does.
    assert np.array_equal(a.reset()[0], twin.reset()[0])


def test_a_rejected_first_reset_does_not_mark_the_env_seeded() -> None:
    """Unseeded resets of fresh envs draw their seeds from entropy, also after a rejected call
    (which used to mark the env seeded: every fresh env then started alike)."""
    starts = []
    for _ in range(2):
        env = _unwrapped()
        with pytest.raises(TypeError):
            env.reset(options={"initial_state": 3})
        starts.append(env.reset()[0])
    assert not np.array_equal(starts[0], starts[1])


def test_a_rejected_vector_reset_changes_nothing() -> None:
    kw = fixed_step("HexRun-v2", num_envs=3)
    a, twin = gym.make_vec("HexRun-v2", **kw), gym.make_vec("HexRun-v2", **kw)
    a.reset(seed=5)
    twin.reset(seed=5)
    with pytest.raises(ValueError, match="reset_mask"):
        a.reset(seed=123, options={"reset_mask": [True]})
    assert _rng_state(a) == _rng_state(twin)
    assert [a.unwrapped.get_state(i) for i in range(3)] == [twin.unwrapped.get_state(i) for i in range(3)]
    starts = []
    for _ in range(2):
        v = gym.make_vec("HexRun-v2", **kw)
        with pytest.raises(ValueError):
            v.reset(options={"reset_mask": np.ones(5, bool)})
        starts.append(v.reset()[0])
    assert not np.array_equal(starts[0], starts[1])


# ---- threads -------------------------------------------------------------------------------------


def _in_threads(*jobs: Any) -> list[BaseException]:
    errors: list[BaseException] = []

    def run(job: Any) -> None:
        try:
            job()
        except BaseException as e:  # collected for the assertion
            errors.append(e)

    threads = [threading.Thread(target=run, args=(j,)) for j in jobs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors


def test_a_batch_shared_between_threads_waits_instead_of_failing() -> None:
    v = gym.make_vec("HexRunTerrain-v2", num_envs=64)
    v.reset(seed=0)
    zero = np.zeros((64, NUM_ACTIONS), np.float32)

    def steps() -> None:
        for _ in range(15):
            v.step(zero)

    def reads() -> None:
        for _ in range(3000):
            v.unwrapped.get_state(0)
            v.unwrapped.events(1)

    assert _in_threads(steps, reads, steps) == []


def test_a_single_env_stepped_from_two_threads_does_not_fail() -> None:
    env = _unwrapped()  # the open-loop gait on flat ground: no episode ends
    env.reset(seed=0)
    zero = np.zeros(NUM_ACTIONS, np.float32)

    def steps() -> None:
        for _ in range(300):
            env.step(zero)
            env.get_state()

    assert _in_threads(steps, steps) == []


def test_the_sb3_adapter_shared_between_threads_waits_instead_of_failing() -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    v = HexRunSB3VecEnv("HexRunTerrain-v2", num_envs=64, seed=0)
    v.reset()
    zero = np.zeros((64, NUM_ACTIONS), np.float32)

    def steps() -> None:
        for _ in range(15):
            v.step(zero)

    def reads() -> None:
        for _ in range(3000):
            v.env_method("get_state", indices=[0])

    assert _in_threads(steps, reads) == []


# ---- reward weights ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"forward_reward_weight": 1.5e308, "healthy_reward": 1e308}, "forward_reward_weight"),
        ({"healthy_reward": 1e308}, "healthy_reward"),
        ({"ctrl_cost_weight": -1e300}, "ctrl_cost_weight"),
    ],
)
def test_reward_weights_that_can_overflow_are_refused(kw: dict[str, float], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        gym.make("HexRun-v2", **kw)


def test_the_tracking_weight_is_bounded_too_and_large_weights_still_add_up() -> None:
    with pytest.raises(ValueError, match="tracking_reward_weight"):
        gym.make("HexRunSpeed-v4", tracking_reward_weight=1e308)
    env = gym.make("HexRun-v2", forward_reward_weight=1e6, healthy_reward=1e6, ctrl_cost_weight=-1e6)
    env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(NUM_ACTIONS, np.float32))
    assert math.isfinite(r) and abs(r) > 1e5


# ---- the derived leg length ----------------------------------------------------------------------


@pytest.mark.parametrize("theta0", [1e-300, 0.2, math.pi - 0.2, math.pi - 1e-15])
def test_theta0_keeps_the_derived_leg_length_in_range(theta0: float) -> None:
    with pytest.raises(ValueError, match="theta0"):
        gym.make("HexRun-v2", params={"theta0": theta0})
    with pytest.raises(ValueError, match="theta0"):
        hexrun_gym.ModelParams(theta0=theta0)


def test_theta0_near_its_bounds_is_accepted() -> None:
    for theta0 in (math.asin(0.2) + 1e-9, math.pi - math.asin(0.2) - 1e-9):
        hexrun_gym.ModelParams(theta0=theta0)


# ---- impossible states ---------------------------------------------------------------------------

#: Offsets in an env state's bytes: a 16-byte header (magic, version, fingerprint), time, the
#: engine's state vector (hexrun-core's ``idx``), then one contact code per leg.
_Y = 24
_Z, _FOOT_X = 1, 7
_CONTACTS = _Y + 46 * 8


def _patched(blob: bytes, offset: int, value: bytes) -> bytes:
    return blob[:offset] + value + blob[offset + len(value) :]


@pytest.fixture
def stepped() -> Any:
    env = _unwrapped("HexRunTerrain-v2")
    env.reset(seed=4)
    for _ in range(20):
        env.step(np.zeros(NUM_ACTIONS, np.float32))
    while 1 not in env.sim_state.contacts:  # to a step with a foot on the ground
        env.step(np.zeros(NUM_ACTIONS, np.float32))
    return env


def _stance_leg(blob: bytes) -> int:
    return next(i for i in range(6) if blob[_CONTACTS + i] == 1)


@pytest.mark.parametrize("dx", [10.0, 1e6])
def test_a_stance_foot_far_from_its_hip_is_rejected(stepped: Any, dx: float) -> None:
    good = stepped.get_state()
    i = _stance_leg(good)
    (fx,) = struct.unpack_from("<d", good, _Y + 8 * (_FOOT_X + i))
    bad = _patched(good, _Y + 8 * (_FOOT_X + i), struct.pack("<d", fx + dx))
    with pytest.raises(ValueError, match="stance foot"):
        stepped.set_state(bad)
    assert stepped.get_state() == good


def test_a_slipping_foot_in_a_model_without_slip_is_rejected(stepped: Any) -> None:
    good = stepped.get_state()
    bad = _patched(good, _CONTACTS + _stance_leg(good), bytes([2]))
    with pytest.raises(ValueError, match="slip"):
        stepped.set_state(bad)
    assert stepped.get_state() == good


@pytest.mark.parametrize("z", [1e300, 0.05, -3.0])
def test_a_state_that_has_fallen_unmarked_is_rejected(stepped: Any, z: float) -> None:
    good = stepped.get_state()
    bad = _patched(good, _Y + 8 * _Z, struct.pack("<d", z))
    with pytest.raises(ValueError, match="height_out_of_bounds"):
        stepped.set_state(bad)
    assert stepped.get_state() == good
    stepped.step(np.zeros(NUM_ACTIONS, np.float32))  # still steppable
