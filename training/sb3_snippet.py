"""The stable-baselines3 snippet of docs/integrations.md on the terrain id, SB3's defaults throughout, scored against the
paper gait on held-out seeds with the shared evaluator.

    python -m training.sb3_snippet --steps 500000 --episodes 200
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m training.sb3_snippet", description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="HexRunTerrain-v2")
    p.add_argument("--steps", type=int, default=500_000)
    p.add_argument("--episodes", type=int, default=200)
    args = p.parse_args(argv)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from hexrun_gym.envs.sb3 import HexRunSB3VecEnv
    from hexrun_gym.eval.evaluate import evaluate
    from hexrun_gym.eval.pretrained import TEST_SEED_BASE

    torch.set_num_threads(1)
    t = time.time()
    model = PPO("MlpPolicy", VecMonitor(HexRunSB3VecEnv(args.env, num_envs=16, seed=0)), device="cpu")
    model.learn(args.steps)
    print(f"trained {args.steps:,} steps in {time.time() - t:.0f} s")
    for name, pol in (("paper gait", None), ("SB3 PPO", lambda o: model.predict(o, deterministic=True)[0])):
        m = evaluate(pol, args.env, args.episodes, TEST_SEED_BASE)["metrics"]
        print(name, ", ".join(f"{k} {v['mean']:.3f} [{v['ci95'][0]:.3f}, {v['ci95'][1]:.3f}]" for k, v in m.items()))


if __name__ == "__main__":
    main()
