"""Training experiments on Ray Tune: seeds × config overrides of a training task, one trial per
combination. Each trial is an ordinary run of ``training.train`` (SB3, the default) or
``training.fast`` writing its usual run directory, then scored on the held-out seeds by
``training.evaluate``; the experiment ends with a table of the trials' held-out results beside the
zero action (the paper's gait) on the same seeds.

    python -m training.tune --task terrain --seeds 1 2 3 --grid "ppo.learning_rate=[1e-4, 3e-4]"
    hexrun tune --task speed --trainer fast --seeds 1 2 --grid "lr=[1e-4, 3e-4]" --set total_timesteps=500000
    hexrun tune --task terrain --seeds 1 2 --address auto     # a running cluster (or RAY_ADDRESS)

Writes ``<out>/`` (default ``runs/tune-<task>-<timestamp>/``): one run directory per trial, named
``seed<k>[-<key>=<value>...]`` (the files of ``training.train`` or ``training.fast`` plus
``comparison.json``/``comparison.md``, the held-out evaluation), ``summary.md`` and
``summary.json`` (the table) and ``ray/`` (Tune's experiment state). Ray runs embedded on this
machine unless ``--address`` or ``RAY_ADDRESS`` names a cluster; then ``--out`` must be on storage
every node sees, and every node needs hexrun installed (the ``training`` package is shipped to the
workers with the job).
"""

from __future__ import annotations

import argparse
import copy
import datetime as _dt
import itertools
import json
import os
import signal
import sys
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from training.train import TEST_SEED_BASE, set_dotted, yaml_value

#: The trainers a trial can run: name → module of ``training``.
TRAINERS = {"sb3": "training.train", "fast": "training.fast"}


# ---- the trials ---------------------------------------------------------------------------------


def assignment(item: str, flag: str) -> tuple[str, Any]:
    """``KEY=VALUE`` → (key, value parsed by :func:`yaml_value`)."""
    if "=" not in item:
        raise ValueError(f"{flag} expects KEY=VALUE, got {item!r}")
    key, raw = item.split("=", 1)
    return key.strip(), yaml_value(raw)


def parse_grid(items: Sequence[str]) -> list[dict[str, Any]]:
    """``KEY=VALUES`` assignments (VALUES a YAML list, or one value) → their Cartesian product as
    a list of {key: value} (one empty dict without assignments)."""
    keys, values = [], []
    for item in items:
        key, v = assignment(item, "--grid")
        vals = v if isinstance(v, list) else [v]
        if not vals:
            raise ValueError(f"--grid {key}: no values")
        if key in keys:
            raise ValueError(f"--grid {key}: given twice")
        keys.append(key)
        values.append(vals)
    return [dict(zip(keys, combo)) for combo in itertools.product(*values)]


def _slug(overrides: Mapping[str, Any]) -> str:
    parts = []
    for k, v in overrides.items():
        val = json.dumps(v) if isinstance(v, (list, dict)) else str(v)
        parts.append(f"{k}={val}".replace("/", "_").replace(" ", ""))
    return "-".join(parts)


def base_config(trainer: str, task: str | None, config: str | None, sets: Sequence[str]) -> dict[str, Any]:
    """The trainer's configuration of ``task`` (or of the YAML file ``config``, SB3 only) with the
    ``--set`` assignments applied: what every trial starts from."""
    if trainer == "sb3":
        from training import train

        if task is None and config is None:
            raise ValueError("give --task or --config")
        cfg = train.load_config(task, config)
    elif trainer == "fast":
        from training import fast

        if config is not None:
            raise ValueError("--config goes with --trainer sb3 (the fast trainer reads configs/fast.yaml)")
        if task is None:
            raise ValueError("give --task")
        cfg = fast.load_config(task)
    else:
        raise ValueError(f"trainer {trainer!r}: allowed {sorted(TRAINERS)}")
    for s in sets:
        set_dotted(cfg, s)
    return cfg


