"""Rendering: frames per decision at render_fps, shapes, identical pixels run to run, what is drawn
(at known pixels), rendered rollouts equal to unrendered ones, RecordVideo on a half-stride env,
videos' frame durations, the side-by-side comparison and the human mode's error."""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from ids import fixed_step

from hexrun_gym import _hexrun
from hexrun_gym.envs import LATEST_IDS
from hexrun_gym.envs import rendering as R
from hexrun_gym.envs.base import NUM_ACTIONS, OBS_SLICES
from hexrun_gym.eval import videos as V

FPS = 25.0


def half_stride(render_mode: str | None = "rgb_array_list", **kw: Any) -> gym.Env:
    return gym.make(
        "HexRunTerrain-v2",
        render_mode=render_mode,
        render_fps=FPS,
        width=kw.pop("width", 160),
        height=kw.pop("height", 120),
        **{"healthy_reward": 1.0, "max_episode_steps": 1000, **kw},
    )


def test_frames_per_decision_follow_render_fps() -> None:
    env = half_stride()
    _, info = env.reset(seed=3)
    first = env.render()
    assert isinstance(first, list) and len(first) == 1, "reset gives the start frame"
    assert env.metadata["render_fps"] == FPS
    total, t_prev = 1, float(info["time"])
    for _ in range(6):
        _, _, te, tr, info = env.step(np.zeros(env.action_space.shape, np.float32))
        frames = env.render()
        t = float(info["time"])
        # One frame at each k / fps passed in (t_prev, t].
        assert len(frames) == math.floor(t * FPS) - math.floor(t_prev * FPS)
        assert len(frames) > 10, "a half stride (~1 time unit) is many frames, not one"
        total += len(frames)
        t_prev = t
        assert env.render() == [], "frames since the last call"
        if te or tr:
            break
    assert total == math.floor(t_prev * FPS) + 1
    # A reset drops the frames not rendered and starts again.
    env.step(np.zeros(env.action_space.shape, np.float32))
    env.reset(seed=3)
    assert len(env.render()) == 1
    env.close()


def test_rgb_array_is_one_frame_per_decision() -> None:
    env = half_stride("rgb_array", width=200, height=100)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (100, 200, 3) and frame.dtype == np.uint8
    assert env.metadata["render_fps"] == round(1.0 / env.unwrapped.dt)
    env.close()
    fixed = gym.make(
        "HexRun-v2", **fixed_step("HexRun-v2", render_mode="rgb_array_list", render_fps=40, width=64, height=48)
    )
    fixed.reset(seed=0)
    fixed.render()
    fixed.step(np.zeros(NUM_ACTIONS, np.float32))
    frames = fixed.render()
    assert [f.shape for f in frames] == [(48, 64, 3)] * 2, "0.05 per step at 40 frames per time unit"
    from hexrun_gym.envs import HexRunEnv

    with pytest.raises(ValueError, match="render_mode"):
        HexRunEnv(render_mode="ansi")
    with pytest.raises(ValueError, match=r"width = 8: allowed \[16, 4096\]"):
        HexRunEnv(render_mode="rgb_array", width=8)
    with pytest.raises(ValueError, match="render_fps"):
        HexRunEnv(render_mode="rgb_array_list", render_fps=0.0)


def run_frames(seed: int, steps: int = 4) -> tuple[list[np.ndarray], list[Any]]:
    env = half_stride()
    obs, _ = env.reset(seed=seed)
    frames = list(env.render())
    trace = [obs]
    rng = np.random.default_rng(1)
    for _ in range(steps):
        obs, r, te, tr, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        frames += env.render()
        trace.append((obs, r, info["time"], info["x_position"]))
        if te or tr:
            break
    env.close()
    return frames, trace


