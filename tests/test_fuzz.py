"""Property-based fuzzing (hypothesis) of everything a user can pass in: env keyword arguments,
actions, saved states and CLI arguments. The properties: the only exceptions are ValueError,
TypeError and MemoryError (never RuntimeError, a Rust panic or an abort), every call returns
within the examples' deadline, and every observation is finite. Derandomized and bounded
(``max_examples`` per strategy, a deadline per example) so that CI time stays fixed: about a
minute on two cores."""

from __future__ import annotations

import math
import struct
from datetime import timedelta
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from ids import TERRAIN, fixed_step

import hexrun_gym
from hexrun_gym import _hexrun
from hexrun_gym.cli import main
from hexrun_gym.envs.base import NUM_ACTIONS
from hexrun_gym.envs.base import settings as env_settings

ALLOWED = (ValueError, TypeError, MemoryError)
#: Examples per strategy (the report's fuzz counts) and the per-example deadline.
EXAMPLES = {"kwargs": 1000, "actions": 2000, "states": 2000, "cli": 300}
DEADLINE = timedelta(seconds=20)


def _settings(n: int) -> Any:
    return settings(
        max_examples=n,
        deadline=DEADLINE,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )


numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
    st.floats(min_value=1e-6, max_value=20.0),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, -1, 0.5, 1e-300, 5e-324, 1e300, math.nan]),
)
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=5),
    st.binary(max_size=5),
    st.complex_numbers(),
    st.lists(numbers, max_size=3),
)


def value_for(entry: dict[str, Any]) -> st.SearchStrategy[Any]:
    """Plausible and implausible values of one setting."""
    t = entry["type"]
    if t == "float":
        return st.one_of(numbers, junk)
    if t.startswith("tuple"):
        return st.one_of(st.tuples(numbers, numbers), st.lists(numbers, max_size=3), junk)
    if t.startswith("Sequence[float]"):
        return st.one_of(st.lists(numbers, max_size=70), junk)
    if t == "str":
        return st.one_of(st.sampled_from(["fixed", "half_stride", "often", ""]), junk)
    if t.startswith("Sequence[str]"):
        names = st.sampled_from([*_hexrun.FEEDFORWARD_NAMES, "speed"])
        return st.one_of(st.lists(names, max_size=9), junk)
    if t.startswith("Mapping"):
        return st.one_of(st.dictionaries(st.sampled_from([*_hexrun.FEEDFORWARD_NAMES, "x"]), numbers, max_size=3), junk)
    # params: overrides of a few model parameters
    keys = st.sampled_from(["frequency", "phi0", "d_l", "k_l", "slip", "mu_static", "j", "nonsense"])
    return st.one_of(st.dictionaries(keys, st.one_of(numbers, st.booleans()), max_size=3), junk)


ENV_IDS = {"flat": "HexRun-v2", "terrain": "HexRunTerrain-v2", "speed": "HexRunSpeed-v4"}


@st.composite
def env_kwargs(draw: st.DrawFn) -> tuple[str, dict[str, Any]]:
    task = draw(st.sampled_from(sorted(ENV_IDS)))
    table = env_settings(task)
    chosen = draw(st.lists(st.sampled_from(table), max_size=3, unique_by=lambda e: e["name"]))
    return task, {e["name"]: draw(value_for(e)) for e in chosen}


def _finite_obs(obs: np.ndarray) -> None:
    assert np.all(np.isfinite(obs)), obs


@_settings(EXAMPLES["kwargs"])
@given(env_kwargs(), st.integers(min_value=0, max_value=2**64 - 1))
def test_fuzz_env_kwargs(case: tuple[str, dict[str, Any]], seed: int) -> None:
    task, kwargs = case
    try:
        env = gym.make(ENV_IDS[task], **fixed_step(ENV_IDS[task], **kwargs))
    except ALLOWED as e:
        event(f"rejected: {type(e).__name__}")
        return
    event("built and stepped")
    obs, _ = env.reset(seed=seed)
    _finite_obs(obs)
    rng = np.random.default_rng(seed % 1000)
    for _ in range(5):
        obs, r, te, tr, _ = env.step(rng.uniform(-1.5, 1.5, env.action_space.shape).astype(np.float32))
        _finite_obs(obs)
        assert math.isfinite(float(r))
        if te or tr:
            break


actions = st.one_of(
    st.lists(numbers, min_size=0, max_size=10),
    st.lists(st.floats(min_value=-1e6, max_value=1e6), min_size=NUM_ACTIONS, max_size=NUM_ACTIONS).map(
        lambda v: np.array(v, np.float32)
    ),
    st.lists(st.floats(allow_nan=True), min_size=NUM_ACTIONS, max_size=NUM_ACTIONS).map(
        lambda v: np.array(v, np.float64)
    ),
    st.sampled_from(
        [
            np.zeros((1, NUM_ACTIONS)),
            np.zeros(NUM_ACTIONS, np.int64),
            np.ones(NUM_ACTIONS, np.complex64),
            np.zeros(NUM_ACTIONS, bool),
            np.zeros(NUM_ACTIONS, "U1"),
        ]
    ),
    junk,
)


