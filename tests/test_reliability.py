"""Nothing hangs, nothing aborts, nothing half-changes: one regression test per defect found by
trying to break the package (each failed, hung or aborted before the fix)."""

from __future__ import annotations

import math
import pickle
import signal
import struct
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from ids import FLAT, fixed_step

import hexrun_gym
from hexrun_gym import ModelParams, SimState, Simulator, _hexrun, find_fixed_point
from hexrun_gym.cli import main
from hexrun_gym.envs.base import NUM_ACTIONS

ROOT = Path(__file__).resolve().parents[1]


def _unwrapped(env_id: str = "HexRun-v2", **kw: object) -> hexrun_gym.envs.base.HexRunBaseEnv:
    return gym.make(env_id, **fixed_step(env_id, **kw)).unwrapped  # type: ignore[return-value]


# ---- 1. hangs ---------------------------------------------------------------------------------


@pytest.mark.parametrize("h", [1e-300, 5e-324, 1e-5, 0.0, -1.0, 0.2, math.nan, math.inf])
def test_h_out_of_range_is_a_value_error_everywhere(h: float) -> None:
    with pytest.raises(ValueError, match=r"h = .*allowed \[0.001, 0.1\]"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", h=h))
    with pytest.raises(ValueError, match="h = "):
        Simulator(h=h)
    with pytest.raises(ValueError, match="h = "):
        find_fixed_point(h=h)
    with pytest.raises(ValueError, match="h = "):
        _hexrun.PaperOrbit(h=h)


def test_half_stride_decision_ends_in_bounded_time() -> None:
    # The body stands still (no apex comes) at a frequency of 1e-7: the decision ends after
    # MAX_DECISION_PERIODS = 2 nominal periods (4 time units), not after 1/f = 1e7.
    env = _unwrapped(action_half_ranges={"frequency": 0.5 - 1e-7}, params={"d_l": 2.0}, decision="half_stride")
    env.reset(seed=0)
    a = np.zeros(NUM_ACTIONS, np.float32)
    a[0] = -1.0
    for _ in range(3):
        _, _, te, _, info = env.step(a)
        assert info["duration"] <= 4.0 + 1e-9
        if te:
            break


def _tamper_time(blob: bytes, offset: int, t: float) -> bytes:
    return blob[:offset] + struct.pack("<d", t) + blob[offset + 8 :]


@pytest.mark.parametrize("t", [2.8e14, 1e300, math.nan, math.inf, -1e300, -1.0])
def test_states_with_unusable_times_are_rejected(t: float) -> None:
    fp = find_fixed_point()
    raw = fp.state.to_bytes()
    with pytest.raises(ValueError, match="t = "):
        SimState.from_bytes(_tamper_time(raw, 8, t))  # after the 8-byte header
    env = _unwrapped()
    env.reset(seed=0)
    good = env.get_state()
    bad = _tamper_time(good, 16, t)  # header, fingerprint, then t
    with pytest.raises(ValueError, match="t = "):
        env.set_state(bad)
    assert env.get_state() == good
    state = env.__getstate__()
    state["core"] = bad
    clone = object.__new__(type(env))
    with pytest.raises(ValueError):
        clone.__setstate__(state)


def test_long_runs_stop_on_ctrl_c() -> None:
    sim = Simulator()
    sim.set_state(find_fixed_point())
    # Python's own Ctrl+C handler, whatever an earlier test (or a library it used) left installed.
    old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    old = signal.signal(signal.SIGALRM, lambda *_: signal.raise_signal(signal.SIGINT))
    signal.setitimer(signal.ITIMER_REAL, 0.3)
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.run(9e4, dt=0.1)  # 3.6 M RK4 steps: seconds of work
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        signal.signal(signal.SIGINT, old_int)
    # Stopped early: the run did not go on to its end (nor to a silent cut-off).
    assert sim.time < 2e4


def test_single_engine_calls_are_bounded() -> None:
    sim = Simulator()
    with pytest.raises(ValueError, match="RK4 steps"):
        sim.step(1e9)
    with pytest.raises(ValueError, match="RK4 steps"):
        sim._sim.run_to_apex(1e9)


# ---- 2. aborts ----------------------------------------------------------------------------------


def test_sizes_are_checked_up_front() -> None:
    sim = Simulator()
    with pytest.raises(ValueError, match="samples"):
        sim.run(10.0, dt=1e-9)
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=10**7))
    with pytest.raises(ValueError, match="per step call"):
        gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=60_000, control_dt=10.0, h=0.001))
    orbit = _hexrun.PaperOrbit()
    big = [0.9] * 100_000
    with pytest.raises(ValueError, match="cells"):
        orbit.region_of_attraction(big, big)


