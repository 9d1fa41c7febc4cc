"""What the decision modes and time grids cost: RK4 steps and decisions per time unit of the zero
action on ``HexRunTerrain-v2`` (split streams, 20 seeds, 20 time units each or to a fall). The
counts are the engine's own (``work_counters``), the same on every machine.

    python docs/studies/decision_cost.py     # a few seconds
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import hexrun_gym  # noqa: F401  (registers the ids)


def main() -> None:
    for mode in ("fixed", "half_stride", "touchdown"):
        for grid in ("per_step", "control_dt"):
            steps = time = 0.0
            decisions = 0
            for seed in range(20):
                env = gym.make("HexRunTerrain-v2", decision=mode, time_grid=grid, streams="split").unwrapped
                env.reset(seed=seed)
                c0 = env._core.work_counters()["rk4_steps"]
                while env.sim_state.t < 20.0:
                    terminated = env.step(np.zeros(8))[2]
                    decisions += 1
                    if terminated:
                        break
                steps += env._core.work_counters()["rk4_steps"] - c0
                time += env.sim_state.t
            print(f"{mode} | {grid} | {steps / time:.2f} RK4 steps | {decisions / time:.2f} decisions per time unit")


if __name__ == "__main__":
    main()
