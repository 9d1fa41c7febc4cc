"""The env settings are declared once (hexrun-env's settings table): the Python constructors'
signatures, their docstring tables and the Rust defaults all agree with it, and every wire table
is iterated from the extension, not kept by hand."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest
from ids import FLAT, fixed_step

import hexrun_gym  # noqa: F401
from hexrun_gym import _hexrun
from hexrun_gym.envs import HexRunEnv, HexRunSpeedEnv, HexRunTerrainEnv
from hexrun_gym.envs.base import NUM_ACTIONS, PYTHON_ARGS, python_default, settings, type_cell
from hexrun_gym.envs.vector import COL_FIRST_STEP
from hexrun_gym.params import as_params

CLASSES = {"flat": HexRunEnv, "terrain": HexRunTerrainEnv, "speed": HexRunSpeedEnv}


def _same(a: object, b: object) -> bool:
    if isinstance(a, _hexrun.ModelParams) or isinstance(b, _hexrun.ModelParams):
        return as_params(a) == as_params(b)  # type: ignore[arg-type]
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b and type(a) is type(b)


@pytest.mark.parametrize("task", sorted(CLASSES))
def test_signature_defaults_are_the_tables(task: str) -> None:
    cls = CLASSES[task]
    assert cls.task == task and set(_hexrun.TASKS) == set(CLASSES)
    sig = inspect.signature(cls)
    table = settings(task)
    names = [s["name"] for s in table] + [r[0] for r in PYTHON_ARGS]
    assert list(sig.parameters) == ["env_config", *names]
    assert sig.parameters["env_config"].kind is inspect.Parameter.POSITIONAL_ONLY
    for s in table:
        p = sig.parameters[s["name"]]
        assert p.kind is inspect.Parameter.KEYWORD_ONLY
        assert _same(p.default, python_default(s)), s["name"]
        assert p.annotation == s["type"]


@pytest.mark.parametrize("task", sorted(CLASSES))
def test_the_env_runs_with_the_table_defaults(task: str) -> None:
    # The config in force (read back from Rust) equals the table's defaults, setting by setting.
    env = CLASSES[task]()
    cfg = env._core.config()
    assert cfg["task"] == task
    for s in settings(task):
        want = s["default"]
        got = cfg[s["name"]]
        assert _same(got, want), (s["name"], got, want)


@pytest.mark.parametrize("task", sorted(CLASSES))
def test_docstring_lists_every_default_and_range(task: str) -> None:
    doc = CLASSES[task].__doc__ or ""
    base = {s["name"]: s["default"] for s in settings("flat")}
    for s in settings(task):
        if task != "flat" and not s["task_only"] and base[s["name"]] == s["default"]:
            continue
        row = next(line for line in doc.splitlines() if line.strip().startswith(f"| `{s['name']}`"))
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        assert cells[1] == type_cell(s["type"]) and cells[2] == repr(python_default(s)) and cells[3] == s["range"], row
    assert "{arguments}" not in doc


def test_speed_task_defaults_agree_with_rust() -> None:
    # Once disagreed: 0.0 in the Python constructor, 1.0 in Rust.
    s = {d["name"]: d["default"] for d in settings("speed")}
    assert s["forward_reward_weight"] == 0.0
    assert HexRunSpeedEnv()._core.config()["forward_reward_weight"] == 0.0
    assert {d["name"]: d["default"] for d in settings("flat")}["forward_reward_weight"] == 1.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"h": 0.0}, "h"),
        ({"control_dt": -1.0}, "control_dt"),
        ({"healthy_z_range": (1.0, 0.0)}, "healthy_z_range"),
        ({"max_pitch": 0.0}, "max_pitch"),
        ({"decision": "often"}, "decision"),
        ({"reset_noise_scale": 0.9}, "reset_noise_scale"),
    ],
)
def test_errors_name_the_setting_and_its_range(kwargs: dict[str, object], name: str) -> None:
    entry = next(s for s in settings("flat") if s["name"] == name)
    with pytest.raises(ValueError, match=name) as e:
        gym.make("HexRun-v2", **fixed_step("HexRun-v2", **kwargs))
    assert entry["range"].split(",")[0].strip("\"'([ ") in str(e.value)


def test_wire_tables_come_from_rust() -> None:
    reasons = _hexrun.FAILURE_REASONS
    assert reasons[1] == "height_out_of_bounds" and all(reasons[10 + i] == "hip_below_ground" for i in range(6))
    assert _hexrun.CONTACT_CODES == {"swing": 0, "stick": 1, "slip_forward": 2, "slip_backward": 3}
    assert list(_hexrun.INFO_FIELD_KINDS) == list(_hexrun.INFO_FIELDS)
    # The row layout declared in hexrun_gym.envs.vector ends where the Rust batch's row does.
    assert _hexrun.SCALAR_FIELDS == COL_FIRST_STEP + 1
    # The single env's info and the vector env's info carry the same table fields.
    env = gym.make("HexRunSpeed-v4", **fixed_step("HexRunSpeed-v4", info_events=True)).unwrapped
    _, info = env.reset(seed=0)
    v = gym.make_vec("HexRunSpeed-v4", **fixed_step("HexRunSpeed-v4", num_envs=2))
    _, vinfo = v.reset(seed=0)
    for name, (_kind, _optional) in _hexrun.INFO_FIELD_KINDS.items():
        if name in ("duration", "failure_code"):
            continue
        assert name in info and name in vinfo, name
    for _ in range(10):
        *_, step_info = env.step(np.zeros(NUM_ACTIONS, np.float32))
        assert all(kind in _hexrun.EVENT_KINDS for _, kind, _ in step_info["events"])
    flat_info = gym.make("HexRun-v2", **FLAT).reset(seed=0)[1]
    assert "target_speed" not in flat_info and "reward_tracking" not in flat_info


def test_model_params_accessors_are_the_field_table() -> None:
    p = _hexrun.ModelParams.paper()
    names = _hexrun.ModelParams.field_names()
    assert list(p.to_dict()) == names
    for n in names:
        assert getattr(p, n) == p.to_dict()[n]
    q = p.replace(d_h=(0.1, 0.2, 0.3), mu_static=0.9)
    assert q.d_h == (0.1, 0.2, 0.3) and q.k_h == p.k_h and q.mu_static == 0.9
    with pytest.raises(TypeError, match="unknown model parameter"):
        p.replace(d_x=1.0)


def test_state_carries_version_and_config() -> None:
    a = gym.make("HexRun-v2", **FLAT).unwrapped
    a.reset(seed=1)
    s = a.get_state()
    assert s[:6] == b"HEXENV"
    b = gym.make("HexRun-v2", **fixed_step("HexRun-v2", h=0.0125)).unwrapped
    with pytest.raises(ValueError, match="other settings"):
        b.set_state(s)
    old = b"HEXENV01" + s[8:]
    with pytest.raises(ValueError, match=r"version|header"):
        a.set_state(old)
    a.set_state(s)
    assert np.array_equal(a._core.observation(), a._core.observation())


@pytest.mark.parametrize("task", sorted(CLASSES))
def test_docstring_sizes_are_the_envs(task: str) -> None:
    doc = CLASSES[task].__doc__ or ""
    env = CLASSES[task]()
    assert f"Box(low, high, ({env.observation_space.shape[0]},), float64)" in doc
    assert f"Box(-1, 1, ({env.action_space.shape[0]},), float32)" in doc
    assert "{" + "obs_dim}" not in doc and "{" + "task_obs}" not in doc