def test_identical_pixels_run_to_run_and_the_rollout_unchanged() -> None:
    a, trace_a = run_frames(7)
    b, _ = run_frames(7)
    assert len(a) == len(b)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], a[-1]), "the runner moves"
    assert np.mean([np.abs(x.astype(int) - y.astype(int)).mean() for x, y in itertools.pairwise(a)]) > 0.5
    # The same rollout without rendering, bit for bit.
    env = gym.make("HexRunTerrain-v2", **fixed_step("HexRunTerrain-v2", decision="half_stride"))
    obs, _ = env.reset(seed=7)
    plain = [obs]
    rng = np.random.default_rng(1)
    for _ in range(len(trace_a) - 1):
        obs, r, _, _, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        plain.append((obs, r, info["time"], info["x_position"]))
    for x, y in zip(trace_a, plain):
        if isinstance(x, tuple):
            assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
        else:
            assert np.array_equal(x, y)


def colour_near(px: np.ndarray, name: str, tol: int = 10) -> bool:
    return bool(np.all(np.abs(px.astype(int) - np.array(R.COLOURS[name])) <= tol))


def test_stance_swing_ground_and_scan_points_are_drawn() -> None:
    env = gym.make(
        "HexRunTerrain-v2",
        **fixed_step("HexRunTerrain-v2", render_mode="rgb_array", width=480, height=480, reset_noise_scale=0.0),
    )
    env.reset(seed=1)
    core = env.unwrapped._core
    renderer = env.unwrapped._renderer._renderer
    for _ in range(8):  # into a step with stance and swing legs
        env.step(np.zeros(NUM_ACTIONS, np.float32))
    frame = env.render()
    d = core.render_data(-50.0, 50.0, 2)
    at = lambda x, z: frame[int(renderer.to_pixel(x, z)[1]), int(renderer.to_pixel(x, z)[0])]  # noqa: E731
    contacts = d["contacts"]
    hips, feet = d["hips"], d["feet"]

    def clear_of_other_legs(p: np.ndarray, i: int) -> bool:
        for j in range(6):
            if j == i:
                continue
            a, b = hips[j], feet[j]
            s = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            if np.hypot(*(a + s * (b - a) - p)) < 0.08:
                return False
        return True

    checked = {"stance": 0, "swing": 0}
    for i in range(6):
        colour = "left_tripod" if i < 3 else "right_tripod"
        hip, foot = hips[i], feet[i]
        # The lower, straight part of the spring, away from the other legs.
        pts = [p for p in (hip + (foot - hip) * s for s in np.linspace(0.78, 0.95, 40)) if clear_of_other_legs(p, i)]
        if len(pts) < 25:
            continue
        if contacts[i] != 0:
            assert colour_near(at(*foot), colour), f"stance foot {i}: a filled disc"
            assert all(colour_near(at(*p), colour, 60) for p in pts), f"stance leg {i} solid"
            checked["stance"] += 1
        else:
            sky = sum(colour_near(at(*p), "sky", 6) for p in pts)
            assert 0.1 * len(pts) <= sky <= 0.7 * len(pts), f"swing leg {i} dashed: {sky} of {len(pts)} are gaps"
            checked["swing"] += 1
    assert checked["stance"] >= 1 and checked["swing"] >= 1, checked
    x = float(d["body"][0])
    ground = lambda x: float(core.render_data(x, x, 2)["terrain_z"][0])  # noqa: E731
    for dx in (-1.2, 1.4):
        assert colour_near(at(x + dx, ground(x + dx) - 0.3), "ground", 3)
    assert colour_near(at(x + 1.9, float(d["body"][1]) + 0.3), "sky", 3)
    for s in (0.4, 1.0, 1.6):  # scan points at 0.2, 0.4, ... ahead
        assert colour_near(at(x + s, ground(x + s)), "scan", 12), f"scan point at +{s}"
    env.close()


