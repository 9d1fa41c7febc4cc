"""The terrain task's survival against the engine's step and event location: the paper gait and
the shipped best open-loop gait on ``HexRunTerrain-v2``, each setting paired (same episodes) with
the smallest step on the RK4 map. Prints one line per setting: survival, the paired difference
with its 95 % interval, and how many episodes end the other way.

    python docs/studies/terrain_step.py            # 2,000 episodes per setting (about 3 minutes)
    python docs/studies/terrain_step.py 500
"""

from __future__ import annotations

import math
import sys

import numpy as np

from hexrun_gym.eval import open_loop, pretrained
from hexrun_gym.eval.evaluate import evaluate

SETTINGS = [
    (0.003125, "rk4_map"),
    (0.003125, "dense_output"),
    (0.00625, "dense_output"),
    (0.0125, "dense_output"),
    (0.025, "dense_output"),
    (0.025, "rk4_map"),
    (0.05, "dense_output"),
    (0.05, "rk4_map"),
    (0.0625, "dense_output"),
    (0.1, "dense_output"),
]


def main(episodes: int) -> None:
    env_id = "HexRunTerrain-v2"
    for name, policy in (("paper gait", None), ("best open-loop gait", open_loop.load("terrain").act)):
        ref = None
        for h, events in SETTINGS:
            kw = {"h": h, "event_location": events}
            run = evaluate(policy, env_id, episodes, pretrained.TEST_SEED_BASE, kw)
            s = np.asarray(run["episodes_data"]["survived"], float)
            ref = s if ref is None else ref
            d = s - ref
            half = 1.96 * d.std(ddof=1) / math.sqrt(episodes)
            print(
                f"{name} | h = {h} {events} | survival {s.mean():.4f} | "
                f"vs h = {SETTINGS[0][0]} {SETTINGS[0][1]}: {d.mean():+.4f} ± {half:.4f} | {int((d != 0).sum())} differ",
                flush=True,
            )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