def trial_specs(
    trainer: str,
    cfg: Mapping[str, Any],
    seeds: Sequence[int],
    grid: Sequence[Mapping[str, Any]],
    out: Path,
    episodes: int,
    seed_base: int = TEST_SEED_BASE,
    argv: Sequence[str] = (),
) -> list[dict[str, Any]]:
    """One spec per (seed, overrides): its name, run directory, resolved configuration and the
    trainer's command line that reproduces it (``argv``: the flags common to all trials)."""
    if not seeds:
        raise ValueError("--seeds: give at least one seed")
    if episodes < 1:
        raise ValueError(f"episodes = {episodes}: allowed >= 1")
    specs = []
    for overrides in grid:
        for seed in seeds:
            c = copy.deepcopy(dict(cfg))
            for k, v in overrides.items():
                set_dotted(c, f"{k}={json.dumps(v)}")
            c["seed"] = int(seed)
            c["progress_bar"] = False
            if trainer == "sb3":
                from training import train

                train.check_config(c)  # a trial that cannot train fails here, before Ray starts
            name = f"seed{seed}" + (f"-{_slug(overrides)}" if overrides else "")
            run_dir = str((out / name).resolve())
            sets = [f"--set={k}={json.dumps(v)}" for k, v in overrides.items()]
            specs.append(
                {
                    "name": name,
                    "trainer": trainer,
                    "seed": int(seed),
                    "overrides": dict(overrides),
                    "cfg": c,
                    "run_dir": run_dir,
                    "argv": [*argv, *sets, "--seed", str(seed), "--no-progress-bar", "--out", run_dir],
                    "episodes": int(episodes),
                    "seed_base": int(seed_base),
                }
            )
    names = [s["name"] for s in specs]
    if len(set(names)) != len(names):
        raise ValueError(f"trials with the same name (repeated seeds or grid values?): {names}")
    return specs