def test_record_video_plays_a_half_stride_episode_at_real_speed(tmp_path: Path) -> None:
    pytest.importorskip("moviepy")
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

    def frames_and_fps(path: Path) -> tuple[int, float]:
        gen = imageio_ffmpeg.read_frames(str(path))
        meta = next(gen)
        gen.close()
        return imageio_ffmpeg.count_frames_and_secs(str(path))[0], float(meta["fps"])

    env = R.RecordVideo(half_stride(width=96, height=64, max_episode_steps=3), str(tmp_path / "v"), disable_logger=True)
    env.reset(seed=0)
    done, t = False, 0.0
    while not done:
        _, _, te, tr, info = env.step(np.zeros(env.action_space.shape, np.float32))
        done, t = te or tr, float(info["time"])
    env.close()
    (video,) = (tmp_path / "v").glob("*.mp4")
    n, fps = frames_and_fps(video)
    assert fps == FPS
    assert n == math.floor(t * FPS) + 1, "every frame of every half stride"
    # gymnasium's own RecordVideo works too, one frame per step.
    plain = gym.wrappers.RecordVideo(
        half_stride(width=96, height=64, max_episode_steps=3), str(tmp_path / "g"), disable_logger=True
    )
    plain.reset(seed=0)
    for _ in range(3):
        plain.step(np.zeros(plain.action_space.shape, np.float32))
    plain.close()
    assert frames_and_fps(next((tmp_path / "g").glob("*.mp4")))[0] == 4


def test_gif_frame_durations(tmp_path: Path) -> None:
    pytest.importorskip("imageio")
    Image = pytest.importorskip("PIL.Image")

    frames = [np.full((20, 30, 3), k * 20, np.uint8) for k in range(5)]
    path = R.write_video(frames, tmp_path / "a.gif", fps=25)
    with Image.open(path) as im:
        assert im.n_frames == 5
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
    assert durations == [40] * 5
    mp4 = R.write_video(np.stack(frames), tmp_path / "a.mp4", fps=25)
    assert mp4.stat().st_size > 0
    with pytest.raises(ValueError, match="suffix"):
        R.write_video(frames, tmp_path / "a.avi", fps=25)


class StandIn:
    """A stand-in for a trained policy (hexrun_gym.eval.pretrained's interface)."""

    env_id = "HexRunTerrain-v2"
    env_kwargs: ClassVar[dict[str, Any]] = {"max_episode_steps": 1000, "actions": ["frequency", "phi0"]}

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.array([0.3, -0.2], np.float32)


def test_side_by_side_on_the_same_terrain(tmp_path: Path) -> None:
    doc = {
        "task": "terrain",
        "env_id": "HexRunTerrain-v2",
        "env_kwargs": {"max_episode_steps": 1000},
        "actions": ["frequency"],
        "action": [-0.4],
    }
    path = tmp_path / "terrain.json"
    path.write_text(json.dumps(doc))
    notes: list[str] = []
    runners = V.standard_runners("terrain", open_loop=path, policy=StandIn(), notes=notes)
    assert [r.label for r in runners] == ["paper gait", "best open loop", "trained policy"]
    assert runners[0].env_kwargs == {"max_episode_steps": 1000}, "the paper gait in the others' env"
    frames = R.side_by_side(runners, seed=4, t_end=3.0, fps=10, width=160, height=100)
    assert len(frames) == 31 and frames[0].shape == (300, 160, 3)
    # At the start all three stand on the same seeded ground in the same state (the labels and
    # the overlay and the label under it aside): the pictures below them agree.
    top = [frames[0][k * 100 + 60 : (k + 1) * 100] for k in range(3)]
    assert np.array_equal(top[0], top[1]) and np.array_equal(top[0], top[2])
    # Later, the three policies run differently.
    last = [frames[-1][k * 100 : (k + 1) * 100] for k in range(3)]
    assert not np.array_equal(last[0], last[1]) and not np.array_equal(last[1], last[2])
    # A speed schedule is interpolated at the episode's target speed.
    sched = V.open_loop_runner(
        {
            "env_id": "HexRunSpeed-v4",
            "actions": ["frequency"],
            "schedule": {"target_speed": [0.6, 1.2], "action": [[-1.0], [1.0]]},
        }
    )
    assert sched.act is not None
    obs = np.zeros(OBS_SLICES["task"].start + 3)
    obs[OBS_SLICES["task"].start] = 0.9
    assert sched.act(obs, {"target_speed": 0.6})[0] == pytest.approx(0.0)


