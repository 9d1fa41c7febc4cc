"""The terrain ladder: the task's success metric, the levels' settings, the open-loop search that
includes the zero action, the trainer's level curriculum and its per-member levels, and
``hexrun evaluate --pretrained terrain --ladder``. Smoke sizes only (docs/training.md has the runs)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from hexrun_gym.envs.base import NUM_ACTIONS
from hexrun_gym.eval import open_loop, pretrained
from hexrun_gym.eval.evaluate import batch_rollout, evaluate
from hexrun_gym.eval.tasks import TASKS

TERRAIN = TASKS["terrain"]


def test_success_needs_survival_and_speed() -> None:
    survived = np.array([1.0, 1.0, 0.0, 1.0, 1.0])
    speed = np.array([0.1, 1.7, 1.7, 0.6, np.nan])
    # hopping in place fails, running fast and falling fails, 0.6 on the dot succeeds
    assert TERRAIN.success(survived, speed).tolist() == [0.0, 1.0, 0.0, 1.0, 0.0]
    assert TERRAIN.metric == "success" and TERRAIN.min_speed == 0.6
    with pytest.raises(ValueError, match="no success metric"):
        TASKS["speed"].success(survived, speed)


def test_evaluate_reports_success_beside_survival_and_speed() -> None:
    res = evaluate(None, "HexRunTerrain-v2", 6, 1_000_000, TERRAIN.level_kwargs(0.55), success=TERRAIN.success)
    data, m = res["episodes_data"], res["metrics"]
    want = [float(s and v >= 0.6) for s, v in zip(data["survived"], data["mean_speed"])]
    assert data["success"] == want
    assert m["success"]["mean"] == pytest.approx(np.mean(want)) and len(m["success"]["ci95"]) == 2
    assert {"survival", "mean_speed", "cost_of_transport"} <= set(m)
    # The batch rollout scores the same episodes alike.
    r = batch_rollout(
        lambda o: np.zeros((len(o), NUM_ACTIONS), np.float32),
        "HexRunTerrain-v2",
        list(range(1_000_000, 1_000_006)),
        TERRAIN.level_kwargs(0.55),
        TERRAIN.success,
    )
    assert r["success"].tolist() == want
    assert "success" not in evaluate(None, "HexRunTerrain-v2", 1, 0)["metrics"]


def test_ladder_levels_are_settings_of_one_env() -> None:
    assert TERRAIN.ladder[:4] == (0.25, 0.35, 0.45, 0.55)
    for h in TERRAIN.ladder:
        kw = TERRAIN.level_kwargs(h)
        assert kw == {**TERRAIN.env_kwargs, "max_step_height": h, "max_level": round(max(0.75, 3 * h), 6)}
        gym.make("HexRunTerrain-v2", **kw).close()
    # The first level is the task's own env (the id's step defaults), bit for bit.
    a = gym.make("HexRunTerrain-v2", **TERRAIN.env_kwargs)
    b = gym.make("HexRunTerrain-v2", **TERRAIN.level_kwargs(0.25))
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert np.array_equal(oa, ob)
    for _ in range(20):
        act = np.full(NUM_ACTIONS, 0.2, np.float32)
        ra, rb = a.step(act), b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
    a.close()
    b.close()


def test_open_loop_search_is_never_worse_than_the_zero_action(tmp_path) -> None:
    pytest.importorskip("cma")
    # One CMA-ES generation on 4 seeds: its candidates are noise, the answer still never loses to
    # the paper gait on the validation seeds (training seeds too).
    doc = open_loop.optimize(
        "terrain",
        budget=10,
        seeds=4,
        validation_seeds=16,
        out=tmp_path / "t.json",
        progress=False,
        max_step_height=0.55,
    )
    assert doc["env_kwargs"] == TERRAIN.level_kwargs(0.55)
    assert doc["validation_loss"] <= doc["zero_action_validation_loss"]
    seeds = [open_loop.VALIDATION_BASE + k for k in range(16)]
    r = open_loop.rollout_batch("HexRunTerrain-v2", doc["env_kwargs"], np.stack([doc["action"], [0.0] * 8]), seeds)
    s = TERRAIN.success(r["survived"], r["mean_speed"]).mean(axis=1)
    assert s[0] >= s[1]
    assert doc["validation"]["success"] == pytest.approx(s[0])
    with pytest.raises(ValueError, match="max_step_height"):
        open_loop.optimize("speed", budget=10, out=tmp_path / "s.json", max_step_height=0.3)


def test_objective_ranks_success_first() -> None:
    # Two candidates on 4 seeds: one more success outweighs any partial credit.
    r = {
        "survived": np.array([[1, 1, 1, 1], [1, 1, 1, 0]], float),
        "mean_speed": np.array([[0.59, 0.59, 0.59, 0.59], [0.6, 0.1, 0.1, 1.0]]),
        "return": np.zeros((2, 4)),
    }
    loss = open_loop.objective(TERRAIN, r, 50)
    assert loss[1] < loss[0]


def test_shipped_ladder_gaits() -> None:
    for h in TERRAIN.ladder:
        pol = open_loop.load_level("terrain", h)
        assert pol.env_kwargs == TERRAIN.level_kwargs(h) and open_loop.is_finite_doc(pol.doc)
        assert pol.doc["validation_loss"] <= pol.doc["zero_action_validation_loss"]
    with pytest.raises(ValueError, match="no open-loop result"):
        open_loop.load_level("terrain", 0.99)


def test_level_curriculum_moves_members_up_and_down() -> None:
    from training.curriculum import LevelCurriculum, settings

    cur = LevelCurriculum.start(8, (0.25, 0.35, 0.45, 0.55))
    assert cur.level.tolist() == [0, 0, 1, 1, 2, 2, 3, 3] and cur.counts().tolist() == [2, 2, 2, 2]
    moved = cur.record(np.array([0, 1, 3, 6, 7]), np.array([True, False, True, True, False]))
    assert cur.level.tolist() == [1, 0, 1, 2, 2, 2, 3, 2]  # up, down (floor), up, up (ceiling), down
    assert moved.tolist() == [0, 3, 7]  # the floor's and the ceiling's members stay
    assert cur.heights(moved).tolist() == [0.35, 0.45, 0.45]
    assert cur.record(np.array([0]), np.array([False])).tolist() == [0] and cur.level[0] == 0
    assert LevelCurriculum.start(4, (0.25, 0.35), "bottom").counts().tolist() == [4, 0]
    assert settings(None, TERRAIN.ladder) is None
    assert settings({}, TERRAIN.ladder)["levels"] == list(TERRAIN.ladder)
    for bad in ({"levels": [0.5, 0.3]}, {"regroup_every": 6}, {"start": "top"}, {"speed": 1}, "yes"):
        with pytest.raises(ValueError, match="curriculum"):
            settings(bad, TERRAIN.ladder)  # type: ignore[arg-type]


def _level(h: float) -> tuple[float, float]:
    kw = TERRAIN.level_kwargs(h)
    return kw["max_step_height"], kw["max_level"]


def test_native_batch_levels_run_each_levels_single_env() -> None:
    """Each member of a batch built at the top level and reset at its own level runs as the single
    env made with that level's settings; a member re-levelled later runs as that env too, and its
    neighbours are untouched."""
    from training.fast import NativeBatch

    heights = [0.25, 0.25, 0.35, 0.55, 0.55]
    nb = NativeBatch("HexRunTerrain-v2", 5, 70, 2, **TERRAIN.level_kwargs(0.55))
    nb.reset([_level(h) for h in heights])
    act = np.full((5, NUM_ACTIONS), -0.1, np.float32)

    def run(steps: int) -> np.ndarray:
        for _ in range(steps):
            for p, sl in enumerate(nb.slices):
                nb.step(p, np.ascontiguousarray(act[sl]))
        return np.concatenate(nb.obs)

    obs = run(6)
    envs = []
    for i, h in enumerate(heights):
        env = gym.make("HexRunTerrain-v2", **TERRAIN.level_kwargs(h))
        o, _ = env.reset(seed=70 + i)
        for _ in range(6):
            o, *_ = env.step(act[i])
        assert np.array_equal(o, obs[i]), i
        envs.append(env)
    # Member 3 (part 1 = members 2..5, row 1) to ±0.35, as the vector env's masked reset with that level does.
    venv = gym.make_vec("HexRunTerrain-v2", 5, **TERRAIN.level_kwargs(0.55))
    venv.reset(seed=70, options={"terrain": [_level(h) for h in heights]})
    for _ in range(6):
        _, _, te, tr, _ = venv.step(act)
        assert not (te.any() or tr.any())  # no autoreset in the comparison
    before = np.concatenate(nb.obs)
    nb.relevel(1, np.array([1]), [_level(0.35)])
    after = np.concatenate(nb.obs)
    assert np.array_equal(np.delete(before, 3, 0), np.delete(after, 3, 0)) and not np.array_equal(before[3], after[3])
    mask = np.arange(5) == 3
    o, _ = venv.reset(options={"terrain": [None, None, None, _level(0.35), None], "reset_mask": mask})
    assert np.array_equal(o[3], after[3])
    obs = run(4)
    for _ in range(4):
        o, *_ = venv.step(act)
    assert np.array_equal(o, obs)
    for i in (0, 1, 2, 4):
        o, *_ = [envs[i].step(act[i]) for _ in range(4)][-1]
        assert np.array_equal(o, obs[i]), i
    venv.close()
    for env in envs:
        env.close()
    with pytest.raises(ValueError, match="parts"):
        NativeBatch("HexRunTerrain-v2", 4, 0, 5)


def test_fast_trainer_on_the_ladder_is_deterministic(tiny_fast_run) -> None:
    pytest.importorskip("torch")
    cur = {"levels": [0.25, 0.55]}
    meta_a, a = tiny_fast_run("a", curriculum=cur)
    _, b = tiny_fast_run("b", curriculum=cur)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert meta_a["curriculum"]["levels"] == [0.25, 0.55] and meta_a["timesteps"] == 4 * 256
    _, flat = tiny_fast_run("flat", curriculum=None)
    assert not all(np.array_equal(a[k], flat[k]) for k in a)


def test_fast_trainer_evaluates_every_level(tmp_path) -> None:
    pytest.importorskip("torch")
    import csv

    from training import fast

    cfg = fast.load_config("terrain")
    cfg.update(total_timesteps=512, num_envs=16, n_steps=16, epochs=1, minibatches=2, progress_bar=False)
    cfg.update(hidden=[8, 8], curriculum={"levels": [0.25, 0.45]})
    cfg["eval"] = {"freq": 512, "episodes": 2}
    run = fast.train(cfg, tmp_path / "run")
    rows = list(csv.DictReader((run / "evaluations.csv").read_text().splitlines()))
    assert {"success", "success_0.25", "success_0.45", "survival"} <= set(rows[-1])
    prog = list(csv.DictReader((run / "progress.csv").read_text().splitlines()))
    assert "mean_step_height" in prog[-1] and (run / "best_policy.npz").exists()


def test_evaluate_ladder_json(capsys) -> None:
    from hexrun_gym.cli import main

    assert (
        main(["evaluate", "--pretrained", "terrain", "--ladder", "--episodes", "2", "--seed-base", "5", "--json"]) == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["task"] == "terrain" and [lv["max_step_height"] for lv in doc["levels"]] == list(TERRAIN.ladder)
    for lv in doc["levels"]:
        assert lv["env_id"] == "HexRunTerrain-v2" and lv["env_kwargs"] == TERRAIN.level_kwargs(lv["max_step_height"])
        assert set(lv["results"]) == {"paper_gait", "open_loop_best", "trained"}
        for m in lv["results"].values():
            for k in ("success", "survival", "mean_speed", "cost_of_transport"):
                assert len(m[k]["ci95"]) == 2 and m[k]["n"] <= 2
    # The seeds are seed_base + i: the same as evaluate() there.
    zero = evaluate(None, "HexRunTerrain-v2", 2, 5, doc["levels"][2]["env_kwargs"], success=TERRAIN.success)
    assert doc["levels"][2]["results"]["paper_gait"] == json.loads(json.dumps(zero["metrics"]))
    assert main(["evaluate", "--pretrained", "terrain", "--ladder", "--episodes", "1"]) == 0
    out = capsys.readouterr().out
    assert "| 0.45 | trained policy |" in out and "success (main)" in out
    # A one-line error, exit status 2 (the training package's parser exits, the wheel's returns 2).
    try:
        status = main(["evaluate", "--pretrained", "speed", "--ladder", "--episodes", "1"])
    except SystemExit as e:
        status = e.code  # type: ignore[assignment]
    assert status == 2 and "no ladder" in capsys.readouterr().err


def test_ladder_verdicts_and_plot(tmp_path) -> None:
    def m(lo: float, hi: float) -> dict[str, object]:
        return {"mean": (lo + hi) / 2, "ci95": [lo, hi], "n": 10}

    rep = {
        "episodes": 10,
        "main_metric": "success",
        "levels": [
            {"max_step_height": 0.35, "results": {"paper_gait": {"success": m(0.1, 0.2), "survival": m(0.2, 0.3)},
                                                  "open_loop_best": {"success": m(0.3, 0.5), "survival": m(0.3, 0.5)},
                                                  "trained": {"success": m(0.6, 0.7), "survival": m(0.7, 0.8)}}},
            {"max_step_height": 0.45, "results": {"paper_gait": {"success": m(0.1, 0.2), "survival": m(0.2, 0.3)},
                                                  "open_loop_best": {"success": m(0.3, 0.65), "survival": m(0.3, 0.5)},
                                                  "trained": {"success": m(0.6, 0.7), "survival": m(0.7, 0.8)}}},
        ],
    }  # fmt: skip
    v = pretrained.ladder_verdicts(rep)
    assert "above both baselines" in v[0] and "above paper_gait" in v[1]
    pytest.importorskip("matplotlib")
    assert pretrained.plot_ladder(rep, tmp_path / "l.png").stat().st_size > 1000
