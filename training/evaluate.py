"""Scores a trained policy against the zero-action baseline (the paper's open-loop gait) on the
same held-out seeds, with the evaluator of ``hexrun baseline`` (``hexrun_gym.eval.evaluate``).

    python -m training.evaluate runs/terrain-20250101-120000              # 100 held-out seeds
    python -m training.evaluate runs/terrain-... --episodes 100 --gif docs/terrain.gif

Prints a markdown table (mean and 95 % confidence interval of return, speed, cost of transport,
survival and episode length) and writes ``comparison.json`` and ``comparison.md`` into the run
directory (or ``--out``). ``--gif``/``--mp4`` renders one episode of the trained policy.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from training.train import TEST_SEED_BASE, load_run, policy_fn, summarize

#: Metrics of the comparison table (``hexrun_gym.eval.evaluate.METRICS``), in order, with their labels.
METRICS = {
    "return": "return",
    "mean_speed": "mean speed (÷√(g h0))",
    "cost_of_transport": "COT",
    "survival": "survival",
    "length": "episode length (steps)",
    "speed_error": "speed error, abs(v̄ − v*)",
    "tracking_error": "tracking error, mean abs(ẋ̄ − v*) per decision",
}


def score(
    env_id: str,
    policy: Callable[[np.ndarray], np.ndarray] | None,
    episodes: int,
    seed: int,
    env_kwargs: Mapping[str, Any] | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """The shared evaluator (``hexrun_gym.eval.evaluate.evaluate``, the code of ``hexrun baseline``) on
    episodes seeded ``seed + i``; ``policy`` None is the zero action."""
    from hexrun_gym.eval.evaluate import evaluate

    return evaluate(policy, env_id, episodes, seed, dict(env_kwargs or {}), name=name)


def fmt(metric: str, s: Mapping[str, float]) -> str:
    digits = {"return": 1, "length": 0, "survival": 2}.get(metric, 3)
    m, lo, hi = s["mean"], s["low"], s["high"]
    if not np.isfinite(m):
        return "—"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def markdown_table(results: Mapping[str, Mapping[str, Mapping[str, float]]]) -> str:
    """A markdown table: one row per metric, one column per policy (mean [95 % CI])."""
    names = list(results)
    lines = ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    keys = list(METRICS) + [k for k in results[names[0]] if k not in METRICS]
    for key in keys:
        if all(key in results[n] for n in names):
            label = METRICS.get(key, key.replace("_", " "))
            lines.append(f"| {label} | " + " | ".join(fmt(key, results[n][key]) for n in names) + " |")
    return "\n".join(lines)


def compare(
    run_dir: str | os.PathLike[str],
    episodes: int = 100,
    which: str = "model",
    out: str | os.PathLike[str] | None = None,
    seed_base: int = TEST_SEED_BASE,
    baseline: Mapping[str, Any] | None = None,
    env_overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Scores ``<run_dir>/<which>.zip`` and the zero action on the same held-out seeds; saves
    ``comparison.json`` and ``comparison.md`` in ``out`` (default: the run directory).
    ``baseline``: the zero action's evaluation on these seeds, if already computed;
    ``env_overrides``: env settings changed from the training ones (e.g. pushes off), for both."""
    model, vecnorm, meta = load_run(run_dir, which)
    cfg = meta["config"]
    cfg["env_kwargs"] = {**cfg["env_kwargs"], **dict(env_overrides or {})}
    trained = f"trained {cfg['algo'].upper()}"
    if baseline is None:
        baseline = score(cfg["env_id"], None, episodes, seed_base, cfg["env_kwargs"], "open-loop gait")
    raw = {
        "open-loop gait (zero action)": dict(baseline),
        trained: score(cfg["env_id"], policy_fn(model, vecnorm), episodes, seed_base, cfg["env_kwargs"], trained),
    }
    results = {k: summarize(v) for k, v in raw.items()}
    table = markdown_table(results)
    report = {
        "env_id": cfg["env_id"],
        "env_kwargs": cfg["env_kwargs"],
        "model": str(Path(run_dir) / f"{which}.zip"),
        "seeds": f"{seed_base} + k, k < {episodes}",
        "timesteps": meta.get("timesteps"),
        "wall_time_s": meta.get("wall_time_s"),
        "results": results,
        "table": table,
        "evaluations": raw,
    }
    out_dir = Path(out) if out else Path(run_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / "comparison.json", "w") as f:
        json.dump(report, f, indent=2, default=float)
    with open(out_dir / "comparison.md", "w") as f:
        f.write(f"{cfg['env_id']}, {episodes} held-out seeds ({report['seeds']}), mean [95 % CI]\n\n{table}\n")
    return report


