"""``hexrun tune`` / ``training.tune``: the trials (seeds × overrides), their command lines, and
the Tune grid of docs/integrations.md on a real local Ray: two SB3 trials writing ``training.train`` run
directories, scored on held-out seeds by ``training.evaluate``, in a summary table."""

from __future__ import annotations

import json
import shlex
import signal
from pathlib import Path

import pytest
import yaml
from readme_snippets import readme_snippet

pytest.importorskip("stable_baselines3", reason="training needs the [sb3] extra")

from training import train, tune


def test_grid_is_the_product_of_the_values() -> None:
    g = tune.parse_grid(["ppo.learning_rate=[1e-4, 3e-4]", "env_kwargs.healthy_reward=[2, 3]", "num_envs=8"])
    assert len(g) == 4
    assert g[0] == {"ppo.learning_rate": 1e-4, "env_kwargs.healthy_reward": 2, "num_envs": 8}
    assert {(d["ppo.learning_rate"], d["env_kwargs.healthy_reward"]) for d in g} == {
        (1e-4, 2),
        (1e-4, 3),
        (3e-4, 2),
        (3e-4, 3),
    }
    assert tune.parse_grid([]) == [{}]
    # YAML 1.1 reads 1e-4 as a string; the grid reads it as the float it is.
    assert tune.yaml_value("[1e-4, 2E3, half_stride, 0.5]") == [1e-4, 2000.0, "half_stride", 0.5]
    for bad, msg in [(["lr"], "KEY=VALUE"), (["lr=[]"], "no values"), (["a=[1]", "a=[2]"], "twice")]:
        with pytest.raises(ValueError, match=msg):
            tune.parse_grid(bad)


def test_trials_are_seeds_times_overrides_and_their_commands_reproduce_them(tmp_path: Path) -> None:
    cfg = tune.base_config("sb3", "terrain", None, ["total_timesteps=1000", "ppo.learning_rate=1e-4"])
    assert cfg["ppo"]["learning_rate"] == 1e-4 and cfg["total_timesteps"] == 1000
    grid = tune.parse_grid(["ppo.n_epochs=[3, 4]"])
    argv = ["--task", "terrain", "--set=total_timesteps=1000", "--set=ppo.learning_rate=0.0001"]
    specs = tune.trial_specs("sb3", cfg, [1, 2, 3], grid, tmp_path, 5, argv=argv)
    assert [s["name"] for s in specs] == [f"seed{k}-ppo.n_epochs={n}" for n in (3, 4) for k in (1, 2, 3)]
    assert len({s["run_dir"] for s in specs}) == 6
    for s in specs:
        assert s["cfg"]["seed"] == s["seed"] and s["cfg"]["ppo"]["n_epochs"] == s["overrides"]["ppo.n_epochs"]
        # The trainer's command line of the trial gives exactly its configuration.
        again = train.config_from_args(train.build_parser().parse_args(s["argv"]))
        assert json.dumps(again, sort_keys=True) == json.dumps(s["cfg"], sort_keys=True)
    with pytest.raises(ValueError, match="same name"):
        tune.trial_specs("sb3", cfg, [1, 1], [{}], tmp_path, 5)
    with pytest.raises(ValueError, match="at least one seed"):
        tune.trial_specs("sb3", cfg, [], [{}], tmp_path, 5)
    with pytest.raises(ValueError, match="trainer"):
        tune.base_config("sb4", "terrain", None, [])
    fast = tune.base_config("fast", "speed", None, ["lr=1e-4"])
    assert fast["lr"] == 1e-4 and fast["task"] == "speed"
    assert tune.ray_address(None) in ("local", __import__("os").environ.get("RAY_ADDRESS"))
    assert tune.ray_address("10.0.0.1:6379") == "10.0.0.1:6379"


def test_readme_tune_grid_on_a_local_ray(ray_local: object, tmp_path: Path) -> None:
    pytest.importorskip("ray.tune", reason='the [ray] extra is not installed (pip install "hexrun[ray]")')
    words = shlex.split(readme_snippet("tune").replace("\\\n", " "))
    assert words[:2] == ["hexrun", "tune"]
    out = tmp_path / "exp"
    handler = signal.getsignal(signal.SIGINT)
    assert tune.main([*words[2:], "--out", str(out)]) == 0
    assert signal.getsignal(signal.SIGINT) is handler  # Ctrl+C raises KeyboardInterrupt again

    summary = json.loads((out / "summary.json").read_text())
    trials = summary["trials"]
    assert [t["name"] for t in trials] == ["seed1-ppo.learning_rate=0.0001", "seed1-ppo.learning_rate=0.0003"]
    table = (out / "summary.md").read_text()
    for t in trials:
        assert t["error"] is None and f"| {t['name']} |" in table
        run = Path(t["run_dir"])
        # The run directory of training.train, plus the held-out comparison of training.evaluate.
        for f in ("config.yaml", "model.zip", "vecnormalize.pkl", "progress.csv", "comparison.json", "comparison.md"):
            assert (run / f).is_file(), (run, f)
        meta = yaml.safe_load((run / "config.yaml").read_text())
        assert meta["config"]["seed"] == 1 and meta["timesteps"] >= 256
        assert meta["config"]["ppo"]["learning_rate"] == t["overrides"]["ppo.learning_rate"]
        assert meta["command"].split()[1:3] == ["-m", "training.train"] and f"--out {run}" in meta["command"]
        comp = json.loads((run / "comparison.json").read_text())
        assert comp["seeds"] == "1000000 + k, k < 4"
        trained = comp["results"]["trained PPO"]
        assert trained == t["results"]["trained PPO"] and trained["return"]["n"] == 4
    # Both trials are scored against the same zero-action evaluation, once in the table.
    zero = [t["results"]["open-loop gait (zero action)"] for t in trials]
    assert zero[0] == zero[1] and table.count("zero action (paper gait)") == 1
    assert (out / "ray").is_dir()  # Tune's experiment state


def test_a_fast_trainer_trial_writes_its_run_directory_and_held_out_comparison(tmp_path: Path) -> None:
    sets = ["total_timesteps=128", "num_envs=8", "n_steps=16", "eval.freq=0", "eval.episodes=2"]
    cfg = tune.base_config("fast", "efficient", None, sets)
    (spec,) = tune.trial_specs("fast", cfg, [3], [{}], tmp_path, 3)
    out = tune.run_trial(spec)  # what each Tune trial runs, here without Ray
    run = Path(out["run_dir"])
    assert run == tmp_path / "seed3"
    for f in ("config.json", "policy.npz", "progress.csv", "comparison.json", "comparison.md"):
        assert (run / f).is_file(), f
    assert json.loads((run / "config.json").read_text())["config"]["seed"] == 3
    comp = json.loads((run / "comparison.json").read_text())
    assert comp["seeds"] == "1000000 + k, k < 3" and comp["env_id"] == "HexRunSpeed-v4"
    assert set(out["results"]) == {"open-loop gait (zero action)", "trained fast PPO"}
    assert out["results"]["trained fast PPO"]["return"]["n"] == 3
    assert "| trial |" in tune.summary_table([{**spec, "results": out["results"], "error": None}])