def env_of(spec: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """The env id and settings a trial trains and is scored on."""
    cfg = spec["cfg"]
    if spec["trainer"] == "sb3":
        return str(cfg["env_id"]), dict(cfg["env_kwargs"])
    from hexrun_gym.eval.tasks import get

    t = get(cfg["task"])
    return t.env_id, {**t.env_kwargs, **dict(cfg.get("env_kwargs") or {})}


def run_trial(spec: Mapping[str, Any], baseline: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Trains one trial into its run directory and scores it on the held-out seeds with
    ``training.evaluate`` (``baseline``: the zero action's evaluation on those seeds, if known).
    Returns the held-out metrics {name: {metric: {mean, low, high, n}}}."""
    from training import evaluate
    from training.train import summarize

    run_dir = Path(spec["run_dir"])
    episodes, seed_base = int(spec["episodes"]), int(spec["seed_base"])
    if spec["trainer"] == "sb3":
        from training import train

        train.train(spec["cfg"], run_dir)
        report = evaluate.compare(run_dir, episodes, seed_base=seed_base, baseline=baseline)
        return {"run_dir": str(run_dir), "results": report["results"]}

    from hexrun_gym.eval import pretrained
    from training import fast

    fast.train(spec["cfg"], run_dir)
    env_id, env_kwargs = env_of(spec)
    if baseline is None:
        baseline = evaluate.score(env_id, None, episodes, seed_base, env_kwargs, "open-loop gait")
    policy = pretrained.load_file(run_dir / "policy.npz")
    raw = {
        "open-loop gait (zero action)": dict(baseline),
        "trained fast PPO": evaluate.score(env_id, policy.act, episodes, seed_base, env_kwargs, "trained fast PPO"),
    }
    results = {k: summarize(v) for k, v in raw.items()}
    table = evaluate.markdown_table(results)
    seeds = f"{seed_base} + k, k < {episodes}"
    report = {"env_id": env_id, "env_kwargs": env_kwargs, "seeds": seeds, "results": results, "table": table}
    (run_dir / "comparison.json").write_text(json.dumps({**report, "evaluations": raw}, indent=2, default=float))
    (run_dir / "comparison.md").write_text(
        f"{env_id}, {episodes} held-out seeds ({seeds}), mean [95 % CI]\n\n{table}\n"
    )
    return {"run_dir": str(run_dir), "results": results}


def _tune_trial(config: dict[str, Any], specs: Sequence[Mapping[str, Any]], baselines: Mapping[str, Any]) -> None:
    """The Tune function trainable: one trial, its held-out metrics reported once."""
    from ray import tune

    spec = next(s for s in specs if s["name"] == config["trial"])
    # The run directory's config records the command: the trainer's own that reproduces the trial.
    sys.argv = [sys.argv[0], *spec["argv"]]
    out = run_trial(spec, baselines.get(spec["name"]))
    trained = next(v for k, v in out["results"].items() if k.startswith("trained"))
    flat = {f"{m}_mean": v["mean"] for m, v in trained.items()}
    tune.report({**flat, "heldout": out["results"], "run_dir": out["run_dir"]})


# ---- Ray ---------------------------------------------------------------------------------------


def ray_address(address: str | None) -> str:
    """``--address``, else ``RAY_ADDRESS``, else ``"local"``: a new Ray embedded in this process
    (not a cluster some other ``ray start`` left running on the machine)."""
    return address or os.environ.get("RAY_ADDRESS") or "local"


def init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Starts (or joins) Ray unless this process has already initialised it; returns whether it
    did. Embedded, ``num_cpus`` caps the trials' CPUs (default: all) and the workers import
    ``training`` from this checkout; on a cluster the package is shipped with the job."""
    import ray

    import training

    if ray.is_initialized():
        return False
    addr = ray_address(address)
    pkg = Path(training.__file__).resolve().parent
    kwargs: dict[str, Any] = {"address": addr, "include_dashboard": False}
    if addr == "local":
        path = os.pathsep.join(p for p in (str(pkg.parent), os.environ.get("PYTHONPATH")) if p)
        kwargs.update(num_cpus=num_cpus, runtime_env={"env_vars": {"PYTHONPATH": path}})
    elif num_cpus is not None:
        raise ValueError("--num-cpus applies to the embedded Ray only; a cluster has the CPUs it has")
    else:
        kwargs["runtime_env"] = {"py_modules": [str(pkg)]}
    ray.init(**kwargs)
    return True


def tune_trials(
    specs: Sequence[Mapping[str, Any]],
    out: Path,
    cpus_per_trial: float = 1.0,
    baselines: Mapping[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Runs the trials on Tune (Ray must be initialised); returns one row per trial: name, seed,
    overrides, run_dir, held-out results or the error."""
    from ray import tune

    if cpus_per_trial <= 0:
        raise ValueError(f"cpus_per_trial = {cpus_per_trial}: allowed > 0")
    trainable = tune.with_resources(
        tune.with_parameters(_tune_trial, specs=list(specs), baselines=dict(baselines or {})),
        {"cpu": cpus_per_trial},
    )
    tuner = tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search([s["name"] for s in specs])},
        tune_config=tune.TuneConfig(
            trial_name_creator=lambda t: str(t.config["trial"]),
            trial_dirname_creator=lambda t: str(t.config["trial"]),
        ),
        run_config=tune.RunConfig(name="ray", storage_path=str(out.resolve()), verbose=1),
    )
    # Tune leaves its own SIGINT/SIGUSR1 handlers installed after the run (Ctrl+C would then no
    # longer raise KeyboardInterrupt in this process): put the caller's back.
    signals = [sig for sig in (signal.SIGINT, getattr(signal, "SIGUSR1", None)) if sig is not None]
    main_thread = threading.current_thread() is threading.main_thread()
    saved = {sig: signal.getsignal(sig) for sig in signals} if main_thread else {}
    try:
        grid = tuner.fit()
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    by_name = {}
    # A ResultGrid is a sequence (len and indexing; it declares no __iter__).
    for r in (grid[i] for i in range(len(grid))):
        name = (r.config or {}).get("trial")
        by_name[name] = {"error": repr(r.error)} if r.error else dict(r.metrics or {})
    rows = []
    for s in specs:
        got = by_name.get(s["name"], {"error": "not run"})
        rows.append(
            {
                "name": s["name"],
                "seed": s["seed"],
                "overrides": s["overrides"],
                "run_dir": s["run_dir"],
                "results": got.get("heldout"),
                "error": got.get("error"),
            }
        )
    return rows


# ---- the summary -------------------------------------------------------------------------------


def summary_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """A markdown table: one line per trial (and the zero action first), the held-out metrics as
    mean [95 % CI] (``training.evaluate``'s format)."""
    from training.evaluate import METRICS, fmt

    ok = [r for r in rows if r.get("results")]
    metrics = [m for m in METRICS if ok and all(m in next(iter(r["results"].values())) for r in ok)]
    lines = [
        "| trial | seed | overrides | " + " | ".join(METRICS[m] for m in metrics) + " |",
        "|---|---|---|" + "---|" * len(metrics),
    ]
    zeros: list[tuple[str, Any]] = []  # (label, results): one per distinct env of the trials
    for r in ok:
        res = next(v for k, v in r["results"].items() if k.startswith("open-loop"))
        if all(res != z for _, z in zeros):
            zeros.append((_slug(r["overrides"]), res))
    for label, res in zeros:
        over = label if len(zeros) > 1 else "—"
        lines.append(f"| zero action (paper gait) | | {over} | " + " | ".join(fmt(m, res[m]) for m in metrics) + " |")
    for r in rows:
        over = _slug(r["overrides"]) or "—"
        if not r.get("results"):
            lines.append(f"| {r['name']} | {r['seed']} | {over} | failed: {r.get('error')} |")
            continue
        trained = next(v for k, v in r["results"].items() if k.startswith("trained"))
        lines.append(
            f"| {r['name']} | {r['seed']} | {over} | " + " | ".join(fmt(m, trained[m]) for m in metrics) + " |"
        )
    return "\n".join(lines)


# ---- the command ------------------------------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command-line flags of ``python -m training.tune`` (also ``hexrun tune``)."""
    from hexrun_gym.cli import positive_float, positive_int, seed_int
    from hexrun_gym.eval.tasks import TASKS

    p.add_argument("--trainer", choices=sorted(TRAINERS), default="sb3", help="training.train (sb3) or training.fast")
    p.add_argument("--task", choices=list(TASKS), help="the task's configuration")
    p.add_argument("--config", help="a YAML configuration of training.train (sb3 trainer)")
    p.add_argument("--seeds", type=seed_int, nargs="+", default=[1], help="training seeds (default 1)")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=[V1, V2]",
        help="a config entry to vary (YAML list), e.g. ppo.learning_rate=[1e-4,3e-4]; several --grid: all combinations",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a config entry fixed for every trial, e.g. total_timesteps=200000",
    )
    p.add_argument("--episodes", type=positive_int, default=100, help="held-out seeds per trial (default 100)")
    p.add_argument("--seed-base", type=seed_int, default=TEST_SEED_BASE, help="first held-out seed")
    p.add_argument("--out", help="experiment directory (default runs/tune-<task>-<timestamp>)")
    p.add_argument("--address", help="a Ray cluster (host:port or auto); default RAY_ADDRESS, else Ray embedded here")
    p.add_argument("--num-cpus", type=positive_int, help="embedded Ray: CPUs for the trials (default all)")
    p.add_argument("--cpus-per-trial", type=positive_float, default=1.0, help="CPUs each trial reserves (default 1)")


def run(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Builds the trials, runs them on Tune and writes ``summary.md``/``summary.json``."""
    from hexrun_gym.optional import require

    ray = require("ray", "hexrun tune")

    from training import evaluate

    cfg = base_config(args.trainer, args.task, args.config, args.set)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path(cfg.get("runs_dir", "runs")) / f"tune-{cfg['task']}-{stamp}"
    common = [*(["--task", args.task] if args.task else []), *(["--config", args.config] if args.config else [])]
    common += [f"--set={k}={json.dumps(v)}" for k, v in (assignment(s, "--set") for s in args.set)]
    grid = parse_grid(args.grid)
    specs = trial_specs(args.trainer, cfg, args.seeds, grid, out, args.episodes, args.seed_base, common)
    out.mkdir(parents=True, exist_ok=True)
    # The zero action's held-out evaluation, once per distinct env (a grid over env_kwargs changes it).
    by_env: dict[str, Any] = {}
    baselines = {}
    for s in specs:
        env_id, env_kwargs = env_of(s)
        key = json.dumps([env_id, env_kwargs], sort_keys=True, default=str)
        if key not in by_env:
            by_env[key] = evaluate.score(env_id, None, args.episodes, args.seed_base, env_kwargs, "open-loop gait")
        baselines[s["name"]] = by_env[key]
    print(f"{len(specs)} trials ({args.trainer}): " + ", ".join(s["name"] for s in specs) + f"; experiment dir {out}")
    started = init_ray(args.address, args.num_cpus)
    try:
        rows = tune_trials(specs, out, args.cpus_per_trial, baselines)
    finally:
        if started:
            ray.shutdown()
    table = summary_table(rows)
    env_id, _ = env_of(specs[0])
    head = f"{env_id}, {args.episodes} held-out seeds ({args.seed_base} + k), mean [95 % CI]"
    (out / "summary.md").write_text(f"{head}\n\n{table}\n")
    meta = {"command": " ".join([Path(sys.executable).name, "-m", "training.tune", *sys.argv[1:]]), "trials": rows}
    (out / "summary.json").write_text(json.dumps(meta, indent=1, default=float) + "\n")
    print(f"\n{head}\n\n{table}\n\nwritten {out / 'summary.md'}")
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m training.tune", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        rows = run(args)
    except ValueError as e:
        p.error(str(e))
    return 1 if any(r.get("error") for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