def render_episode(
    run_dir: str | os.PathLike[str],
    path: str | os.PathLike[str],
    which: str = "model",
    seed: int = TEST_SEED_BASE,
    max_steps: int = 600,
    zero: bool = False,
    compare: bool = False,
    t_end: float = 30.0,
) -> Path:
    """Renders one episode of the policy (or of the zero action with ``zero``) to a GIF or an MP4
    (by the file's suffix), at ``hexrun_gym.envs.rendering.DEFAULT_RENDER_FPS`` frames per simulated
    time unit whatever the decision interval, up to ``t_end`` or ``max_steps`` decisions. With
    ``compare``, the paper gait and the best open-loop gait of the run's task (when shipped) run
    above the policy on the same seed."""
    from hexrun_gym.envs import rendering
    from hexrun_gym.eval import videos

    model, vecnorm, meta = load_run(run_dir, which)
    cfg = meta["config"]
    act = policy_fn(model, vecnorm)
    policy = rendering.Runner(
        "trained policy",
        cfg["env_id"],
        dict(cfg["env_kwargs"]),
        None if zero else (lambda obs, info: act(obs[None])[0]),
    )
    runners = [policy]
    if compare:
        task = cfg.get("task")
        runners = [rendering.Runner("paper gait", cfg["env_id"], dict(cfg["env_kwargs"]))]
        doc = videos._data_file("open_loop", f"{task}.json") if task else None
        if doc is not None:
            runners.append(videos.open_loop_runner(doc))
        runners.append(policy)
    fps = rendering.DEFAULT_RENDER_FPS
    height = 240 if len(runners) > 1 else 480
    rows = [rendering.episode_frames(r, seed, t_end, fps, 480, height, max_steps=max_steps) for r in runners]
    n = max(len(r) for r in rows)
    frames = [np.concatenate([r[min(k, len(r) - 1)] for r in rows], axis=0) for k in range(n)]
    try:
        return rendering.write_video(frames, path, fps)
    except RuntimeError as e:
        raise SystemExit(str(e)) from None


def _episode_frames(
    cfg: Mapping[str, Any],
    act: Callable[[np.ndarray], np.ndarray] | None,
    seed: int,
    times: Sequence[float],
    size: tuple[int, int],
) -> list[Any]:
    """Frames of one episode at the simulated times ``times`` (the last frame if it ends sooner)."""
    import gymnasium as gym

    import hexrun_gym  # noqa: F401  (registers the ids)

    env = gym.make(cfg["env_id"], render_mode="rgb_array", width=size[0], height=size[1], **cfg["env_kwargs"])
    obs, info = env.reset(seed=seed)
    zero_action = np.zeros(env.action_space.shape or (), np.float32)
    frames: list[Any] = []
    pending = list(times)
    t, done = float(info["time"]), False
    while pending:
        if t >= pending[0] or done:
            frames.append(env.render())
            pending.pop(0)
            continue
        obs, _, term, trunc, info = env.step(zero_action if act is None else act(obs[None])[0])
        t, done = float(info["time"]), bool(term or trunc)
    env.close()
    return frames