def test_render_command_writes_a_gif(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("imageio")
    from hexrun_gym.cli import main

    out = tmp_path / "x.gif"
    assert main(["render", "--out", str(out), "--time", "1", "--fps", "10", "--size", "64x48"]) == 0
    assert "wrote 11 frames" in capsys.readouterr().out
    assert out.stat().st_size > 0
    assert main(["render", "--time", "1"]) == 2, "--out is needed"


def test_human_mode_without_a_window_warns_once_and_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    # No display: construction warns once, saying why, and the env runs as an unrendered one.
    from hexrun_gym.envs.rendering import NoWindowWarning

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    plain = gym.make("HexRun-v2", **fixed_step("HexRun-v2"))
    with pytest.warns(NoWindowWarning, match="DISPLAY nor WAYLAND_DISPLAY") as caught:
        env = gym.make("HexRun-v2", **fixed_step("HexRun-v2", render_mode="human"))
        a = np.full(env.action_space.shape, 0.2, np.float32)
        assert data_equivalence(env.reset(seed=4), plain.reset(seed=4), exact=True)
        for _ in range(5):
            assert data_equivalence(env.step(a), plain.step(a), exact=True)
        assert env.render() is None
        env.close()
    assert len(caught) == 1
    pytest.importorskip("matplotlib")
    # A display but a backend that opens no windows (MPLBACKEND=Agg in the tests): the window
    # would open at the first render(), which warns once instead.
    monkeypatch.setenv("DISPLAY", ":99")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("HexRun-v2", **fixed_step("HexRun-v2", render_mode="human"))
    with pytest.warns(NoWindowWarning, match="backend is 'agg'") as caught:
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, np.float32))
        assert env.render() is None
    assert len(caught) == 1
    env.close()


def test_vector_env_members_render() -> None:
    from hexrun_gym.envs.vector import HexRunVectorEnv

    venv = HexRunVectorEnv(num_envs=2, render_mode="rgb_array", width=64, height=48)
    venv.reset(seed=0)
    a, b = venv.render()
    single = gym.make("HexRun-v2", **fixed_step("HexRun-v2", render_mode="rgb_array", width=64, height=48))
    single.reset(seed=0)
    assert np.array_equal(a, single.render()) and not np.array_equal(a, b)
    assert isinstance(_hexrun.RENDER_COLOURS["sky"], tuple)


@pytest.mark.parametrize("mode", ["rgb_array", "rgb_array_list"])
def test_gymnasium_render_checker(mode: str) -> None:
    from gymnasium.utils.passive_env_checker import env_render_passive_checker

    for env_id in LATEST_IDS:
        env = gym.make(env_id, **fixed_step(env_id, render_mode=mode, width=64, height=48)).unwrapped
        env.reset(seed=0)
        env_render_passive_checker(env)
        env.close()


def test_sb3_adapter_images() -> None:
    pytest.importorskip("stable_baselines3")
    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv

    venv = HexRunSB3VecEnv("HexRun-v2", **fixed_step("HexRun-v2", num_envs=2, seed=0))
    venv.reset()
    images = venv.get_images()
    assert len(images) == 2 and images[0] is not None and images[0].shape[2] == 3
    venv.close()


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run for a virtual display")
def test_human_mode_opens_a_window_on_a_display() -> None:
    pytest.importorskip("tkinter")
    pytest.importorskip("matplotlib")
    script = (
        "import gymnasium as gym, numpy as np, matplotlib.pyplot as plt, hexrun_gym\n"
        "env = gym.make('HexRun-v2', render_mode='human', render_fps=10, width=64, height=48)\n"
        "env.reset(seed=0)\n"
        "assert env.render() is None\n"
        "env.step(np.zeros(env.action_space.shape, np.float32))\n"
        "print('windows', len(plt.get_fignums()))\n"
        "env.close()\n"
        "print('after close', len(plt.get_fignums()))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "TkAgg"
    r = subprocess.run(
        ["xvfb-run", "-a", sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "windows 1" in r.stdout and "after close 0" in r.stdout