# ---- 3. panics on invalid kwargs ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"h": 0}, "h"),
        ({"h": -1}, "h"),
        ({"h": 0.2}, "h"),
        ({"h": math.nan}, "h"),
        ({"healthy_z_range": (1, 0)}, "healthy_z_range"),
        ({"healthy_z_range": (0, 0)}, "healthy_z_range"),
        ({"healthy_z_range": (math.nan, 1)}, "healthy_z_range"),
        ({"max_pitch": 0}, "max_pitch"),
    ],
)
def test_engine_settings_are_value_errors_naming_them(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", **kwargs))


# ---- 6. atomic vector errors --------------------------------------------------------------------


def test_bounds_that_the_reset_noise_can_violate_are_rejected_at_build() -> None:
    kw = {"healthy_z_range": (0.95, 10), "reset_noise_scale": 0.2}
    with pytest.raises(ValueError, match="reset_noise_scale"):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", **kw))
    with pytest.raises(ValueError, match="reset_noise_scale"):
        gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=4, **kw))
    # Each alone is fine, and so is a combination that cannot start fallen.
    gym.make("HexRun-v2", **fixed_step("HexRun-v2", healthy_z_range=(0.95, 10))).reset(seed=0)
    env = gym.make("HexRun-v2", **fixed_step("HexRun-v2", reset_noise_scale=0.2))
    for s in range(50):
        env.reset(seed=s)


# ---- 7. half-changed set_state ------------------------------------------------------------------


def test_failed_set_state_changes_nothing() -> None:
    a = _unwrapped("HexRunTerrain-v2")
    b = _unwrapped("HexRunTerrain-v2")
    a.reset(seed=1)
    b.reset(seed=2)
    before = a.get_state()
    other = b.get_state()
    nominal = struct.pack("<dd", 0.5, 0.175 * math.pi)
    k = other.index(nominal)
    bad = other[:k] + struct.pack("<d", -1.0) + other[k + 8 :]  # a negative frequency
    with pytest.raises(ValueError):
        a.set_state(bad)
    assert a.get_state() == before


def test_vector_set_state_restores_the_step_count_and_drops_a_pending_reset() -> None:
    v = gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2, max_episode_steps=3))
    v.reset(seed=0)
    zero = np.zeros((2, NUM_ACTIONS), np.float32)
    v.step(zero)
    saved = v.unwrapped.get_state(0)  # type: ignore[attr-defined]
    v.step(zero)
    _, _, _, tr, _ = v.step(zero)
    assert tr.all()  # both members wait for their autoreset
    v.unwrapped.set_state(0, saved)  # type: ignore[attr-defined]
    _, r, _, _, info = v.step(zero)
    assert info["episode_step"][0] == 2 and r[0] != 0.0  # continued from the saved step 1
    assert info["episode_step"][1] == 0  # member 1 was reset as pending


# ---- 8. states validated ------------------------------------------------------------------------


def test_states_from_other_settings_are_rejected() -> None:
    src = _unwrapped()
    src.reset(seed=0)
    s = src.get_state()
    for kw in [{"params": {"d_l": 0.1}}, {"h": 0.0125}, {"actions": ["frequency"]}, {"control_dt": 0.1}]:
        with pytest.raises(ValueError, match="other settings"):
            _unwrapped(**kw).set_state(s)
    with pytest.raises(ValueError):
        _unwrapped("HexRunSpeed-v4").set_state(s)


def test_unknown_codes_in_states_are_rejected() -> None:
    raw = find_fixed_point().state.to_bytes()
    with pytest.raises(ValueError, match="failure code"):
        SimState.from_bytes(raw[:-1] + bytes([99]))
    with pytest.raises(ValueError, match=r"version|header"):
        SimState.from_bytes(b"HEXSIM\x01\x00" + raw[8:])


@pytest.mark.parametrize(
    "state",
    [
        {"z": 1.05, "theta": 0.0, "xd": 1e300, "zd": 0.0, "thd": 0.0, "phase": 0.0},
        {"x": 1e15, "z": 1.05, "theta": 0.0, "xd": 0.9, "zd": 0.0, "thd": 0.0, "phase": 0.0},
        {"z": 1.05, "theta": 0.0, "xd": 0.9, "zd": -1e10, "thd": 0.0, "phase": 0.0},
    ],
)
def test_initial_states_out_of_bounds_are_rejected(state: dict[str, float]) -> None:
    env = _unwrapped()
    with pytest.raises(ValueError):
        env.reset(seed=0, options={"initial_state": state})
    with pytest.raises(ValueError):
        Simulator().reset(**state)


def test_a_fixed_point_is_an_initial_state() -> None:
    fp = find_fixed_point()
    env = _unwrapped(reset_noise_scale=0.0)
    env.reset(seed=0, options={"initial_state": fp})
    _x, z, th, xd, _, thd = env.sim_state.body
    assert (z, th, xd, thd) == (fp.z, fp.theta, fp.xd, fp.thd)


# ---- 9. Simulator.run -----------------------------------------------------------------------------


