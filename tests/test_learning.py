"""Learning on top of the gait: the latest ids (half-stride decisions), the best open-loop gaits (CMA-ES, their shipped
results), the batch rollouts, the fast trainer and the shipped policies. Nothing here checks that
a policy learned (that takes millions of steps; docs/training.md has the runs); the
trainers run a few thousand steps."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from hexrun_gym.envs import LATEST_IDS, SPEED_CONSTANT
from hexrun_gym.envs.base import NUM_ACTIONS
from hexrun_gym.eval import open_loop, pretrained
from hexrun_gym.eval.evaluate import batch_rollout, evaluate
from hexrun_gym.eval.tasks import TASKS

TASK_NAMES = sorted(TASKS)


@pytest.mark.parametrize("env_id", LATEST_IDS)
def test_latest_ids_decide_once_per_half_stride(env_id: str) -> None:
    env = gym.make(env_id)
    assert env.spec is not None and env.spec.max_episode_steps == 50
    assert env.spec.kwargs["decision"] == "half_stride"
    assert float(env.unwrapped.dt) == pytest.approx(1.0)  # type: ignore[attr-defined]
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(NUM_ACTIONS, np.float32))
    assert info["time"] == pytest.approx(1.0, abs=0.2)  # one half stride, to the next apex
    env.close()
    venv = gym.make_vec(env_id, num_envs=2)
    assert venv.unwrapped.single_observation_space.shape == env.observation_space.shape  # type: ignore[attr-defined]
    venv.close()


def test_sb3_adapter_takes_the_ids_settings() -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    v = HexRunSB3VecEnv("HexRunTerrain-v2", num_envs=2, seed=0)
    assert v.get_attr("dt")[0] == pytest.approx(1.0)
    v.reset()
    total = 0
    for _ in range(60):
        _, _, dones, _ = v.step(np.zeros((2, NUM_ACTIONS), np.float32))
        total += int(dones.sum())
    assert total >= 2  # episodes of at most 50 decisions
    v.close()


def test_batch_rollout_equals_the_single_env_evaluator() -> None:
    seeds = list(range(1_000_000, 1_000_006))
    act = np.linspace(-0.3, 0.3, NUM_ACTIONS).astype(np.float32)
    r = batch_rollout(lambda obs: np.tile(act, (obs.shape[0], 1)), "HexRunTerrain-v2", seeds)
    e = evaluate(lambda obs: act, "HexRunTerrain-v2", len(seeds), seeds[0])["episodes_data"]
    for key, ekey in (
        ("length", "length"),
        ("mean_speed", "mean_speed"),
        ("survived", "survived"),
        ("return", "return"),
    ):
        assert np.array_equal(r[key], np.asarray(e[ekey], float)), key


@pytest.mark.parametrize("task", TASK_NAMES)
def test_shipped_open_loop_results(task: str) -> None:
    pol = open_loop.load(task)
    doc = pol.doc
    assert doc["task"] == task and doc["env_id"] == TASKS[task].env_id
    assert {"task", "env_id", "env_kwargs", "actions", "action"} <= set(doc)
    assert len(doc["actions"]) == len(doc["action"]) == NUM_ACTIONS and open_loop.is_finite_doc(doc)
    env = gym.make(pol.env_id, **pol.env_kwargs)
    obs, _ = env.reset(seed=0)
    a = pol.act(obs)
    assert a.shape == (NUM_ACTIONS,) and a.dtype == np.float32
    assert pol.act(np.stack([obs, obs])).shape == (2, NUM_ACTIONS)
    env.close()
    if task == "speed":
        sched = doc["schedule"]
        assert len(sched["target_speed"]) == len(sched["action"]) >= 2
        idx = env.unwrapped.observation_names.index("target_speed")  # type: ignore[attr-defined]
        for v, row in zip(sched["target_speed"], sched["action"]):
            o = obs.copy()
            o[idx] = v
            assert np.allclose(pol.act(o), row, atol=1e-6)
        o[idx] = 0.5 * (sched["target_speed"][0] + sched["target_speed"][1])
        assert np.allclose(pol.act(o), 0.5 * (np.asarray(sched["action"][0]) + sched["action"][1]), atol=1e-6)
    else:
        assert np.allclose(a, doc["action"], atol=1e-6)


def test_optimize_writes_and_resumes(tmp_path) -> None:
    pytest.importorskip("cma")
    out = tmp_path / "efficient.json"
    doc = open_loop.optimize(
        "efficient", budget=6, seeds=2, validation_seeds=2, subset=["frequency", "phi0"], out=out, progress=False
    )
    assert out.exists() and doc["env_id"] == "HexRunSpeed-v4" and len(doc["action"]) == NUM_ACTIONS
    assert doc["action"][2:] == [0.0] * 6  # only the chosen components move
    n = len(doc["log"])
    assert n >= 1 and json.loads(out.read_text())["action"] == doc["action"]
    # The same settings again: already finished, nothing re-run.
    again = open_loop.optimize(
        "efficient", budget=6, seeds=2, validation_seeds=2, subset=["frequency", "phi0"], out=out, progress=False
    )
    assert len(again["log"]) == n
    with pytest.raises(ValueError, match="budget"):
        open_loop.optimize("efficient", budget=0, out=out)


def test_an_interrupted_search_resumes(tmp_path, monkeypatch) -> None:
    pytest.importorskip("cma")
    out = tmp_path / "terrain.json"
    kw = dict(budget=30, seeds=2, validation_seeds=2, subset=["frequency", "phi0"], out=out, progress=False)
    real, calls = open_loop.rollout_batch, []

    def flaky(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(open_loop, "rollout_batch", flaky)
    with pytest.raises(KeyboardInterrupt):
        open_loop.optimize("terrain", **kw)
    partial = json.loads(out.read_text())
    assert partial["status"] == "running" and [g["generation"] for g in partial["log"]] == [0, 1]
    assert out.with_name(out.name + ".cma.pkl").exists()
    doc = open_loop.optimize("terrain", **kw)
    gens = [g["generation"] for g in doc["log"]]
    # Resumed past the interruption to the end: the budget, or CMA-ES's own stop (the success rate on
    # 2 seeds is often flat, and a flat objective stops it early).
    assert gens[:3] == [0, 1, 2] and doc["status"] == "done" and doc["log"][-1]["evaluations"] >= 18
    assert not out.with_name(out.name + ".cma.pkl").exists()
    with pytest.raises(ValueError, match="task"):
        open_loop.optimize("nope", out=out)
    for bad in (["wings"], ["phi0"]):
        with pytest.raises(ValueError, match="actions"):
            open_loop.optimize("terrain", budget=2, seeds=1, subset=bad, out=tmp_path / "t.json", progress=False)


def test_distance_tracking_observes_and_tracks_the_distance_lag() -> None:
    v1 = gym.make("HexRunSpeed-v4", **{**SPEED_CONSTANT, "tracking": "speed"})
    v2 = gym.make("HexRunSpeed-v4", **SPEED_CONSTANT)
    assert v2.observation_space.shape == (v1.observation_space.shape[0] + 1,)
    assert list(v2.unwrapped.observation_names[-2:]) == ["target_speed", "distance_lag"]  # type: ignore[attr-defined]
    o2, info = v2.reset(seed=5)
    o1, _ = v1.reset(seed=5)
    assert o2[-1] == 0.0 and np.array_equal(o2[:-1], o1)
    x0, v_star = info["x_position"], info["target_speed"]
    rng = np.random.default_rng(1)
    for _ in range(10):
        a = rng.uniform(-0.1, 0.1, NUM_ACTIONS).astype(np.float32)
        o2, r2, *_, i2 = v2.step(a)
        o1, r1, *_, i1 = v1.step(a)
        assert i2["x_position"] == i1["x_position"] and np.array_equal(o2[:-1], o1)  # the same physics
        lag = v_star * i2["time"] - (i2["x_position"] - x0)
        assert abs(lag) < 10  # within the observation's bounds
        assert o2[-1] == pytest.approx(lag, abs=1e-12)
        assert i2["reward_tracking"] == pytest.approx(np.exp(-abs(lag) / 0.2), abs=1e-12)
        assert r2 - i2["reward_tracking"] == pytest.approx(r1 - i1["reward_tracking"], abs=1e-12)
    # The lag over the time at the end is the evaluator's speed error.
    assert abs(o2[-1]) / i2["time"] == pytest.approx(abs((i2["x_position"] - x0) / i2["time"] - v_star), abs=1e-12)
    venv = gym.make_vec("HexRunSpeed-v4", num_envs=3, **SPEED_CONSTANT)
    vo, _ = venv.reset(seed=4)
    for i in range(3):
        so, _ = v2.reset(seed=4 + i)
        assert np.array_equal(vo[i], so)
    venv.close()
    v1.close()
    v2.close()


@pytest.mark.parametrize("task", TASK_NAMES)
def test_shipped_policies_load_and_act(task: str) -> None:
    pol = pretrained.load(task)
    assert pol.env_id == TASKS[task].env_id
    env = gym.make(pol.env_id, **pol.env_kwargs)
    obs, _ = env.reset(seed=3)
    a = pol.act(obs)
    assert a.shape == env.action_space.shape and np.all(np.abs(a) <= 1)
    assert np.array_equal(pol.act(obs), a)  # deterministic
    assert np.array_equal(pol.act(np.stack([obs, obs]))[1], a)
    obs, *_ = env.step(a)
    env.close()
    with pytest.raises(ValueError, match="obs"):
        pol.act(np.zeros(3))


def test_compare_and_cli_json(capsys) -> None:
    from hexrun_gym.cli import main

    assert main(["evaluate", "--pretrained", "efficient", "--episodes", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["task"] == "efficient" and set(doc["results"]) == {"paper_gait", "open_loop_best", "trained"}
    for m in doc["results"].values():
        assert m["cost_of_transport"]["n"] == 2 and len(m["survival"]["ci95"]) == 2
    with pytest.raises(ValueError, match="no shipped policy"):
        pretrained.load("nope")


def test_fast_trainer_saves_a_policy_the_loader_runs(tmp_path) -> None:
    torch = pytest.importorskip("torch")
    from training import fast

    cfg = fast.load_config("terrain")
    cfg.update(
        total_timesteps=2048, num_envs=16, n_steps=64, epochs=2, minibatches=2, progress_bar=False, hidden=[16, 16]
    )
    cfg.update(residual=True, curriculum=None)  # the terrain config trains on the ladder from the paper gait
    cfg["eval"] = {"freq": 1024, "episodes": 4}
    run = fast.train(cfg, tmp_path / "run")
    for name in ("policy.npz", "best_policy.npz", "config.json", "progress.csv", "evaluations.csv"):
        assert (run / name).exists(), name
    meta = json.loads((run / "config.json").read_text())
    assert meta["timesteps"] == 2048 and meta["env_id"] == "HexRunTerrain-v2"
    pol = pretrained.load_file(run / "policy.npz")
    assert pol.open_loop is not None  # a residual on the best open-loop gait
    # The numpy policy is the torch actor: rebuild it from the arrays and compare.
    with np.load(run / "policy.npz") as z:
        mean, var = z["obs_mean"], z["obs_var"]
        layers = [(torch.from_numpy(z[f"W{k}"]).double(), torch.from_numpy(z[f"b{k}"]).double()) for k in range(3)]
    obs = np.random.default_rng(0).normal(size=(5, pol.obs_dim))
    x = torch.from_numpy(np.clip((obs - mean) / np.sqrt(var + 1e-8), -10, 10))
    for k, (w, b) in enumerate(layers):
        x = x @ w.T + b
        x = torch.tanh(x) if k < 2 else x
    want = np.clip(x.numpy() + pol.open_loop.act(obs), -1, 1)
    assert np.allclose(pol.act(obs), want, atol=1e-5)


def test_fast_trainer_overlapping_its_update_is_deterministic(tiny_fast_run) -> None:
    pytest.importorskip("torch")

    def run(name: str, overlap: bool) -> dict[str, np.ndarray]:
        meta, arrays = tiny_fast_run(name, overlap_update=overlap)
        assert meta["timesteps"] == 4 * 256 and meta["config"]["overlap_update"] is overlap
        return arrays

    a, b, sync = run("a", True), run("b", True), run("sync", False)
    assert all(np.array_equal(a[k], b[k]) for k in a)  # the same run, bit for bit
    # The rollouts after the first were sampled by a policy one update behind: another run.
    assert not all(np.array_equal(a[k], sync[k]) for k in a)


def test_bench_train_json(capsys) -> None:
    pytest.importorskip("stable_baselines3")
    from training.bench import run_train_bench

    out = run_train_bench(sb3_steps=1024, fast_steps=4096, as_json=True)
    doc = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert doc["sb3_steps_per_s"] > 0 and doc["fast_steps_per_s"] > 0 and doc == out


def test_make_run_main_end_to_end(tmp_path, capsys) -> None:
    pytest.importorskip("torch")
    from training import main as make_run

    make_run.main(["--timesteps", "4096", "--episodes", "2", "--out", str(tmp_path / "run"), "--no-progress-bar"])
    out = capsys.readouterr().out
    assert "success (main)" in out and "| 0.55 | trained policy |" in out and "±0.45: trained success" in out
    rep = json.loads((tmp_path / "run" / "ladder.json").read_text())
    assert [lv["max_step_height"] for lv in rep["levels"]] == list(TASKS["terrain"].ladder)
    assert set(rep["levels"][0]["results"]) == {"paper_gait", "open_loop_best", "trained"}
    lo, hi = {"ci95": [0.5, 0.6]}, {"ci95": [0.7, 0.8]}
    assert make_run.separated(hi, lo, True) and not make_run.separated(lo, hi, True)
    assert make_run.separated(lo, hi, False) and not make_run.separated(hi, hi, False)


@pytest.mark.parametrize("parts", [1, 3])
def test_fast_trainers_native_batch_is_the_sb3_adapters(parts: int) -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv
    from hexrun_gym.envs.vector import COL_REWARD, COL_TERMINATED, COL_TRUNCATED
    from training.fast import NativeBatch

    n = 7
    ref = HexRunSB3VecEnv("HexRunTerrain-v2", num_envs=n, seed=40, max_episode_steps=3)
    nb = NativeBatch("HexRunTerrain-v2", n, 40, parts, max_episode_steps=3)
    obs = ref.reset()
    nb.reset()
    assert np.array_equal(np.concatenate(nb.obs), obs)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(7):
        act = rng.uniform(-0.3, 0.3, (n, NUM_ACTIONS)).astype(np.float32)
        obs, rew, dones, infos = ref.step(act)
        for p, sl in enumerate(nb.slices):
            nb.step(p, np.ascontiguousarray(act[sl]))
        assert np.array_equal(np.concatenate(nb.obs), obs)
        sc = np.concatenate(nb.scalars)
        assert np.array_equal(sc[:, COL_REWARD].astype(np.float32), rew)
        assert np.array_equal((sc[:, COL_TERMINATED] != 0) | (sc[:, COL_TRUNCATED] != 0), dones)
        for i in np.flatnonzero(dones):
            assert np.array_equal(np.concatenate(nb.final)[i], infos[i]["terminal_observation"])
            ended += 1
    assert ended >= n  # every member timed out at least once (3 decisions)
    with pytest.raises(ValueError, match="parts"):
        NativeBatch("HexRunTerrain-v2", 2, 0, 3)


def test_plot_reads_both_trainers_runs(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    from training import plot

    fast_run = tmp_path / "fast"
    fast_run.mkdir()
    (fast_run / "progress.csv").write_text(
        "timesteps,wall_time,episode_return,episode_length,fall_rate\n4096,1,150,45,0.1\n8192,2,160,47,0.05\n"
    )
    (fast_run / "evaluations.csv").write_text(
        "timesteps,wall_time,survival,length,mean_speed,return\n8192,2,0.9,48,0.8,170\n"
    )
    rep = {"results": {k: {"survival": {"mean": 0.9}, "return": {"mean": 160.0}} for k in plot.BASELINES}}
    (fast_run / "comparison.json").write_text(json.dumps(rep))
    assert plot.plot_run(fast_run, tmp_path / "fast.png").stat().st_size > 1000
    sb3_run = tmp_path / "sb3"
    sb3_run.mkdir()
    (sb3_run / "progress.csv").write_text(
        "time/total_timesteps,rollout/ep_rew_mean,rollout/ep_len_mean\n4096,,\n8192,150,45\n"
    )
    assert plot.plot_run(sb3_run, tmp_path / "sb3.png").stat().st_size > 1000
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "progress.csv").write_text("steps,score\n1,2\n")
    with pytest.raises(ValueError, match=r"progress\.csv with columns"):
        plot.plot_run(bad, tmp_path / "bad.png")


def test_speed_targets_change_within_the_episode_alike_in_the_single_and_the_batch_env() -> None:
    env = gym.make("HexRunSpeed-v4")
    names = list(env.unwrapped.observation_names)  # type: ignore[attr-defined]
    assert names[-3:] == ["target_speed", "distance_lag", "command_age"]
    k = names.index("target_speed")
    rng = np.random.default_rng(2)
    actions = rng.uniform(-0.2, 0.2, (50, NUM_ACTIONS)).astype(np.float32)
    obs, info = env.reset(seed=8)
    rows, targets = [obs], [info["target_speed"]]
    ret, errors = 0.0, 0.0
    for a in actions:
        shown = obs[k]
        obs, r, term, trunc, info = env.step(a)
        rows.append(obs)
        # The target the observation showed is the one the step is scored against, and the reward
        # is that target less the step's speed error.
        assert info["target_speed"] == shown
        err = abs(info["x_velocity"] - shown)
        assert r == pytest.approx(shown - err, abs=1e-12)
        ret, errors = ret + r, errors + err
        targets.append(info["target_speed"])
        if term or trunc:
            break
    changes = int(np.count_nonzero(np.diff(targets)))
    assert 2 <= changes <= 6, targets
    assert all(0.6 <= v < 1.2 for v in targets)
    # The evaluator's tracking error is the mean of the decisions' errors over the 50 of the
    # horizon (a fall counts the lost ones as the error v*), so the return is the sum of the
    # targets less 50 times it.
    replay = iter(actions)
    m = evaluate(lambda o: next(replay), "HexRunSpeed-v4", episodes=1, seed=8)["episodes_data"]
    n = len(rows) - 1
    lost = (50 - n) if term else 0
    assert m["tracking_error"][0] == pytest.approx((errors + lost * targets[-1]) / 50, abs=1e-12)
    assert m["return"][0] == pytest.approx(ret, abs=1e-9)
    assert ret == pytest.approx(sum(targets[1:]) - errors, abs=1e-9)
    venv = gym.make_vec("HexRunSpeed-v4", num_envs=2)
    vo, _ = venv.reset(seed=[8, 9])  # type: ignore[arg-type]
    assert np.array_equal(vo[0], rows[0])
    for t, a in enumerate(actions[: len(rows) - 1]):
        vo, *_ = venv.step(np.stack([a, a]))
        assert np.array_equal(vo[0], rows[t + 1])
    venv.close()
    env.close()


def test_tracking_error_is_the_return_turned_around() -> None:
    # Per episode: return = sum of the decisions' targets − H · tracking error, falls included (a
    # fallen decision earns v* − v* = 0 and counts the error v*).
    seeds = list(range(40, 52))
    rng = np.random.default_rng(0)
    noisy = lambda o: np.clip(rng.normal(0.0, 0.6, (len(o), NUM_ACTIONS)), -1, 1)  # noqa: E731
    r = batch_rollout(noisy, "HexRunSpeed-v4", seeds)
    assert r["survived"].min() < 1.0  # some fall
    single = evaluate(None, "HexRunSpeed-v4", episodes=3, seed=40)
    b0 = batch_rollout(lambda o: np.zeros((len(o), NUM_ACTIONS)), "HexRunSpeed-v4", seeds[:3])
    assert np.allclose(single["episodes_data"]["tracking_error"], b0["tracking_error"], rtol=0, atol=1e-12)
    assert np.allclose(single["episodes_data"]["return"], b0["return"], rtol=0, atol=1e-12)
    assert np.all(r["tracking_error"] >= 0) and np.all(np.isfinite(r["tracking_error"]))
    # An efficient-task env keeps one target: no tracking error reported.
    assert (
        "tracking_error"
        not in evaluate(None, TASKS["efficient"].env_id, 1, 0, TASKS["efficient"].env_kwargs)["metrics"]
    )
