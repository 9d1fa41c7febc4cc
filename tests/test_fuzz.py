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
from hypothesis import HealthCheck, assume, event, given, settings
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
        return st.one_of(
            st.sampled_from(["fixed", "half_stride", "touchdown", "control_dt", "split", "often", ""]), junk
        )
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


# ---- rough-terrain settings near their bounds, and state geometry --------------------------------


@st.composite
def rough_terrain(draw: st.DrawFn) -> dict[str, Any]:
    """Terrain settings at and near the ends of their ranges (the first edge at the start, the
    largest steps), with tight and loose fall bounds and reset noise."""
    gap = sorted(draw(st.tuples(st.floats(0.1, 3.0), st.floats(0.1, 3.0))))
    return {
        "flat_start": draw(st.one_of(st.sampled_from([0.0, 0.5, 0.84, 100.0]), st.floats(0.0, 2.0))),
        "max_step_height": draw(st.one_of(st.sampled_from([0.0, 0.25, 1.0]), st.floats(0.0, 1.0))),
        "max_level": draw(st.one_of(st.sampled_from([0.0, 1.0, 10.0]), st.floats(0.0, 10.0))),
        "step_gap": (gap[0], gap[1]),
        "reset_noise_scale": draw(st.sampled_from([0.0, 0.01, 0.1, 0.3])),
        "healthy_z_range": draw(st.sampled_from([(0.2, 10.0), (0.5, 1.6), (0.05, 2.5)])),
    }


@_settings(150)
@given(rough_terrain(), st.integers(min_value=0, max_value=2**32))
def test_fuzz_rough_terrain_settings_never_start_fallen(kw: dict[str, Any], seed: int) -> None:
    """Settings are refused at build, or every reset and autoreset succeeds."""
    try:
        env = gym.make("HexRunTerrain-v2", **kw)
    except ValueError as e:
        event(f"refused: {str(e).split()[0]}")
        return
    event("built")
    for s in range(seed, seed + 20):
        env.reset(seed=s)
    v = gym.make_vec("HexRunTerrain-v2", num_envs=2, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, **kw)
    v.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(10):
        v.step(rng.uniform(-1, 1, (2, NUM_ACTIONS)).astype(np.float32))


#: Offsets in an env state's bytes: a 16-byte header, time, the engine's state vector (46
#: numbers: x, z, θ_b, …, foot x at 7..12), the six contact codes, the six stance foot heights.
_Y, _CONTACT = 24, 24 + 46 * 8
_GEOMETRY = {
    "z": [_Y + 8],
    "theta": [_Y + 16],
    "foot_x": [_Y + 8 * (7 + i) for i in range(6)],
    "foot_z": [_CONTACT + 6 + 8 * i for i in range(6)],
}


@_settings(600)
@given(st.data())
def test_fuzz_state_geometry(saved_state: tuple[Any, bytes, bytes], data: st.DataObject) -> None:
    """A saved state whose body, feet or contact modes are changed is rejected (and changes
    nothing) or is one the env can step: never accepted and then "terminated" without a fall."""
    env, good, _ = saved_state
    bad = good
    for _ in range(data.draw(st.integers(1, 3))):
        what = data.draw(st.sampled_from([*_GEOMETRY, "contact"]))
        if what == "contact":
            k = _CONTACT + data.draw(st.integers(0, 5))
            bad = bad[:k] + bytes([data.draw(st.integers(0, 3))]) + bad[k + 1 :]
        else:
            k = data.draw(st.sampled_from(_GEOMETRY[what]))
            (v,) = struct.unpack_from("<d", bad, k)
            v = data.draw(st.one_of(numbers.map(float), st.floats(-2.0, 2.0).map(lambda d, v=v: v + d)))
            bad = bad[:k] + struct.pack("<d", v) + bad[k + 8 :]
    env.set_state(good)
    try:
        env.set_state(bad)
    except ALLOWED:
        event("rejected")
        assert env.get_state() == good
        return
    event("accepted")
    obs, r, *_ = env.step(np.zeros(NUM_ACTIONS, np.float32))
    _finite_obs(obs)
    assert math.isfinite(float(r))


# ---- the vector env takes the actions the single env takes, CLI numbers -------------------------

EXAMPLES.update({"vector_actions": 600, "cli_numbers": 600})


@pytest.fixture(scope="module")
def fuzz_pair() -> tuple[Any, Any]:
    env = gym.make("HexRun-v2").unwrapped
    venv = gym.make_vec("HexRun-v2", num_envs=2, vectorization_mode="vector_entry_point").unwrapped
    return env, venv


@_settings(EXAMPLES["vector_actions"])
@given(actions)
def test_fuzz_vector_actions_match_the_single_env(fuzz_pair: tuple[Any, Any], row: Any) -> None:
    env, venv = fuzz_pair
    env.reset(seed=0)
    venv.reset(seed=0)
    try:
        env.step(row)
        single = None
    except ALLOWED as e:
        single = type(e)
    batch = np.stack([row, row]) if isinstance(row, np.ndarray) else [row, row]
    before = venv.get_state(0)
    try:
        venv.step(batch)
        vector = None
    except ALLOWED as e:
        vector = type(e)
        assert venv.get_state(0) == before  # a rejected batch changes nothing
    try:
        one_row = np.asarray(row, dtype=object).shape == (NUM_ACTIONS,)
    except ValueError:
        one_row = False
    if one_row:
        # A row the single env takes, two of them the batch takes; one it refuses, the batch too.
        event(f"row: single {single and single.__name__}, vector {vector and vector.__name__}")
        assert (single is None) == (vector is None), (row, single, vector)