def render_strip(
    run_dir: str | os.PathLike[str],
    path: str | os.PathLike[str],
    seed: int,
    which: str = "model",
    frames: int = 6,
    t_end: float = 60.0,
    size: tuple[int, int] = (200, 170),
) -> Path:
    """A PNG of one seeded episode: the open-loop gait (top row) and the trained policy (bottom
    row) at ``frames`` equally spaced times up to ``t_end`` (a fallen body stays in its last pose)."""
    import imageio.v2 as imageio

    model, vecnorm, meta = load_run(run_dir, which)
    cfg = meta["config"]
    times = [t_end * (k + 1) / frames for k in range(frames)]
    rows = [
        np.concatenate(_episode_frames(cfg, a, seed, times, size), axis=1) for a in (None, policy_fn(model, vecnorm))
    ]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, np.concatenate(rows, axis=0))
    return path


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command-line flags of the evaluation (also used by ``hexrun evaluate``)."""
    from hexrun_gym.cli import positive_int, seed_int
    from hexrun_gym.eval.tasks import TASKS

    p.add_argument("run_dir", nargs="?", help="a run directory of training.train (or use --pretrained)")
    p.add_argument(
        "--pretrained",
        choices=list(TASKS),
        help="score the shipped policy of a task against the paper gait and the best open-loop gait",
    )
    p.add_argument("--json", action="store_true", help="with --pretrained: print one JSON object")
    p.add_argument(
        "--ladder", action="store_true", help="with --pretrained terrain: at every level of the terrain ladder"
    )
    p.add_argument(
        "--episodes", type=positive_int, default=None, help="held-out seeds (default 100; 500 with --pretrained)"
    )
    p.add_argument("--seed-base", type=seed_int, default=TEST_SEED_BASE)
    p.add_argument("--which", default="model", help="model (final) or best_model")
    p.add_argument("--out", help="where to write comparison.json/.md (default: the run directory)")
    p.add_argument("--gif", help="render one episode of the trained policy to this GIF")
    p.add_argument("--mp4", help="render one episode of the trained policy to this MP4")
    p.add_argument("--render-zero", action="store_true", help="render the zero action instead")
    p.add_argument(
        "--compare",
        action="store_true",
        help="--gif/--mp4: the paper gait and the best open-loop gait above the policy, same seed",
    )
    p.add_argument("--png", help="a PNG strip of one episode (seed --seed-base): gait above, policy below")
    p.add_argument(
        "--env-set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change an env setting for both policies, e.g. impulse_force=0 (use with --out)",
    )


def run_pretrained(task: str, episodes: int, seed_base: int, as_json: bool, ladder: bool = False) -> dict[str, Any]:
    """``--pretrained``: the paper gait, the best open-loop gait and the shipped policy on seeds
    ``seed_base + i`` (``hexrun_gym.eval.pretrained.report``), with ``ladder`` at every level."""
    from hexrun_gym.eval import pretrained

    return pretrained.report(task, episodes, seed_base, as_json, ladder)


#: The flags that act on a run directory (none of them applies to ``--pretrained``), by attribute.
_RUN_DIR_FLAGS = {
    "run_dir": "a run directory",
    "out": "--out",
    "gif": "--gif",
    "mp4": "--mp4",
    "png": "--png",
    "env_set": "--env-set",
    "render_zero": "--render-zero",
    "compare": "--compare",
}


def check_args(args: argparse.Namespace) -> None:
    """Refuses flags that the chosen mode would ignore (ValueError): run-directory flags with
    ``--pretrained``, ``--json`` without it, ``--which`` other than the default with it."""
    if args.pretrained:
        from hexrun_gym.cli.evaluate import check_ladder

        check_ladder(args.pretrained, args.ladder)
        given = [flag for attr, flag in _RUN_DIR_FLAGS.items() if getattr(args, attr, None)]
        if args.which != "model":
            given.append("--which")
        if given:
            raise ValueError(
                f"{', '.join(given)}: not with --pretrained (they act on a run directory, --pretrained on a shipped policy)"
            )
        return
    if args.run_dir is None:
        raise ValueError("give a run directory or --pretrained TASK")
    if args.json:
        raise ValueError("--json goes with --pretrained (a run directory's comparison is written to --out)")
    if args.ladder:
        raise ValueError("--ladder goes with --pretrained terrain")


def run(args: argparse.Namespace) -> None:
    check_args(args)
    if args.pretrained:
        run_pretrained(args.pretrained, args.episodes or 500, args.seed_base, args.json, args.ladder)
        return
    args.episodes = args.episodes or 100
    overrides: dict[str, Any] = {}
    for item in args.env_set:
        key, _, raw = item.partition("=")
        overrides[key.strip()] = yaml.safe_load(raw)
    report = compare(args.run_dir, args.episodes, args.which, args.out, args.seed_base, env_overrides=overrides)
    print(f"{report['env_id']}, {args.episodes} held-out seeds ({report['seeds']}), mean [95 % CI]\n")
    print(report["table"])
    if args.png:
        print("rendered", render_strip(args.run_dir, args.png, args.seed_base, args.which))
    for path in (args.gif, args.mp4):
        if path:
            print(
                "rendered",
                render_episode(
                    args.run_dir, path, args.which, args.seed_base, zero=args.render_zero, compare=args.compare
                ),
            )


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m training.evaluate", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        check_args(args)
    except ValueError as e:
        p.error(str(e))
    run(args)


if __name__ == "__main__":
    main()