def test_run_goes_to_the_requested_time_and_rejects_negative_ones() -> None:
    sim = Simulator()
    sim.set_state(find_fixed_point())
    rec = sim.run(2.2e4, dt=20.0)  # beyond the old silent cut-off at 1e4 / f = 2e4
    assert rec.stop == "t_end" and rec.time[-1] == pytest.approx(2.2e4)
    with pytest.raises(ValueError, match="samples"):
        sim.run(1e9, dt=1.0)
    with pytest.raises(ValueError):
        sim.step(-1.0)
    with pytest.raises(ValueError):
        sim.run(t=-5.0)


def test_simulator_reports_its_terrain_and_impulses() -> None:
    sim = Simulator(terrain=("steps", [2.0], [0.1]))
    sim.add_impulse(0.5, 1.0, 3.0, 0.1)
    assert sim.impulses == [(0.5, 1.0, 3.0, 0.1)]
    assert sim.terrain == ("steps", [2.0], [0.1])


# ---- 10. the CLI --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--t-end", "1", "--out", "/nonexistent-dir/x.csv"],
        ["simulate", "--t-end", "10", "--dt", "1e-7", "--out", "{tmp}/x.csv"],
        ["simulate", "--t-end", "-5", "--out", "{tmp}/x.csv"],
        ["fixed-point", "--h", "1e-300"],
        ["render", "--every", "0", "--out", "{tmp}/x.png"],
        ["render", "--width", "0", "--out", "{tmp}/x.png"],
        ["render", "--out", "{tmp}/x.txt"],
        ["render", "--env", "NoSuch-v0", "--out", "{tmp}/x.png"],
        ["render", "--seed", "-1", "--out", "{tmp}/x.png"],
        ["render", "--steps", "-3", "--out", "{tmp}/x.png"],
        ["bench", "--steps", "0"],
        ["bench", "--batch", "10000000"],
        ["paper", "--quick", "--out", "/dev/null/figures"],
        ["baseline", "--out", "/dev/null/sub"],
    ],
)
def test_cli_errors_are_one_line_exit_2_before_any_work(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    with pytest.raises(SystemExit) as e:
        code = main(argv)
        raise SystemExit(code)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "error" in err, err
    assert not list(tmp_path.iterdir())


# ---- 11. loose coercions ------------------------------------------------------------------------


def test_loose_coercions_are_rejected() -> None:
    with pytest.raises(TypeError):
        ModelParams(slip="False")
    with pytest.raises(TypeError):
        ModelParams(slip=math.nan)
    env = _unwrapped()
    env.reset(seed=0)
    with pytest.raises(TypeError):
        env.step(np.zeros(NUM_ACTIONS, np.complex128) + 1j)
    with pytest.raises(TypeError):
        env.step(b"\x00" * NUM_ACTIONS)
    with pytest.raises(TypeError):
        gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=1.5))
    with pytest.raises(TypeError):
        env.reset(seed=1.5)  # type: ignore[arg-type]
    state = env.np_random.bit_generator.state
    for bad in (-1, 2**64):
        with pytest.raises(ValueError, match="seed"):
            env.reset(seed=bad)
    assert env.np_random.bit_generator.state == state  # not reseeded by the rejected call
    env.reset(seed=2**64 - 1)
    v = gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=4))
    with pytest.raises(ValueError, match="seed"):
        v.reset(seed=2**64 - 2)
    with pytest.raises(TypeError):
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", control_dt="0.05"))


# ---- 12. messages, the cache, pickling ------------------------------------------------------------


def test_messages_blame_the_offending_end() -> None:
    with pytest.raises(ValueError, match="high = 1e300"):
        gym.make("HexRunTerrain-v2", **fixed_step("HexRunTerrain-v2", impulse_interval=(0.1, 1e300)))
    with pytest.raises(ValueError, match="high = NaN"):
        gym.make("HexRunSpeed-v4", **fixed_step("HexRunSpeed-v4", target_speed_range=(0.5, math.nan)))


def test_the_docs_say_unpickling_runs_code() -> None:
    readme = (ROOT / "README.md").read_text()
    assert "never unpickle" in readme.lower()
    env = gym.make("HexRun-v2", **FLAT)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped.get_state() == env.unwrapped.get_state()


def test_cli_module_runs() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "hexrun_gym.cli", "bench", "--steps", "0"], capture_output=True, text=True
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_a_diverged_episode_still_round_trips() -> None:
    # A fallen state (here: an absurd initial velocity's fall) is saved and restored as it is.
    env = _unwrapped()
    env.reset(
        seed=0, options={"initial_state": {"z": 1.05, "theta": 0.0, "xd": 0.0, "zd": -40.0, "thd": 0.0, "phase": 0.0}}
    )
    te = False
    for _ in range(20):
        _, _, te, _, _ = env.step(np.zeros(NUM_ACTIONS, np.float32))
        if te:
            break
    assert te
    s = env.get_state()
    clone = pickle.loads(pickle.dumps(env))
    assert clone.unwrapped.get_state() == s
    assert SimState.from_bytes(env.sim_state.to_bytes()) == env.sim_state
