"""The training loop end to end: a few thousand PPO steps (and a few SAC steps) on the native
vector env, saving, loading, evaluation against the zero action, rendering. Whether it learned is
not checked here (that takes millions of steps; see docs/training.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("hexrun_gym.eval.evaluate")

from training import evaluate as ev
from training import train as tr


def _small(cfg: dict, algo: str = "ppo") -> dict:
    cfg["algo"] = algo
    cfg["num_envs"] = 4
    cfg["total_timesteps"] = 2048
    cfg["ppo"].update(n_steps=256, batch_size=256, n_epochs=2)
    cfg["sac"].update(learning_starts=256, buffer_size=10_000, batch_size=64, gradient_steps=1)
    cfg["eval"] = {"freq": 1024, "episodes": 2, "max_episode_steps": 50}
    cfg["checkpoint_freq"] = 1024
    cfg["progress_bar"] = False
    cfg["device"] = "cpu"
    return cfg


def test_train_save_load_evaluate(tmp_path):
    cfg = _small(tr.load_config("terrain"))
    run = tr.train(cfg, tmp_path / "run")
    for name in ("model.zip", "best_model.zip", "vecnormalize.pkl", "config.yaml", "evaluations.csv", "progress.csv"):
        assert (run / name).exists(), name
    assert list((run / "checkpoints").glob("model_*_steps.zip"))

    model, vecnorm, meta = tr.load_run(run)
    assert meta["timesteps"] >= 2048 and meta["seeds"]["train"] == cfg["seed"]
    assert vecnorm is not None and not vecnorm.training
    act = tr.policy_fn(model, vecnorm)
    obs = np.zeros((3, model.observation_space.shape[0]))
    a = act(obs)
    assert a.shape == (3, model.action_space.shape[0]) and np.all(np.abs(a) <= 1)

    report = ev.compare(run, episodes=3)
    data = json.loads((run / "comparison.json").read_text())
    assert set(data["results"]) == set(report["results"]) and len(report["results"]) == 2
    for summary in report["results"].values():
        assert 0.0 <= summary["survival"]["mean"] <= 1.0 and summary["return"]["n"] == 3
    assert "| survival |" in (run / "comparison.md").read_text()

    gif = ev.render_episode(run, tmp_path / "ep.gif", max_steps=6)
    assert gif.stat().st_size > 0
    from PIL import Image

    with Image.open(ev.render_episode(run, tmp_path / "cmp.gif", max_steps=3, compare=True, t_end=1.0)) as im:
        # The paper gait, the shipped open-loop gait of the task if any, the policy; 25 frames/s.
        assert im.size in ((480, 480), (480, 720)) and im.n_frames == 26 and im.info["duration"] == 40
    png = ev.render_strip(run, tmp_path / "ep.png", seed=1, frames=2, t_end=2.0, size=(64, 48))
    assert png.stat().st_size > 0


def test_sac_and_cli_flags(tmp_path):
    args = tr.build_parser().parse_args(
        [
            "--task",
            "efficient",
            "--algo",
            "sac",
            "--num-envs",
            "2",
            "--seed",
            "3",
            "--set",
            "sac.gamma=0.98",
            "--set",
            "policy_kwargs.net_arch=[32, 32]",
        ]
    )
    cfg = tr.config_from_args(args)
    assert cfg["algo"] == "sac" and cfg["seed"] == 3 and cfg["sac"]["gamma"] == 0.98
    cfg = _small(cfg, "sac")
    cfg["num_envs"] = 2
    cfg["total_timesteps"] = 512
    cfg["eval"]["freq"] = 0
    run = tr.train(cfg, tmp_path / "sac")
    _model, _vecnorm, meta = tr.load_run(run)
    assert meta["config"]["algo"] == "sac" and (run / "model.zip").exists()


def test_set_reads_exponent_numbers_as_floats() -> None:
    # PyYAML (YAML 1.1) reads 1e-4 as a string; every --set (training.train, training.fast,
    # hexrun tune and the trial commands it writes) goes through one parser that reads it as a float.
    cfg: dict = {}
    tr.set_dotted(cfg, "ppo.learning_rate=1e-4")
    tr.set_dotted(cfg, "env_kwargs.decision=half_stride")
    assert cfg == {"ppo": {"learning_rate": 1e-4}, "env_kwargs": {"decision": "half_stride"}}
