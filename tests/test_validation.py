"""Hostile input: sampling does not change the dynamics; the
vector env, the SB3 adapter and the research API refuse what the single env refuses; the CLI
refuses bad arguments in one line (exit 2) before any work and ignores nothing silently; the
documented ranges are the code's."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hexrun_gym
from hexrun_gym import Simulator, find_fixed_point
from hexrun_gym.cli import main
from hexrun_gym.envs.base import NUM_ACTIONS, PIXEL_RANGE
from hexrun_gym.params import h_range

ROOT = Path(__file__).resolve().parents[1]


# ---- item 9: Simulator.run samples, dt does not change the integration ----------------------


@pytest.fixture(scope="module")
def apex() -> Any:
    return find_fixed_point().state


def _run(state: Any, h: float, dt: float, t: float = 4.0, **kw: Any) -> tuple[Any, Simulator]:
    sim = Simulator(h=h, **kw)
    sim.set_state(state)
    return sim.run(t, dt=dt), sim


def test_run_sampling_does_not_change_the_dynamics(apex: Any) -> None:
    ends = {}
    for h in (0.025, 0.1):
        recs = [_run(apex, h, dt)[0] for dt in (0.001, 0.01, 0.1, 0.7)]
        for r in recs[1:]:
            np.testing.assert_array_equal(r.body[-1], recs[0].body[-1])
            assert r.time[-1] == recs[0].time[-1]
        ends[h] = recs[0].body[-1]
    # h is the integration step whatever dt is (on main, dt = 0.001 made both h the same).
    assert not np.array_equal(ends[0.025], ends[0.1])


def test_run_is_one_step_call_sampled(apex: Any) -> None:
    ref = Simulator(h=0.025)
    ref.set_state(apex)
    ref.step(4.0)
    rec, sim = _run(apex, 0.025, 0.003)
    assert sim.body == ref.body
    assert sim.get_state().to_bytes() == ref.get_state().to_bytes()
    assert np.all(np.diff(rec.time) > 0) and np.all((rec.phase >= 0) & (rec.phase < 2 * np.pi))
    # The samples lie on the trajectory: close to a fine-step run's.
    fine, _ = _run(apex, 0.001, 0.003)
    k = np.searchsorted(fine.time, rec.time[100])
    assert abs(fine.time[k] - rec.time[100]) < 1e-12
    np.testing.assert_allclose(rec.body[100], fine.body[k], atol=1e-5)


def test_run_with_slip_does_not_depend_on_dt() -> None:
    fp = find_fixed_point({"slip": True})
    outcome = {dt: _run(fp.state, 0.1, dt, t=20.0, params={"slip": True})[0] for dt in (0.001, 0.1)}
    a, b = outcome[0.001], outcome[0.1]
    assert a.failure == b.failure and a.stop == b.stop
    np.testing.assert_array_equal(a.body[-1], b.body[-1])


def test_run_takes_a_sampling_interval_longer_than_an_engine_call() -> None:
    # dt no longer sizes an engine call (main refused dt beyond 1e7 RK4 steps as "per call").
    sim = Simulator(h=0.1)
    sim.reset(z=1.05, zd=-5.0)  # falls within two steps
    rec = sim.run(2e6, dt=2e6)
    assert rec.stop == "fell" and len(rec.time) == 2


def test_half_strides_sampling_does_not_change_the_apexes(apex: Any) -> None:
    recs = []
    for dt in (0.002, 0.05):
        sim = Simulator()
        sim.set_state(apex)
        recs.append(sim.run(half_strides=3, dt=dt))
    a, b = (r.body[r.is_apex] for r in recs)
    np.testing.assert_array_equal(a, b)


# ---- item 13: the batch and the research API take real numbers only ------------------------

BAD_ACTIONS = [
    np.ones(NUM_ACTIONS, bool),
    np.ones(NUM_ACTIONS, complex) * (0.5 + 0.5j),
    np.array(["0.1"] * NUM_ACTIONS),
    np.array([b"0"] * NUM_ACTIONS),
    [True] * NUM_ACTIONS,
    [0.0] * (NUM_ACTIONS - 1) + [True],
]


@pytest.mark.parametrize("row", BAD_ACTIONS, ids=lambda r: type(r).__name__ + str(getattr(r, "dtype", "")))
def test_vector_env_refuses_what_the_single_env_refuses(row: Any) -> None:
    env = gym.make("HexRun-v2").unwrapped
    env.reset(seed=0)
    with pytest.raises(TypeError):
        env.step(row)
    venv = gym.make_vec("HexRun-v2", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    before = venv.unwrapped.get_state(0)
    batch = np.stack([row, row]) if isinstance(row, np.ndarray) else [row, row]
    with pytest.raises(TypeError):
        venv.step(batch)
    assert venv.unwrapped.get_state(0) == before
    with pytest.raises(TypeError):
        venv.step("0" * NUM_ACTIONS)


def test_vector_env_takes_the_numbers_the_single_env_takes() -> None:
    venv = gym.make_vec("HexRun-v2", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    for batch in (
        np.zeros((2, NUM_ACTIONS), np.int64),
        np.zeros((2, NUM_ACTIONS), np.float16),
        [[0] * NUM_ACTIONS] * 2,
    ):
        venv.step(batch)


def test_sb3_adapter_refuses_non_real_actions() -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    venv = HexRunSB3VecEnv("HexRun-v2", num_envs=2, seed=0)
    venv.reset()
    for row in BAD_ACTIONS:
        batch = np.stack([row, row]) if isinstance(row, np.ndarray) else [row, row]
        with pytest.raises(TypeError):
            venv.step_async(batch)
    venv.step(np.zeros((2, NUM_ACTIONS), np.float32))


@pytest.mark.parametrize(
    "call",
    [
        lambda s: s.run(True),
        lambda s: s.run("2"),
        lambda s: s.run(1.0, dt=True),
        lambda s: s.step(True),
        lambda s: s.step("0.1"),
        lambda s: s.set_feedforward(True, 0.5, [0, 0, 0], [0, 0, 0]),
        lambda s: s.set_feedforward(0.5, 0.5, ["0", 0, 0], [0, 0, 0]),
        lambda s: s.set_feedforward(0.5, 0.5, [0, 0, 0], [np.True_, 0, 0]),
        lambda s: s.set_feedforward(0.5, 0.5, "abc", [0, 0, 0]),
        lambda s: s.reset(z=True),
        lambda s: s.add_impulse(1.0, "0", 1.0, 0.1),
        lambda s: Simulator(terrain=("steps", ["1.0"], [0.1])),
        lambda s: Simulator(terrain=("steps", [1.0], [True])),
        lambda s: Simulator(h=np.True_),
        lambda s: find_fixed_point(h="0.025"),
    ],
)
def test_research_api_refuses_bools_and_strings(call: Any) -> None:
    sim = Simulator()
    state = sim.get_state().to_bytes()
    with pytest.raises(TypeError):
        call(sim)
    assert sim.get_state().to_bytes() == state


def test_sb3_adapter_refuses_reset_options() -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    venv = HexRunSB3VecEnv("HexRun-v2", num_envs=2, seed=0)
    venv.reset()
    venv.set_options({"initial_state": find_fixed_point().initial_state()})
    with pytest.raises(ValueError, match="initial_state"):
        venv.reset()
    venv.reset()  # the refused options are gone


@pytest.mark.parametrize(
    "kw",
    [{"healthy_reward": np.True_}, {"params": {"d_l": np.True_}}, {"healthy_z_range": (np.True_, 5.0)}],
)
def test_numpy_bools_are_not_numbers_in_env_settings(kw: dict[str, Any]) -> None:
    # As True is refused (TypeError or ValueError: the message the setting gives a bool).
    plain = {
        k: {kk: True for kk in v} if isinstance(v, dict) else (True, *v[1:]) if isinstance(v, tuple) else True
        for k, v in kw.items()
    }
    with pytest.raises((TypeError, ValueError)) as want:
        gym.make("HexRun-v2", **plain)
    with pytest.raises(want.type, match=re.escape(str(want.value).split(" was raised")[0])):
        gym.make("HexRun-v2", **kw)


# ---- item 14: the env's keyword arguments and reset options ------------------------------------


def test_unknown_keyword_names_the_valid_ones() -> None:
    # Python's wording stays (torchrl matches "unexpected keyword argument 'frameskip'").
    with pytest.raises(
        TypeError, match=r"unexpected keyword argument 'healty_reward'.*did you mean 'healthy_reward'.*allowed: .*ctrl"
    ):
        gym.make("HexRun-v2", healty_reward=2)
    with pytest.raises(TypeError, match="did you mean 'healthy_reward'"):
        gym.make_vec("HexRun-v2", num_envs=2, vectorization_mode="vector_entry_point", healty_reward=2)


def test_reset_option_typo_is_refused() -> None:
    env = gym.make("HexRun-v2")
    fp = find_fixed_point()
    with pytest.raises(ValueError, match=r"initial_stat.*did you mean 'initial_state'"):
        env.reset(seed=0, options={"initial_stat": fp.initial_state()})
    env.reset(seed=0, options={"initial_state": fp.initial_state()})
    env.reset(seed=0, options={})
    env.reset(seed=0, options=None)


def test_vector_env_refuses_initial_state_instead_of_ignoring_it() -> None:
    venv = gym.make_vec("HexRun-v2", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    before = venv.unwrapped.get_state(1)
    with pytest.raises(ValueError, match=r"initial_state.*single env"):
        venv.reset(seed=0, options={"initial_state": find_fixed_point().initial_state()})
    with pytest.raises(ValueError, match=r"reset_mas.*did you mean 'reset_mask'"):
        venv.reset(options={"reset_mas": [True, False]})
    assert venv.unwrapped.get_state(1) == before
    venv.reset(options={"reset_mask": np.array([True, False])})


# ---- item 14: the command line ------------------------------------------------------------------


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    try:
        code = main(list(argv))
    except SystemExit as e:
        code = int(e.code or 0)
    err = capsys.readouterr().err.strip()
    return code, err


def _refused(capsys: pytest.CaptureFixture[str], *argv: str, match: str) -> None:
    code, err = _cli(capsys, *argv)
    assert code == 2, err
    assert len(err.splitlines()) == 1, err  # one argparse-style line, no traceback
    assert re.search(match, err), err


def test_cli_baseline_refuses_bad_arguments(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = str(tmp_path / "b")
    _refused(capsys, "baseline", "--env", "NoSuch-v9", "--out", out, match="unknown env id 'NoSuch-v9'")
    for sigma in ("0", "nan", "-1", "inf"):
        _refused(capsys, "baseline", "--optimize", "terrain", "--sigma0", sigma, "--out", out, match="sigma0")
    _refused(capsys, "baseline", "--episodes", "0", "--out", out, match="episodes")
    _refused(capsys, "baseline", "--optimize", "nosuch", "--out", out, match="optimize")
    assert not (tmp_path / "b").exists()  # refused before any work


def test_cli_baseline_budget_below_one_generation(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("cma")
    _refused(
        capsys,
        "baseline",
        "--optimize",
        "terrain",
        "--budget",
        "2",
        "--out",
        str(tmp_path),
        "--json",
        match=r"budget = 2: allowed >= 10",
    )


def test_cli_render_unwritable_out(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "x.gif").mkdir()  # a directory where the file should go
    _refused(capsys, "render", "--out", str(ro / "x.gif"), match="directory")
    _refused(capsys, "render", "--out", "/proc/hexrun-test.gif", match="not writable")
    _refused(capsys, "render", "--out", str(tmp_path / "x.gif"), "--size", "8x8", match=r"\[16, 4096\]")
    assert not (tmp_path / "x.gif").exists()


def test_cli_evaluate_refuses_ignored_flags(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    _refused(capsys, "evaluate", "--pretrained", "terrain", "--episodes", "0", match="episodes")
    if "training" not in hexrun_gym.cli.COMMANDS["evaluate"].setup.__module__:
        pytest.skip("the training commands are not installed")
    for extra in (["--env-set", "impulse_force=0"], ["--out", str(tmp_path)], ["--gif", str(tmp_path / "a.gif")]):
        _refused(capsys, "evaluate", "--pretrained", "terrain", *extra, match="not with --pretrained")
    _refused(capsys, "evaluate", str(tmp_path), "--json", match="--json goes with --pretrained")


@pytest.fixture
def training_cli() -> None:
    if "train" not in hexrun_gym.cli.COMMANDS:
        hexrun_gym.cli.build_parser()
    if "train" not in hexrun_gym.cli.COMMANDS:
        pytest.skip("the training commands are not installed")


@pytest.mark.usefixtures("training_cli")
def test_cli_train_and_tune_refuse_bad_numbers(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    not_yaml = tmp_path / "c.yaml"
    not_yaml.write_text("just a line of text\n")
    broken = tmp_path / "d.yaml"
    broken.write_text("a: [1, 2\n")
    out = str(tmp_path / "run")
    _refused(capsys, "train", "--config", str(not_yaml), "--out", out, match="YAML mapping")
    _refused(capsys, "train", "--config", str(broken), "--out", out, match="not valid YAML")
    _refused(capsys, "train", "--task", "terrain", "--total-timesteps", "-1", "--out", out, match="total-timesteps")
    _refused(capsys, "train", "--task", "terrain", "--set", "total_timesteps=-1", "--out", out, match="total_timesteps")
    _refused(capsys, "train", "--task", "terrain", "--set", "num_envs=0", "--out", out, match="num_envs")
    _refused(capsys, "tune", "--task", "terrain", "--cpus-per-trial", "-1", match="cpus-per-trial")
    _refused(capsys, "tune", "--task", "terrain", "--cpus-per-trial", "nan", match="cpus-per-trial")
    _refused(capsys, "tune", "--task", "terrain", "--episodes", "0", match="episodes")
    assert not Path(out).exists()


# ---- item 15: documented ranges are the code's ----------------------------------------------------


def test_documented_h_ranges_are_the_codes() -> None:
    text = " ".join((ROOT / "docs" / "engine.md").read_text().split())
    _, _, allowed = h_range()
    assert f"{allowed} by the envs" in text
    assert "[1e-4, 0.1] by the engine" in text
    sim_lo, sim_hi = h_range()[:2]
    Simulator(h=sim_lo)
    Simulator(h=sim_hi)
    for h in (sim_lo * 0.999, sim_hi * 1.001):
        with pytest.raises(ValueError, match=re.escape(allowed)):
            Simulator(h=h)


def test_documented_pixel_range_is_the_renderers() -> None:
    lo, hi = PIXEL_RANGE
    assert (lo, hi) == (16, 4096)
    hexrun_gym._hexrun.Renderer(lo, hi)
    for bad in (lo - 1, hi + 1):
        with pytest.raises(ValueError):
            hexrun_gym._hexrun.Renderer(bad, lo)
        with pytest.raises(ValueError, match=rf"\[{lo}, {hi}\]"):
            gym.make("HexRun-v2", render_mode="rgb_array", width=bad)
        with pytest.raises(ValueError, match=rf"\[{lo}, {hi}\]"):
            gym.make_vec("HexRun-v2", num_envs=1, vectorization_mode="vector_entry_point", width=bad)
    gym.make("HexRun-v2", render_mode="rgb_array", width=lo, height=lo).reset(seed=0)
    assert f"[{lo}, {hi}]" in " ".join((ROOT / "docs" / "envs.md").read_text().split())