@pytest.fixture(scope="module")
def fuzz_env() -> Any:
    return gym.make("HexRunTerrain-v2", **TERRAIN).unwrapped


@_settings(EXAMPLES["actions"])
@given(st.lists(actions, min_size=1, max_size=4))
def test_fuzz_actions(fuzz_env: Any, acts: list[Any]) -> None:
    fuzz_env.reset(seed=0)
    for a in acts:
        try:
            obs, r, te, _, _ = fuzz_env.step(a)
        except ALLOWED as e:
            event(f"rejected: {type(e).__name__}")
            continue
        event("stepped")
        _finite_obs(obs)
        assert math.isfinite(float(r))
        if te:
            fuzz_env.reset()


@pytest.fixture(scope="module")
def saved_state() -> tuple[Any, bytes, bytes]:
    env = gym.make("HexRunTerrain-v2", **TERRAIN).unwrapped
    env.reset(seed=3)
    for _ in range(30):
        env.step(np.zeros(NUM_ACTIONS, np.float32))
    return env, env.get_state(), env.sim_state.to_bytes()


@st.composite
def mutations(draw: st.DrawFn, size: int) -> list[tuple[int, bytes]]:
    n = draw(st.integers(min_value=1, max_value=4))
    out = []
    for _ in range(n):
        k = draw(st.integers(min_value=0, max_value=max(0, size - 1)))
        kind = draw(st.sampled_from(["byte", "f64", "cut", "extend"]))
        if kind == "byte":
            out.append((k, bytes([draw(st.integers(0, 255))])))
        elif kind == "f64":
            out.append((k, struct.pack("<d", draw(st.floats(allow_nan=True, allow_infinity=True)))))
        elif kind == "cut":
            out.append((-k - 1, b""))
        else:
            out.append((size, draw(st.binary(max_size=16))))
    return out


def _apply(blob: bytes, muts: list[tuple[int, bytes]]) -> bytes:
    for k, b in muts:
        if k < 0:
            blob = blob[: -k - 1]
        elif k >= len(blob):
            blob = blob + b
        else:
            blob = blob[:k] + b + blob[k + len(b) :]
    return blob


@_settings(EXAMPLES["states"])
@given(st.data())
def test_fuzz_states(saved_state: tuple[Any, bytes, bytes], data: st.DataObject) -> None:
    env, good, sim_bytes = saved_state
    which = data.draw(st.sampled_from(["env", "sim"]))
    blob = good if which == "env" else sim_bytes
    bad = _apply(blob, data.draw(mutations(len(blob))))
    if which == "sim":
        try:
            s = hexrun_gym.SimState.from_bytes(bad)
        except ALLOWED:
            event("sim state rejected")
            return
        event("sim state accepted")
        sim = hexrun_gym.Simulator()
        sim.set_state(s)
        try:
            sim.run(1.0, dt=0.1)
        except ALLOWED:
            pass
        return
    env.set_state(good)
    try:
        env.set_state(bad)
    except ALLOWED:
        event("env state rejected")
        assert env.get_state() == good  # a rejected state changes nothing
        return
    event("env state accepted")
    try:
        obs, r, *_ = env.step(np.zeros(NUM_ACTIONS, np.float32))
    except ALLOWED:
        return
    _finite_obs(obs)
    assert math.isfinite(float(r))


tokens = st.sampled_from(
    [
        "--h",
        "--t-end",
        "--dt",
        "--out",
        "--frequency",
        "--leg-damping",
        "--json",
        "--start",
        "--steps",
        "--every",
        "--width",
        "--seed",
        "--env",
        "0",
        "-1",
        "1e-300",
        "nan",
        "inf",
        "0.01",
        "0.5",
        "2",
        "x",
        "HexRun-v2",
        "NoSuch-v0",
        "1.05,0,0.9,0,0,2.5",
        "{tmp}/out.csv",
        "{tmp}/out.png",
        "{tmp}/no/such.csv",
    ]
)


@_settings(EXAMPLES["cli"])
@given(st.sampled_from(["fixed-point", "simulate", "render"]), st.lists(tokens, max_size=6))
def test_fuzz_cli(tmp_path: Path, command: str, args: list[str]) -> None:
    argv = [command, *[a.replace("{tmp}", str(tmp_path)) for a in args]]
    if command == "simulate" and "--t-end" in argv:
        # Keep the runs short: a valid --t-end of this list is at most 2.
        pass
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code  # argparse: bad arguments (2), --help (0)
    event(f"exit {code}")
    assert code in (0, 2, None)