#: Numeric flags of the commands and what an accepted value must satisfy (parse only: no work).
_POS_INT = ("int", 1, None)
_NONNEG_INT = ("int", 0, None)
_SEED = ("int", 0, 2**64 - 1)
_POS_FLOAT = ("float", 0.0, None)
CLI_NUMBERS: dict[tuple[str, str], tuple[str, float, float | None]] = {
    ("baseline", "--episodes"): _POS_INT,
    ("baseline", "--seed"): _SEED,
    ("baseline", "--budget"): _POS_INT,
    ("baseline", "--seeds-per-candidate"): _POS_INT,
    ("baseline", "--validation-seeds"): _POS_INT,
    ("baseline", "--sigma0"): _POS_FLOAT,
    ("render", "--time"): _POS_FLOAT,
    ("render", "--fps"): _POS_FLOAT,
    ("render", "--frames"): _POS_INT,
    ("render", "--seed"): _SEED,
    ("evaluate", "--episodes"): _POS_INT,
    ("evaluate", "--seed-base"): _SEED,
    ("train", "--total-timesteps"): _POS_INT,
    ("train", "--num-envs"): ("int", 1, 65536),
    ("train", "--seed"): _NONNEG_INT,
    ("train", "--threads"): _POS_INT,
    ("train", "--eval-freq"): _NONNEG_INT,
    ("train", "--eval-episodes"): _POS_INT,
    ("train", "--checkpoint-freq"): _NONNEG_INT,
    ("tune", "--cpus-per-trial"): _POS_FLOAT,
    ("tune", "--num-cpus"): _POS_INT,
    ("tune", "--episodes"): _POS_INT,
    ("tune", "--seeds"): _SEED,
    ("tune", "--seed-base"): _SEED,
}
number_texts = st.one_of(
    st.sampled_from(["0", "-0", "-1", "1", "2", "0.5", "1e-300", "1e309", "nan", "inf", "-inf", "x", "", "0x10"]),
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


@_settings(EXAMPLES["cli_numbers"])
@given(st.sampled_from(sorted(CLI_NUMBERS)), number_texts)
def test_fuzz_cli_numbers(capsys: pytest.CaptureFixture[str], flag: tuple[str, str], text: str) -> None:
    from hexrun_gym.cli import COMMANDS, build_parser

    parser = build_parser()
    command, name = flag
    if command not in COMMANDS:
        return  # the training commands are not installed here
    extra = ["--pretrained", "terrain"] if command == "evaluate" and name == "--episodes" else []
    capsys.readouterr()
    try:
        args = parser.parse_args([command, *extra, f"{name}={text}"])
    except SystemExit as e:
        err = capsys.readouterr().err.strip()
        event("refused")
        assert e.code == 2 and len(err.splitlines()) == 1, err  # one line, no traceback
        return
    event("accepted")
    kind, lo, hi = CLI_NUMBERS[flag]
    v = getattr(args, name.lstrip("-").replace("-", "_"))
    v = v[0] if isinstance(v, list) else v
    if kind == "int":
        assert isinstance(v, int) and v >= lo and (hi is None or v <= hi), (text, v)
    else:
        assert isinstance(v, float) and math.isfinite(v) and v > lo, (text, v)


# ---- render sizes ---------------------------------------------------------------------------------


#: The largest render_fps the envs take.
MAX_RENDER_FPS = 1e4


@st.composite
def render_case(draw: st.DrawFn) -> dict[str, Any]:
    """Frame sizes (in and out of the renderer's range), frame rates (up to and beyond the largest) and
    step lengths whose
    frames per render range from one to billions."""
    side = st.one_of(st.sampled_from([1, 15, 16, 17, 64, 4096, 4097, 2**31]), st.integers(16, 96))
    return {
        "width": draw(side),
        "height": draw(side),
        "render_fps": draw(st.one_of(st.sampled_from([1.0, 25.0, 9999.0, 1e4, 1e6]), st.floats(0.5, 200.0))),
        "control_dt": draw(st.sampled_from([0.05, 0.5, 2.0, 10.0])),
    }


@_settings(100)
@given(case=render_case())
def test_fuzz_render_sizes_never_abort(case: dict[str, Any]) -> None:
    # rgb_array_list over one fixed step: a frame list that fits is drawn, with the size asked
    # for; one that would not fit is a MemoryError before anything is allocated (it aborted the
    # process); sizes out of range are refused when the env is built.
    kw = {"decision": "fixed", "render_mode": "rgb_array_list", **case}
    w, h = case["width"], case["height"]
    lo, hi = _hexrun.RENDER_SIZE_RANGE
    if not (lo <= w <= hi and lo <= h <= hi and case["render_fps"] <= MAX_RENDER_FPS):
        event("size or rate out of range")
        with pytest.raises(ValueError, match=r"width|height|render_fps"):
            gym.make("HexRun-v2", **kw)
        return
    frames = math.floor(case["control_dt"] * case["render_fps"] + 1e-9) + 1  # about: the step's frames
    size = frames * w * h * 3
    # Drawing a list that fits but is large takes seconds: fuzz the two ends, not the middle.
    assume(size <= 2e7 or size > 1.5 * _hexrun.MAX_FRAMES_BYTES)
    env = gym.make("HexRun-v2", **kw)
    env.reset(seed=0)
    env.step(np.zeros(NUM_ACTIONS, np.float32))
    if size > 1.5 * _hexrun.MAX_FRAMES_BYTES:
        event("refused")
        with pytest.raises(MemoryError, match="frames"):
            env.render()
    else:
        event("drawn")
        out = env.render()
        assert out and all(f.shape == (h, w, 3) and f.dtype == np.uint8 for f in out)
        assert len(out) * w * h * 3 <= _hexrun.MAX_FRAMES_BYTES
    env.step(np.zeros(NUM_ACTIONS, np.float32))  # the env goes on
    env.close()
