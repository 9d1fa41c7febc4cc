"""``hexrun bench``: throughput figures of the envs (measured, not asserted).

Every env is built with ``gymnasium.make`` (so the wrappers it adds — PassiveEnvChecker,
OrderEnforcing, TimeLimit — are included) and stepped with random actions drawn beforehand, with
resets counted in. The native vector env is built with ``gymnasium.make_vec``.

Two settings: the fixed-step mode (``decision="fixed"``, ``control_dt = 0.05``, 1000 steps per
episode: :data:`hexrun_gym.envs.CONTROL_DT`) with a new action every step (steps/s), and the setting
the project trains in, the ids' own half-stride decisions (each step runs to the next apex; 1000
decisions per episode here) with random actions on the terrain task beside the flat env's zero action (µs per decision of
wall time and of process CPU time, all threads, and engine events and RK4 steps per decision), and
once with a busy pause before each vector step, as a policy's forward pass makes in training. On a
shared machine wall-clock figures are noisy; CPU time per decision is less so.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from hexrun_gym.cli import Runner, batch_size, command, positive_int
from hexrun_gym.envs import CONTROL_DT, SPEED_CONSTANT

#: The policy's time between vector steps in the paused case (a forward pass on a batch).
PAUSE_US = 500.0


def _single(env_id: str, steps: int, zero: bool = False, **kwargs: Any) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    shape = env.action_space.shape
    assert shape is not None
    rng = np.random.default_rng(0)
    n_act = min(steps, 100_000)
    acts = np.zeros((n_act, *shape), np.float32)
    if not zero:
        acts[:] = rng.uniform(-1.0, 1.0, acts.shape)
    step, reset = env.step, env.reset
    for k in range(200):  # warm-up (and the passive checker's first-step checks)
        _, _, te, tr, _ = step(acts[k % n_act])
        if te or tr:
            reset()
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, te, tr, _ = step(acts[k % n_act])
        if te or tr:
            reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def _batch_actions(num_envs: int, zero: bool) -> list[np.ndarray]:
    """Eight batches of random actions drawn beforehand (seed 0), all zero with ``zero``."""
    rng = np.random.default_rng(0)
    return [rng.uniform(-1.0, 1.0, (num_envs, 8)).astype(np.float32) * (not zero) for _ in range(8)]


def _vector(env_id: str, num_envs: int, env_steps: int, zero: bool = False) -> float:
    venv = gym.make_vec(env_id, num_envs=num_envs, **CONTROL_DT)
    venv.reset(seed=0)
    acts = _batch_actions(num_envs, zero)
    for k in range(5):
        venv.step(acts[k % 8])
    k_steps = max(10, env_steps // num_envs)
    t0 = time.perf_counter()
    for k in range(k_steps):
        venv.step(acts[k % 8])
    dt = time.perf_counter() - t0
    venv.close()
    return num_envs * k_steps / dt


def _decisions_single(env_id: str, decisions: int, zero: bool, **kwargs: Any) -> dict[str, float]:
    env = gym.make(env_id, max_episode_steps=1000, **kwargs)
    env.reset(seed=0)
    shape = env.action_space.shape
    assert shape is not None
    rng = np.random.default_rng(0)
    acts = np.zeros((min(decisions, 100_000), *shape), np.float32)
    if not zero:
        acts[:] = rng.uniform(-1.0, 1.0, acts.shape)
    n_act = len(acts)
    step, reset = env.step, env.reset
    for k in range(50):
        _, _, te, tr, _ = step(acts[k % n_act])
        if te or tr:
            reset()
    events = 0
    core = env.unwrapped._core  # type: ignore[attr-defined]
    rk4 = core.work_counters()["rk4_steps"]
    c0, t0 = time.process_time(), time.perf_counter()
    for k in range(decisions):
        _, _, te, tr, info = step(acts[k % n_act])
        events += info["num_events"]
        if te or tr:
            reset()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rk4 = core.work_counters()["rk4_steps"] - rk4
    env.close()
    return {
        "us_wall": wall / decisions * 1e6,
        "us_cpu": cpu / decisions * 1e6,
        "events": events / decisions,
        "rk4_steps": rk4 / decisions,
    }


def _decisions_vector(
    env_id: str, num_envs: int, decisions: int, zero: bool, pause_us: float = 0.0
) -> dict[str, float | None]:
    """With ``pause_us``, the loop keeps the calling thread busy that long before each step, as a
    policy's forward pass does in training (the batch's other threads fall asleep meanwhile), and
    times the steps alone (wall time; the CPU time would count the pauses)."""
    venv = gym.make_vec(env_id, num_envs=num_envs, max_episode_steps=1000)
    venv.reset(seed=0)
    acts = _batch_actions(num_envs, zero)
    for k in range(3):
        venv.step(acts[k % 8])
    k_steps = max(5, decisions // num_envs)
    events = 0.0
    core = venv.unwrapped._core  # type: ignore[attr-defined]
    rk4 = core.work_counters()["rk4_steps"]
    wall, c0, t0 = 0.0, time.process_time(), time.perf_counter()
    for k in range(k_steps):
        if pause_us:
            t = time.perf_counter()
            while time.perf_counter() - t < pause_us * 1e-6:
                pass
        t = time.perf_counter()
        _, _, _, _, info = venv.step(acts[k % 8])
        wall += time.perf_counter() - t
        events += float(np.sum(info["num_events"]))
    cpu = time.process_time() - c0
    if not pause_us:
        wall = time.perf_counter() - t0
    rk4 = core.work_counters()["rk4_steps"] - rk4
    venv.close()
    n = num_envs * k_steps
    return {
        "decisions_per_s": n / wall,
        "us_wall": wall / n * 1e6,
        "us_cpu": None if pause_us else cpu / n * 1e6,
        "events": events / n,
        "rk4_steps": rk4 / n,
    }


def run_bench(
    steps: int = 200_000,
    batches: Sequence[int] = (256, 1024, 4096),
    vec_steps: int = 2_000_000,
    *,
    mujoco: bool = True,
    as_json: bool = False,
    decisions: int = 20_000,
    decision_batches: Sequence[int] = (32, 1024),
) -> dict[str, Any]:
    """Measures and prints; returns the figures."""
    import hexrun_gym  # noqa: F401  (registers the ids)

    res: dict[str, Any] = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "single_env_steps": steps,
    }
    cheetah = None
    if mujoco:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cheetah = _single("HalfCheetah-v5", max(10_000, steps // 10))
        except Exception as e:  # mujoco missing or broken: report, don't fail
            res["halfcheetah_error"] = f"{type(e).__name__}: {e}"
    res["halfcheetah_v5_steps_per_s"] = cheetah
    res["hexrun_steps_per_s"] = _single("HexRun-v2", steps, **CONTROL_DT)
    res["hexrun_zero_action_steps_per_s"] = _single("HexRun-v2", steps, zero=True, **CONTROL_DT)
    res["hexrun_terrain_steps_per_s"] = _single("HexRunTerrain-v2", steps, **CONTROL_DT, healthy_reward=1.0)
    res["hexrun_speed_steps_per_s"] = _single(
        "HexRunSpeed-v4", steps, **{**SPEED_CONSTANT, **CONTROL_DT, "tracking": "speed"}
    )
    res["vector_env_steps_per_s"] = {str(n): _vector("HexRun-v2", n, vec_steps) for n in batches}
    # The open-loop gait: the feedforward pattern never changes, so no step re-evaluates it.
    n_max = str(max(batches))
    res["vector_env_zero_action_steps_per_s"] = {n_max: _vector("HexRun-v2", int(n_max), vec_steps, zero=True)}
    half: dict[str, Any] = {
        "HexRun-v2, zero action, single env": _decisions_single("HexRun-v2", decisions, zero=True),
        "HexRunTerrain-v2, random actions, single env": _decisions_single("HexRunTerrain-v2", decisions, zero=False),
    }
    for n in decision_batches:
        half[f"HexRunTerrain-v2, random actions, vector env N={n}"] = _decisions_vector(
            "HexRunTerrain-v2", n, 2 * decisions, zero=False
        )
    n_small = min(decision_batches)
    half[f"HexRunTerrain-v2, random actions, vector env N={n_small}, {PAUSE_US:.0f} us pauses"] = _decisions_vector(
        "HexRunTerrain-v2", n_small, decisions, zero=False, pause_us=PAUSE_US
    )
    n_big = max(decision_batches)
    half[f"HexRun-v2, zero action, vector env N={n_big}"] = _decisions_vector(
        "HexRun-v2", n_big, 2 * decisions, zero=True
    )
    res["half_stride_decisions"] = half
    if as_json:
        print(json.dumps(res, indent=2))
        return res
    print(f"hexrun bench ({res['machine']}); random actions, resets included, via gymnasium.make/make_vec")
    print("fixed steps (decision='fixed', control_dt = 0.05, 1000 steps per episode)")
    ratio = (lambda v: f"  ({v / cheetah:.1f}x HalfCheetah-v5)") if cheetah else (lambda v: "")
    if cheetah:
        print(f"  HalfCheetah-v5 (MuJoCo), single env   : {cheetah:>12,.0f} steps/s")
    else:
        print(f"  HalfCheetah-v5: not measured ({res.get('halfcheetah_error', 'skipped')})")
    for key, label in [
        ("hexrun_steps_per_s", "HexRun-v2, single env              "),
        ("hexrun_zero_action_steps_per_s", "HexRun-v2, single env, zero action "),
        ("hexrun_terrain_steps_per_s", "HexRunTerrain-v2, single env       "),
        ("hexrun_speed_steps_per_s", "HexRunSpeed-v4, single env         "),
    ]:
        v = res[key]
        print(f"  {label}: {v:>12,.0f} steps/s{ratio(v)}")
    for n, v in res["vector_env_steps_per_s"].items():
        print(f"  HexRun-v2, native vector env, N={n:<5}: {v:>12,.0f} env steps/s{ratio(v)}")
    for n, v in res["vector_env_zero_action_steps_per_s"].items():
        print(f"  HexRun-v2, vector env, zero action, N={n:<5}: {v:>12,.0f} env steps/s{ratio(v)}")
    print("half-stride decisions (the ids' setting, 1000 per episode); CPU = process time, all threads")
    for label, d in half.items():
        rate = f"{d['decisions_per_s']:>9,.0f} decisions/s, " if "decisions_per_s" in d else ""
        cpu = "     - us CPU" if d["us_cpu"] is None else f"{d['us_cpu']:6.1f} us CPU"
        print(
            f"  {label:<48}: {rate}{d['us_wall']:6.1f} us wall, {cpu} per decision, "
            f"{d['events']:.2f} events, {d['rk4_steps']:.2f} RK4 steps"
        )
    return res


@command("bench", help="throughput of the envs (beside Gymnasium's HalfCheetah-v5 if mujoco is installed)")
def _bench(p: argparse.ArgumentParser) -> Runner:
    p.add_argument("--steps", type=positive_int, default=200_000, help="single-env steps per measurement")
    p.add_argument("--batch", type=batch_size, nargs="*", default=[256, 1024, 4096], help="vector env batch sizes")
    p.add_argument("--vec-steps", type=positive_int, default=2_000_000, help="env steps per batch measurement")
    p.add_argument("--no-mujoco", action="store_true", help="skip HalfCheetah-v5")
    p.add_argument("--json", action="store_true", help="print JSON")

    def run(args: argparse.Namespace) -> int:
        run_bench(args.steps, args.batch, args.vec_steps, mujoco=not args.no_mujoco, as_json=args.json)
        return 0

    return run
