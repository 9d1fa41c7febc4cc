"""``hexrun bench --train``: training throughput, in env steps per second of wall time, of the
stable-baselines3 path (PPO with ``configs/terrain.yaml``: 32 envs, 128 steps × 32 per update,
10 epochs) and of the fast trainer (``training.fast``, ``configs/fast.yaml``: each update
overlapping the next rollout) on the terrain task, one after the other in the same run. Both train from scratch; periodic evaluations, checkpoints
and progress bars are off, so the figure is rollouts plus updates.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any


def run_train_bench(sb3_steps: int = 200_000, fast_steps: int = 1_000_000, as_json: bool = False) -> dict[str, Any]:
    """Measures both trainers; prints a table (or the JSON object) and returns the figures."""
    import yaml

    from training import fast
    from training import train as sb3

    with tempfile.TemporaryDirectory() as tmp:
        cfg = sb3.load_config("terrain")
        cfg.update(total_timesteps=int(sb3_steps), checkpoint_freq=0, progress_bar=False, device="cpu")
        cfg["eval"]["freq"] = 0
        t0, c0 = time.time(), time.process_time()
        run = sb3.train(cfg, Path(tmp) / "sb3")
        meta = yaml.safe_load((run / "config.yaml").read_text())
        sb3_rate = float(meta["timesteps"]) / float(meta["wall_time_s"])
        sb3_wall, sb3_cpu = time.time() - t0, time.process_time() - c0

        fcfg = fast.load_config("terrain")
        fcfg.update(total_timesteps=int(fast_steps), progress_bar=False)
        fcfg["eval"] = {"freq": 0, "episodes": 1}
        t0, c0 = time.time(), time.process_time()
        run = fast.train(fcfg, Path(tmp) / "fast")
        fmeta = json.loads((run / "config.json").read_text())
        fast_rate = float(fmeta["timesteps"]) / float(fmeta["wall_time_s"])
        fast_wall, fast_cpu = time.time() - t0, time.process_time() - c0
    out = {
        "sb3_steps_per_s": round(sb3_rate, 1),
        "fast_steps_per_s": round(fast_rate, 1),
        "speedup": round(fast_rate / sb3_rate, 2),
        # CPU time of the whole process (every thread) per env step, set-up included: what a
        # loaded machine changes least; the wall figures above need free cores.
        "sb3_cpu_us_per_step": round(1e6 * sb3_cpu / float(meta["timesteps"]), 1),
        "fast_cpu_us_per_step": round(1e6 * fast_cpu / float(fmeta["timesteps"]), 1),
        "sb3_timesteps": int(meta["timesteps"]),
        "fast_timesteps": int(fmeta["timesteps"]),
        "fast_env_wait_fraction": round(float(fmeta["env_wait_time_s"]) / float(fmeta["wall_time_s"]), 3),
        "fast_update_fraction": round(float(fmeta["update_time_s"]) / float(fmeta["wall_time_s"]), 3),
        # With overlap_update the update and the env run at once: the fractions then add up to more
        # than 1, and this one is the time the update waited for the next rollout.
        "fast_rollout_wait_fraction": round(float(fmeta["rollout_wait_time_s"]) / float(fmeta["wall_time_s"]), 3),
        "sb3_config": {k: cfg[k] for k in ("num_envs", "ppo")},
        "fast_config": {
            k: fcfg[k]
            for k in (
                "num_envs",
                "n_steps",
                "epochs",
                "minibatches",
                "hidden",
                "pipeline_parts",
                "overlap_update",
                "fused_adam",
                "switch_interval",
            )
        },
        "env_id": fmeta["env_id"],
        "wall_s": round(sb3_wall + fast_wall, 1),
    }
    if as_json:
        print(json.dumps(out))
    else:
        print(f"training throughput on {out['env_id']} (env steps per second of wall time, one run)")
        print(f"  stable-baselines3 PPO, terrain.yaml ({cfg['num_envs']} envs): {sb3_rate:>10,.0f}")
        print(
            f"  fast trainer ({fcfg['num_envs']} envs × {fcfg['n_steps']}):          {fast_rate:>10,.0f}"
            f"  ({out['speedup']:.1f}×; of its wall time waiting for the env {100 * out['fast_env_wait_fraction']:.0f} %, "
            f"update {100 * out['fast_update_fraction']:.0f} %, the update waiting for the next rollout "
            f"{100 * out['fast_rollout_wait_fraction']:.0f} %)"
        )
        print(
            f"  CPU per env step (all threads): SB3 {out['sb3_cpu_us_per_step']:.0f} us, "
            f"fast trainer {out['fast_cpu_us_per_step']:.0f} us"
        )
    return out
