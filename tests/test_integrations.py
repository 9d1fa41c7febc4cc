"""hexrun with the RL libraries people bring: the snippets of docs/integrations.md run as
written (smoke size), and the conventions each library relies on (torchrl's specs, skrl's
transitions). Each test skips, saying which, where its library is not installed."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from ids import fixed_step
from readme_snippets import readme_snippet

import hexrun_gym  # noqa: F401  (registers the ids)

#: The snippets of this file's libraries and the modules each needs.
SNIPPETS = {
    "sb3": ["stable_baselines3"],
    "torchrl": ["torchrl"],
    "skrl": ["skrl"],
    "cleanrl": [],
}


def run_snippet(name: str, tmp_path: Path) -> str:
    """Runs the docs' snippet as a script of its own (AsyncVectorEnv and torchrl's workers
    start processes that import the script) and returns its output."""
    script = tmp_path / f"snippet_{name}.py"
    script.write_text(readme_snippet(name), encoding="utf-8")
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "ignore"}
    r = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=900, env=env
    )
    assert r.returncode == 0, f"snippet {name}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r.stdout


@pytest.mark.parametrize("name", sorted(SNIPPETS))
def test_readme_snippet_runs(name: str, tmp_path: Path) -> None:
    for module in SNIPPETS[name]:
        pytest.importorskip(module)
    out = run_snippet(name, tmp_path)
    if name == "sb3":
        assert "'termination_reason'" in out and "'x_velocity'" in out  # VecMonitor's info_keywords
    if name == "torchrl":
        assert "torch.Size([8, 100, 1])" in out
    if name == "cleanrl":
        runs = re.findall(r"^(\w+): (\d+) episodes", out, re.MULTILINE)
        assert [r[0] for r in runs] == ["SyncVectorEnv", "AsyncVectorEnv", "RecordEpisodeStatistics"], out
        assert all(int(r[1]) >= 4 for r in runs), out  # every member's episode ended and was recorded


def test_torchrl_specs_and_final_observations() -> None:
    pytest.importorskip("torchrl")
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    # torchrl refuses a NEXT_STEP vector env and takes SAME_STEP and DISABLED.
    with pytest.raises(RuntimeError, match="SAME_STEP or DISABLED"):
        GymWrapper(gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2)))
    check_env_specs(
        GymWrapper(
            gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2, autoreset_mode=AutoresetMode.DISABLED))
        )
    )
    kw = {"max_episode_steps": 30, "max_pitch": 0.15}  # pitch ≈ −0.12 at the apex: some falls
    env = GymWrapper(
        gym.make_vec(
            "HexRunTerrain-v2",
            **fixed_step("HexRunTerrain-v2", num_envs=4, autoreset_mode=AutoresetMode.SAME_STEP, **kw),
        )
    )
    check_env_specs(env)
    env.set_seed(0)
    td = env.rollout(150, break_when_any_done=False)
    done = td["next", "done"].squeeze(-1).numpy()
    assert done.sum() >= 4 and td["next", "terminated"].sum() >= 1  # time-outs and falls
    # The info terms are read (fixed shapes), and the next observation of an episode's last step
    # is its final observation, not the new episode's first; elsewhere it is the next step's.
    assert td["next", "x_velocity"].shape == (4, 150) and td["next", "contacts"].shape == (4, 150, 6)
    nxt, cur = td["next", "observation"].numpy(), td["observation"].numpy()
    same = np.all(nxt[:, :-1] == cur[:, 1:], axis=-1)
    np.testing.assert_array_equal(same, ~done[:, :-1])


def _skrl_rewards(mode: AutoresetMode) -> tuple[np.ndarray, np.ndarray]:
    """A skrl PPO run on the native batch: the rewards skrl stored and the episode ends it saw."""
    import torch
    from skrl.agents.torch.ppo import PPO, PPO_CFG
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.memories.torch import RandomMemory
    from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
    from skrl.trainers.torch import SequentialTrainer

    class Policy(GaussianMixin, Model):
        def __init__(self, obs_space: gym.Space, act_space: gym.Space) -> None:
            Model.__init__(self, observation_space=obs_space, action_space=act_space, device="cpu")
            GaussianMixin.__init__(self, clip_actions=True, role="policy")
            self.net = torch.nn.Linear(self.num_observations, self.num_actions)
            self.log_std = torch.nn.Parameter(torch.zeros(self.num_actions))

        def compute(self, inputs: dict, role: str = "") -> tuple:
            return self.net(inputs["observations"]), {"log_std": self.log_std}

    class Value(DeterministicMixin, Model):
        def __init__(self, obs_space: gym.Space, act_space: gym.Space) -> None:
            Model.__init__(self, observation_space=obs_space, action_space=act_space, device="cpu")
            DeterministicMixin.__init__(self, role="value")
            self.net = torch.nn.Linear(self.num_observations, 1)

        def compute(self, inputs: dict, role: str = "") -> tuple:
            return self.net(inputs["observations"]), {}

    steps, n = 64, 4
    env = wrap_env(
        gym.make_vec("HexRun-v2", **fixed_step("HexRun-v2", num_envs=n, max_episode_steps=10, autoreset_mode=mode)),
        wrapper="gymnasium",
    )
    memory = RandomMemory(memory_size=steps, num_envs=n, device="cpu")
    agent = PPO(
        models={
            "policy": Policy(env.observation_space, env.action_space),
            "value": Value(env.observation_space, env.action_space),
        },
        memory=memory,
        observation_space=env.observation_space,
        action_space=env.action_space,
        device="cpu",
        cfg=PPO_CFG(rollouts=steps, learning_epochs=1, mini_batches=1),
    )
    cfg = {"timesteps": steps, "headless": True, "disable_progressbar": True, "close_environment_at_exit": False}
    SequentialTrainer(env=env, agents=agent, cfg=cfg).train()
    rewards = memory.get_tensor_by_name("rewards").squeeze(-1).numpy()
    ends = (memory.get_tensor_by_name("terminated") | memory.get_tensor_by_name("truncated")).squeeze(-1).numpy()
    env.close()
    return rewards, ends


def test_skrl_stores_no_junk_transitions_in_same_step_mode() -> None:
    pytest.importorskip("skrl")
    # Every real step earns the healthy reward (1) and so is never exactly 0; the NEXT_STEP reset
    # step returns reward 0: skrl stores it as a transition from the last state to the new start.
    rewards, ends = _skrl_rewards(AutoresetMode.NEXT_STEP)
    junk = rewards == 0.0
    assert ends.sum() >= 4
    np.testing.assert_array_equal(junk[1:], ends[:-1])  # one junk transition right after each end
    rewards, ends = _skrl_rewards(AutoresetMode.SAME_STEP)
    assert ends.sum() >= 4 and not (rewards == 0.0).any()


def test_skrl_auto_wrapper_recognises_every_env_class() -> None:
    # skrl's wrap_env(env) (wrapper "auto") reads the kind of env from its class's direct bases
    # only: every vector env class and every env class must name Gymnasium's among them.
    pytest.importorskip("skrl")
    from skrl.envs.wrappers.torch import wrap_env
    from skrl.envs.wrappers.torch.gymnasium_envs import GymnasiumWrapper

    from hexrun_gym.envs import LATEST_IDS

    for env_id in LATEST_IDS:
        for env in (
            gym.make_vec(env_id, num_envs=2, autoreset_mode=AutoresetMode.SAME_STEP),
            gym.make(env_id),
            gym.make(env_id).unwrapped,
        ):
            wrapped = wrap_env(env, verbose=False)
            assert isinstance(wrapped, GymnasiumWrapper), f"{env_id}: {type(env).__name__}"
            wrapped.reset()
            env.close()


#: Keys of a client's own protocol, not of a step's info: Gymnasium's vector masks (``_key``) and
#: same-step finals, SB3's terminal observation and time-out flag; and termination_reason, which
#: comes with falls (checked apart).
_PROTOCOL_KEYS = {"final_obs", "final_info", "terminal_observation", "TimeLimit.truncated", "termination_reason"}


def _keys(info: dict) -> set[str]:
    return {k for k in info if not k.startswith("_") and k not in _PROTOCOL_KEYS}


@pytest.mark.parametrize("info_events", [False, True])
def test_info_keys_are_the_same_in_single_vector_and_sb3_envs_every_step(env_id: str, info_events: bool) -> None:
    # Short episodes with falls and time-outs: every step and reset of the single env, the vector
    # env in each autoreset mode and the SB3 adapter has the same info keys (the final infos
    # too); termination_reason comes with a fall (in the SB3 adapter with every episode end, ""
    # at a time-out, as VecMonitor(info_keywords=...) needs).
    n, steps = 3, 40
    kw = {"max_episode_steps": 8, "max_pitch": 0.4, "info_events": info_events}  # falls and time-outs
    single = gym.make(env_id, **kw)
    _, info = single.reset(seed=0)
    keys = _keys(info)
    assert {"duration", "episode_step", "contacts"} <= keys and "termination_reason" not in info
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (n, *single.action_space.shape)).astype(np.float32) for _ in range(steps)]
    ends = falls = 0
    for k in range(steps):
        *_, te, tr, info = single.step(actions[k][0])
        assert _keys(info) == keys and ("termination_reason" in info) == te, f"single env, step {k}"
        if te or tr:
            ends, falls = ends + 1, falls + int(te)
            assert _keys(single.reset()[1]) == keys
    assert ends > falls >= 1, (ends, falls)  # time-outs and falls
    for mode in AutoresetMode:
        venv = gym.make_vec(env_id, **{**kw, "num_envs": n, "autoreset_mode": mode})
        _, info = venv.reset(seed=0)
        assert _keys(info) == keys, f"{mode} reset"
        for k in range(steps):
            *_, te, tr, info = venv.step(actions[k])
            assert _keys(info) == keys, f"{mode}, step {k}"
            last = info.get("final_info", info)  # SAME_STEP: the ended episodes' last info
            assert _keys(last) == keys, f"{mode}, step {k}: final_info"
            assert ("termination_reason" in last) == te.any(), f"{mode}, step {k}"
            if te.any():
                np.testing.assert_array_equal(last["_termination_reason"], te)
            if mode == AutoresetMode.DISABLED and (te | tr).any():
                assert _keys(venv.reset(options={"reset_mask": te | tr})[1]) == keys
        venv.close()
    if importlib.util.find_spec("stable_baselines3") is None:
        return
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    if info_events:
        # The SB3 adapter has no events (its same-step reset clears them): it says so.
        with pytest.raises(ValueError, match="info_events = True: not available in the SB3 adapter"):
            HexRunSB3VecEnv(env_id, num_envs=n, seed=0, **kw)
        return
    sb3 = HexRunSB3VecEnv(env_id, num_envs=n, seed=0, **kw)
    sb3.reset()
    for k in range(steps):
        *_, dones, infos = sb3.step(actions[k])
        for i, d in zip(infos, dones):
            assert _keys(i) == keys and ("termination_reason" in i) == d, f"SB3 adapter, step {k}"


def test_cleanrl_example_runs_and_handles_the_autoreset() -> None:
    # examples/cleanrl_ppo.py as a file, a few thousand steps: it logs every episode (NEXT_STEP
    # fills no final_info) and masks one reset step per episode end out of the loss.
    pytest.importorskip("torch")
    script = Path(__file__).resolve().parents[1] / "examples" / "cleanrl_ppo.py"
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    args = ["--total-timesteps", "2048", "--num-envs", "4", "--num-steps", "128", "--update-epochs", "2"]
    r = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, timeout=900, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    rows = re.findall(
        r"^iteration (\d+)/4: .* masked_resets=(\d+) episodes=(\d+) mean_return=(\S+) max_length=(\d+)", r.stdout, re.M
    )
    assert [int(x[0]) for x in rows] == [1, 2, 3, 4], r.stdout
    episodes = sum(int(x[2]) for x in rows)
    masked = sum(int(x[1]) for x in rows)
    # 50-decision episodes: 4 members x 512 steps end at least 40 episodes (falls end them sooner).
    assert episodes >= 40 and all(int(x[4]) <= 50 for x in rows), r.stdout
    # One masked reset step follows each end, but for ends in the very last step.
    assert episodes - 4 <= masked <= episodes, r.stdout
    assert all(np.isfinite(float(x[3])) for x in rows), r.stdout
