"""A hand-written feedback rule on the terrain ladder, scored against its base (the zero action, the
paper gait; or with ``--base tuned`` the constant gait tuned at that level) at one level on
training seeds (docs/training.md, "What did not work").

From the height scan 0.4–1.2 h0 ahead (observation 21–30), the largest rise r and drop d: the rule
adds g_l·(r + d/2)/0.45 to the three Δl0 and −g_f·(r − d)/0.45 to the frequency, at every decision
of the task (each touchdown and apex).

    python examples/ladder_feedback_rule.py --level 0.45 --episodes 200
    python examples/ladder_feedback_rule.py --level 0.55 --episodes 200 --base tuned
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np

from hexrun_gym.eval import open_loop
from hexrun_gym.eval.evaluate import evaluate
from hexrun_gym.eval.tasks import TASKS

#: Scan points 0.4 … 1.2 h0 ahead (of 0.2, 0.4, …, 2.0).
NEAR = [1, 2, 3, 4, 5]
#: The gain pairs (g_l, g_f) tried.
GAINS = [(gl, gf) for gl in (0.0, 0.5, 1.0) for gf in (0.0, 0.5, 1.0)]
GAINS += [(gl, gf) for gl in (-1.0, -0.5, 0.0) for gf in (-1.0, -0.5)]
GAINS += [(0.0, -1.5), (0.25, -1.0), (0.5, -1.0), (0.5, -0.5), (0.5, -1.5), (0.75, -1.0)]


def rule(gain_l: float, gain_f: float, base: np.ndarray | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """The rule's policy on top of the constant action ``base`` (None: the zero action)."""

    def act(obs: np.ndarray) -> np.ndarray:
        ahead = obs[21:31][NEAR]
        rise, drop = max(0.0, float(ahead.max())), min(0.0, float(ahead.min()))
        a = np.zeros(8, np.float32) if base is None else np.array(base, np.float32)
        a[2:5] += gain_l * (rise + 0.5 * drop) / 0.45
        a[0] += -gain_f * (rise - drop) / 0.45
        return np.clip(a, -1.0, 1.0)

    return act


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--level", type=float, default=0.45)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=4_000_000, help="training seeds (not the held-out ones)")
    p.add_argument("--base", choices=("zero", "tuned"), default="zero", help="the constant action under the rule")
    args = p.parse_args()
    task = TASKS["terrain"]
    kw = task.level_kwargs(args.level)
    base = None
    if args.base == "tuned":
        base = np.asarray(open_loop.load_level("terrain", args.level).doc["action"], np.float32)
    for gl, gf in GAINS:
        m = evaluate(rule(gl, gf, base), task.env_id, args.episodes, args.seed, kw, success=task.success)["metrics"]
        print(
            f"g_l {gl:+.1f} g_f {gf:+.1f}: success {m['success']['mean']:.3f}, survival {m['survival']['mean']:.3f}, "
            f"speed {m['mean_speed']['mean']:.2f}"
        )


if __name__ == "__main__":
    main()
