"""The best open-loop gait: a constant action (the feedforward pattern held for the whole episode)
tuned per task by CMA-ES on training seeds, and the policy that plays it back.

The paper's gait (the zero action) is one open-loop gait among many; a learned policy has to beat
the best of them to show that feedback helps. ``hexrun baseline --optimize TASK`` searches the
action box (all eight components, or ``--actions`` a subset, the others held at zero) with CMA-ES
(the ``cma`` package) and writes the result as JSON (``hexrun_gym/data/open_loop/<task>.json``
ships the three tasks' results)::

    {"task": "terrain", "env_id": "HexRunTerrain-v2", "env_kwargs": {},
     "actions": ["frequency", ...], "action": [0.12, ...], ...}

The terrain task's ladder has one result per level, each tuned at that level's step height
(``hexrun baseline --optimize terrain --ladder``; shipped in ``hexrun_gym/data/open_loop/ladder/``,
read by :func:`load_level`). Every search starts from the zero action and re-scores it among its
finalists: the answer is never worse than the paper gait on the validation seeds.

For the speed task the open-loop answer is a schedule: the best constant action for each target
speed of a grid, ``{"schedule": {"target_speed": [...], "action": [[...], ...]}}``, interpolated
linearly in the target speed (read from the observation: still blind to the state).

Candidates are scored in one native batch (population × seeds members); each generation draws
fresh training seeds (``SEED_BASE + ...``, disjoint from the held-out test seeds 1,000,000 + i
and the training runs' seeds), and the final answer is the best of the CMA mean and the best
candidates re-scored on ``VALIDATION_SEEDS`` more training seeds. The result file is written after
every generation with the optimizer's state beside it (``<out>.cma.pkl``); running the same
command again resumes until the budget is spent.
"""

from __future__ import annotations

import json
import math
import pickle
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexrun_gym.eval.tasks import TASKS, Task

#: The result file's schema.
SCHEMA = "hexrun.open_loop/1"
#: Training seeds of the optimizer: generation g, seed k (< 1000) is SEED_BASE + g * 1000 + k.
SEED_BASE = 2_000_000
#: Seeds of the final re-scoring of the candidates (also training seeds).
VALIDATION_BASE = 3_000_000
#: Where the shipped results are.
DATA_DIR = Path(__file__).resolve().parents[1] / "data" / "open_loop"
#: The shipped results of the ladder levels (:func:`level_path`).
LADDER_DIR = DATA_DIR / "ladder"
#: Target speeds of the speed task's schedule (the task's range 0.6–1.2, every 0.05).
SPEED_GRID = tuple(round(0.6 + 0.05 * k, 4) for k in range(13))
#: Efficient task: the speed window around the target within which only the COT counts.
SPEED_TOLERANCE = 0.005

# ---- scoring constant actions in one batch --------------------------------------------------------


def rollout_batch(
    env_id: str, env_kwargs: Mapping[str, Any], actions: np.ndarray, seeds: Sequence[int]
) -> dict[str, np.ndarray]:
    """The first episode of every (action, seed) pair, all in one native batch: ``actions`` (P, A)
    held constant, ``seeds`` (S,). Returns :func:`hexrun_gym.eval.evaluate.batch_rollout`'s arrays
    reshaped to (P, S)."""
    from hexrun_gym.eval.evaluate import batch_rollout

    actions = np.asarray(actions, dtype=np.float32)
    p, s = actions.shape[0], len(seeds)
    batch = np.repeat(actions, s, axis=0)
    res = batch_rollout(lambda obs: batch, env_id, [int(x) for _ in range(p) for x in seeds], env_kwargs)
    return {k: v.reshape(p, s) for k, v in res.items()}


def objective(task: Task, r: Mapping[str, np.ndarray], max_steps: int, target: float | None = None) -> np.ndarray:
    """The loss (lower is better) of each row of a :func:`rollout_batch` result for ``task``:

    - success (terrain): −(success rate), the task's main metric (survived at a mean speed >= the
      task's ``min_speed``); ties are broken by the partial credit of survived episodes below
      that speed, mean(survived · min(v / min_speed, 1)), weighted 0.5 / seeds so that it never
      outweighs one more success (CMA-ES ranks candidates: only the order counts). Survival
      alone is a degenerate target (a gait that hops in place: survival 0.98 at speed 0.13) and
      the return one that falls more than the paper gait (it runs at 1.7);
    - survival: −(mean return), the task's reward;
    - cost_of_transport (efficient): the mean COT, plus 5 per unit of mean speed outside
      ±:data:`SPEED_TOLERANCE` of the target and 10 per fall rate;
    - speed_error, tracking_error (one target of the speed schedule, held for the episode): the
      mean speed error (tracking: the mean of the decisions' speed errors, the start's transient
      included) plus 10 per fall rate and 0.001·COT (among equally accurate gaits the cheaper).
    """
    surv = r["survived"].mean(axis=1)
    fall = 1.0 - surv
    if task.metric == "success":
        assert task.min_speed is not None
        n_seeds = r["survived"].shape[1]
        rate = task.success(r["survived"], r["mean_speed"]).mean(axis=1)
        credit = (r["survived"] * np.clip(np.nan_to_num(r["mean_speed"]) / task.min_speed, 0.0, 1.0)).mean(axis=1)
        return -(rate + 0.5 / n_seeds * credit)
    if task.metric == "survival":
        return -r["return"].mean(axis=1)
    cot = np.nan_to_num(
        np.nanmean(np.where(np.isfinite(r["cost_of_transport"]), r["cost_of_transport"], np.nan), axis=1), nan=10.0
    )
    if task.metric == "cost_of_transport":
        assert target is not None
        off = np.maximum(np.abs(r["mean_speed"].mean(axis=1) - target) - SPEED_TOLERANCE, 0.0)
        return cot + 5.0 * off + 10.0 * fall
    if task.metric in ("speed_error", "tracking_error"):
        return r[task.metric].mean(axis=1) + 10.0 * fall + 0.001 * cot
    raise ValueError(f"task {task.name}: no open-loop objective for metric {task.metric!r}")


# ---- CMA-ES ---------------------------------------------------------------------------------------


def _env_info(env_id: str, env_kwargs: Mapping[str, Any]) -> tuple[list[str], int]:
    import gymnasium as gym

    import hexrun_gym  # noqa: F401

    env = gym.make(env_id, **dict(env_kwargs))
    try:
        names = list(env.unwrapped.action_names)  # type: ignore[attr-defined]
        steps = env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 1000
    finally:
        env.close()
    return names, int(env_kwargs.get("max_episode_steps", steps))


@dataclass(frozen=True)
class _SearchSpace:
    """The components CMA-ES searches (``idx`` into the full action of ``names``); the others are
    held at ``full0`` (the start ``x0``, or zero)."""

    names: list[str]
    idx: list[int]
    full0: np.ndarray

    @staticmethod
    def of(names: list[str], subset: Sequence[str] | None, x0: Sequence[float] | None) -> _SearchSpace:
        chosen = list(names) if not subset else list(subset)
        unknown = [a for a in chosen if a not in names]
        if unknown:
            raise ValueError(f"actions {unknown}: allowed {names}")
        if len(set(chosen)) < 2:
            raise ValueError(f"actions {chosen}: allowed 2 or more distinct components (CMA-ES needs 2 dimensions)")
        full0 = np.zeros(len(names))
        if x0 is not None:
            full0 = np.asarray(x0, float)
        return _SearchSpace(names, [names.index(a) for a in chosen], full0)

    def expand(self, x: np.ndarray) -> np.ndarray:
        """The full action of a candidate ``x`` (clipped to the box)."""
        a = self.full0.copy()
        a[self.idx] = np.clip(x, -1.0, 1.0)
        return a


@dataclass(frozen=True)
class _Scorer:
    """Scores candidates of a search space on seeds: their full actions, the rollouts and the loss."""

    task: Task
    env_kwargs: Mapping[str, Any]
    space: _SearchSpace
    max_steps: int
    target: float | None

    def __call__(self, xs: Sequence[Any], seeds: Sequence[int]) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        acts = np.stack([self.space.expand(np.asarray(x)) for x in xs])
        r = rollout_batch(self.task.env_id, self.env_kwargs, acts, seeds)
        if self.task.min_speed is not None:
            r["success"] = self.task.success(r["survived"], r["mean_speed"])
        return acts, r, objective(self.task, r, self.max_steps, self.target)


def _start_or_resume(
    strategy: Callable[..., Any],
    state_path: Path | None,
    label: str,
    space: _SearchSpace,
    sigma0: float,
    seed: int,
    budget: int,
) -> tuple[Any, list[tuple[float, list[float]]]]:
    """The CMA-ES state and the best candidates so far: resumed from ``state_path`` when it holds
    this search (same label and components), else a fresh ``strategy`` started at ``space.full0``."""
    if state_path is not None and state_path.exists():
        saved = pickle.loads(state_path.read_bytes())
        if saved.get("label") == label and saved.get("idx") == space.idx:
            return saved["es"], saved["best"]
    opts = {"bounds": [-1.0, 1.0], "seed": seed, "verbose": -9, "maxfevals": budget}
    return strategy(space.full0[space.idx].tolist(), sigma0, opts), []


def _save_state(state_path: Path, state: Mapping[str, Any]) -> None:
    tmp = state_path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(dict(state)))
    tmp.replace(state_path)


def _best_five(
    best: list[tuple[float, list[float]]], xs: Sequence[Any], loss: np.ndarray
) -> list[tuple[float, list[float]]]:
    """The five best (loss, candidate) pairs of ``best`` and a generation's candidates."""
    for x, lv in zip(xs, loss):
        best.append((float(lv), [float(v) for v in x]))
    return sorted(best)[:5]


def _generation_row(label: str, gen: int, es: Any, loss: np.ndarray) -> dict[str, Any]:
    return {
        "label": label,
        "generation": int(gen),
        "evaluations": int(es.countevals),
        "best_loss": float(loss.min()),
        "mean_loss": float(loss.mean()),
        "sigma": float(es.sigma),
    }


def _final_choice(
    es: Any, best: list[tuple[float, list[float]]], score: _Scorer, validation_seeds: int
) -> dict[str, Any]:
    """The CMA mean, the best candidates, the start and the zero action (the paper gait, where the
    components not searched are zero), re-scored on fresh training seeds: the best of them. With
    the zero action among them the answer is never worse than the paper gait on these seeds."""
    start = score.space.full0[score.space.idx]
    cands = [np.asarray(es.result.xfavorite)] + [np.asarray(x) for _, x in best]
    cands += [np.zeros(len(score.space.idx)), np.asarray(start, float)]
    acts, r, vloss = score(cands, [VALIDATION_BASE + k for k in range(validation_seeds)])
    k = int(np.argmin(vloss))
    zero = len(cands) - 2
    return {
        "action": [round(float(v), 6) for v in acts[k]],
        "validation_loss": float(vloss[k]),
        "zero_action_validation_loss": float(vloss[zero]),
        "validation": {
            m: float(np.nanmean(r[m][k])) if np.isfinite(r[m][k]).any() else None
            for m in (
                "survived",
                "success",
                "mean_speed",
                "cost_of_transport",
                "speed_error",
                "tracking_error",
                "return",
            )
            if m in r
        },
        "evaluations": int(es.countevals),
        "names": score.space.names,
    }


def cma_search(
    task: Task,
    env_kwargs: Mapping[str, Any],
    *,
    budget: int,
    seeds_per_candidate: int,
    validation_seeds: int,
    subset: Sequence[str] | None,
    sigma0: float,
    x0: Sequence[float] | None,
    state_path: Path | None,
    target: float | None,
    label: str,
    progress: bool,
    seed: int,
    log: list[dict[str, Any]],
    on_generation: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """One CMA-ES run over the constant action (resumed from ``state_path`` if it exists);
    returns {action, loss, validation} with the full-length action (non-optimized components 0).
    ``on_generation`` is called after each generation (once its state is saved)."""
    import cma

    names, max_steps = _env_info(task.env_id, env_kwargs)
    space = _SearchSpace.of(names, subset, x0)
    score = _Scorer(task, env_kwargs, space, max_steps, target)
    es, best = _start_or_resume(cma.CMAEvolutionStrategy, state_path, label, space, sigma0, seed, budget)
    es.opts.set({"maxfevals": budget})
    if budget < es.popsize:
        raise ValueError(
            f"budget = {budget}: allowed >= {es.popsize} (one CMA-ES generation of {len(space.idx)} components; "
            "the budget is spent in whole generations)"
        )
    bar: Any = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=budget, initial=min(es.countevals, budget), desc=label, unit="cand", leave=False)
    while es.countevals < budget:
        gen = es.countiter
        xs = es.ask()
        _, _, loss = score(xs, [SEED_BASE + gen * 1000 + k for k in range(seeds_per_candidate)])
        es.tell(xs, loss.tolist())
        best = _best_five(best, xs, loss)
        log.append(_generation_row(label, gen, es, loss))
        if bar is not None:
            bar.update(len(xs))
            bar.set_postfix(best=f"{loss.min():.4f}", sigma=f"{es.sigma:.3f}")
        if state_path is not None:
            _save_state(state_path, {"label": label, "idx": space.idx, "es": es, "best": best})
        if on_generation is not None:
            on_generation()
        if es.stop() and "maxfevals" not in es.stop():
            break
    if bar is not None:
        bar.close()
    return _final_choice(es, best, score, validation_seeds)


def _check_optimize_args(task_name: str, budget: int, seeds: int, validation_seeds: int, sigma0: float) -> Task:
    task = TASKS[task_name] if task_name in TASKS else None
    if task is None:
        raise ValueError(f"task {task_name!r}: allowed {', '.join(TASKS)}")
    if isinstance(sigma0, bool) or not isinstance(sigma0, (int, float)) or not (math.isfinite(sigma0) and sigma0 > 0):
        raise ValueError(f"sigma0 = {sigma0!r}: allowed (0, inf), finite")
    if budget < 1:
        raise ValueError(f"budget = {budget}: allowed >= 1")
    if not 1 <= seeds <= 1000 or validation_seeds < 1:
        raise ValueError(f"seeds = {seeds}, validation_seeds = {validation_seeds}: allowed 1..1000 and >= 1")
    return task


def _resumable_doc(path: Path, task_name: str, settings: Mapping[str, Any]) -> dict[str, Any]:
    """The result file at ``path`` if it is a run of these settings (to resume), else empty."""
    doc: dict[str, Any] = {}
    if path.exists():
        doc = json.loads(path.read_text())
    if doc.get("settings", {}) != settings or doc.get("task") != task_name:
        doc = {}
    return doc


def _optimize_schedule(
    task: Task, doc: dict[str, Any], common: Mapping[str, Any], path: Path, state: Path, log: list[dict[str, Any]]
) -> None:
    """The speed task: one search per target speed of :data:`SPEED_GRID` not done yet, each
    starting from the previous one's action; the file is written after each."""
    sched = doc.get("schedule", {"target_speed": [], "action": [], "validation": []})
    prev: list[float] | None = sched["action"][-1] if sched["action"] else None
    for v in SPEED_GRID:
        if v in sched["target_speed"]:
            continue
        kw = {**task.env_kwargs, "target_speed_range": [v, v]}
        res = cma_search(task, kw, x0=prev, target=v, label=f"{task.name} v*={v:.2f}", **common)
        sched["target_speed"].append(v)
        sched["action"].append(res["action"])
        sched["validation"].append(res["validation"])
        doc["actions"] = res["names"]
        doc["schedule"] = sched
        doc["log"] = log
        prev = res["action"]
        state.unlink(missing_ok=True)
        _write(path, doc)
    doc["action"] = _interp(sched, 0.5 * (SPEED_GRID[0] + SPEED_GRID[-1]))


def _optimize_constant(
    task: Task, env_kwargs: Mapping[str, Any], doc: dict[str, Any], common: Mapping[str, Any], state: Path, label: str
) -> None:
    """The terrain and efficient tasks: one search (unless the file already holds its result)."""
    if "action" in doc:
        return
    target = None
    if task.metric == "cost_of_transport":
        target = float(task.env_kwargs["target_speed_range"][0])
    res = cma_search(task, env_kwargs, x0=None, target=target, label=label, **common)
    doc.update(
        {
            "actions": res["names"],
            "action": res["action"],
            "validation": res["validation"],
            "validation_loss": res["validation_loss"],
            "zero_action_validation_loss": res["zero_action_validation_loss"],
        }
    )
    state.unlink(missing_ok=True)


def optimize(
    task_name: str,
    *,
    budget: int = 300,
    seeds: int = 64,
    validation_seeds: int = 256,
    subset: Sequence[str] | None = None,
    sigma0: float = 0.3,
    out: str | Path | None = None,
    progress: bool = True,
    seed: int = 1,
    max_step_height: float | None = None,
) -> dict[str, Any]:
    """Tunes the constant action of ``task_name`` (see :data:`hexrun_gym.eval.tasks.TASKS`) with
    CMA-ES, starting from the zero action, ``budget`` candidates (per target speed for the speed
    task), each scored on ``seeds`` training episodes. ``max_step_height``: at that level of the
    task's ladder (its :meth:`~hexrun_gym.eval.tasks.Task.level_kwargs`). Writes (and resumes) the
    JSON result at ``out``; returns it."""
    task = _check_optimize_args(task_name, budget, seeds, validation_seeds, sigma0)
    env_kwargs = dict(task.env_kwargs)
    if max_step_height is not None:
        if not task.ladder:
            raise ValueError(f"max_step_height: task {task_name!r} has no ladder (allowed for terrain)")
        h = float(max_step_height)
        if not (math.isfinite(h) and 0.0 <= h <= 1.0):
            raise ValueError(f"max_step_height = {max_step_height!r}: allowed [0, 1]")
        env_kwargs = task.level_kwargs(h)
    path = Path(out) if out is not None else Path(f"{task_name}.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    state = path.with_name(path.name + ".cma.pkl")
    settings = {
        "budget": budget,
        "seeds_per_candidate": seeds,
        "validation_seeds": validation_seeds,
        "optimized": list(subset) if subset else None,
        "sigma0": sigma0,
        "seed": seed,
    }
    if max_step_height is not None:
        settings["max_step_height"] = float(max_step_height)
    doc = _resumable_doc(path, task_name, settings)
    log: list[dict[str, Any]] = doc.get("log", [])
    t0 = time.perf_counter()
    common: dict[str, Any] = dict(
        budget=budget,
        seeds_per_candidate=seeds,
        validation_seeds=validation_seeds,
        subset=subset,
        sigma0=sigma0,
        state_path=state,
        progress=progress,
        seed=seed,
        log=log,
        on_generation=lambda: _write(path, {**doc, "log": log, "status": "running"}),
    )
    doc.update(
        {
            "schema": SCHEMA,
            "task": task_name,
            "env_id": task.env_id,
            "env_kwargs": env_kwargs,
            "settings": settings,
            "objective": objective.__doc__ and _objective_text(task),
        }
    )
    if task.metric in ("speed_error", "tracking_error"):
        _optimize_schedule(task, doc, common, path, state, log)
    else:
        label = task.name if max_step_height is None else f"{task.name} ±{float(max_step_height):g}"
        _optimize_constant(task, env_kwargs, doc, common, state, label)
    doc["log"] = log
    doc["status"] = "done"
    doc["seconds"] = round(doc.get("seconds", 0.0) + time.perf_counter() - t0, 1)
    _write(path, doc)
    return doc


def _objective_text(task: Task) -> str:
    return {
        "success": f"-(success rate + 0.5 / seeds * mean(survived * min(v / {task.min_speed}, 1))): the task's "
        f"success (survived at mean speed >= {task.min_speed}), ties broken by the survivors' speed",
        "survival": "-(mean return): the task's reward",
        "cost_of_transport": f"mean COT + 5 * max(|mean speed - v*| - {SPEED_TOLERANCE}, 0) + 10 * fall rate",
        "speed_error": "mean |v - v*| + 10 * fall rate + 0.001 * COT, per target speed",
        "tracking_error": "mean tracking error + 10 * fall rate + 0.001 * COT, per target speed",
    }[task.metric]


def _write(path: Path, doc: Mapping[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(path)


def schedule_action(schedule: Mapping[str, Any], v: Any) -> np.ndarray:
    """The action of a speed schedule ``{"target_speed": [...], "action": [[...], ...]}`` at target
    speed ``v`` (a float or an array of them), interpolated linearly per component and held
    constant outside the grid; shape ``np.shape(v) + (components,)``."""
    xs = np.asarray(schedule["target_speed"], float)
    ys = np.asarray(schedule["action"], float)
    order = np.argsort(xs)
    xs, ys = xs[order], ys[order]
    return np.stack([np.interp(v, xs, ys[:, j]) for j in range(ys.shape[1])], axis=-1)


def _interp(schedule: Mapping[str, Any], v: float) -> list[float]:
    return [float(a) for a in schedule_action(schedule, v)]


# ---- the policy -----------------------------------------------------------------------------------


class OpenLoopPolicy:
    """Plays back an open-loop result: its constant action, or for a schedule the action
    interpolated at the observation's target speed (nothing else of the observation is read).
    ``act(obs)`` takes one observation or a batch."""

    def __init__(self, doc: Mapping[str, Any]) -> None:
        self.doc = dict(doc)
        self.task = str(doc.get("task", ""))
        from hexrun_gym.envs import latest

        self.env_id, self.env_kwargs = latest(str(doc["env_id"]), dict(doc.get("env_kwargs", {})))
        self.action = np.asarray(doc["action"], np.float32)
        self.schedule = doc.get("schedule")
        self._target_index: int | None = None
        if self.schedule:
            import gymnasium as gym

            import hexrun_gym  # noqa: F401

            env = gym.make(self.env_id, **self.env_kwargs)
            names = list(env.unwrapped.observation_names)  # type: ignore[attr-defined]
            env.close()
            self._target_index = names.index("target_speed")
        self.__name__ = f"open-loop best ({self.task})"

    def act(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        if self._target_index is None:
            return np.broadcast_to(self.action, o.shape[:-1] + self.action.shape).astype(np.float32)
        assert self.schedule is not None  # a target index exists only with a schedule
        return schedule_action(self.schedule, o[..., self._target_index]).astype(np.float32)

    __call__ = act


#: The gain of :class:`FrequencyFeedback`: the best of 0.5, 1, 1.5, 2, 3 on 64 training seeds
#: (2,500,000 + k; tracking error 0.0302, 0.0277, 0.0265, 0.0276, 0.0282; the schedule 0.0329).
FEEDBACK_GAIN = 1.5


class FrequencyFeedback:
    """A hand-written feedback rule for the speed task: the schedule's action for the target in
    force, its frequency raised by ``gain`` · (v* − ẋ) (ẋ the body's speed at the decision's apex,
    from the observation), clipped to [-1, 1]. The gain was chosen on training seeds
    (:data:`FEEDBACK_GAIN`)."""

    def __init__(self, schedule: OpenLoopPolicy, gain: float = FEEDBACK_GAIN) -> None:
        from hexrun_gym.envs.base import OBS_INDEX, OBS_SLICES

        if schedule.schedule is None:
            raise ValueError("the feedback rule needs a speed schedule")
        self.schedule, self.gain = schedule, float(gain)
        self._target = OBS_SLICES["task"].start
        self._xd = OBS_INDEX["x_velocity"]
        self._freq = list(schedule.doc["actions"]).index("frequency")
        self.__name__ = f"frequency feedback (gain {gain:g})"

    def act(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs, dtype=float)
        a = np.array(self.schedule.act(o), dtype=np.float32)
        err = o[..., self._target] - o[..., self._xd]
        a[..., self._freq] = np.clip(a[..., self._freq] + self.gain * err, -1.0, 1.0)
        return a

    __call__ = act


def level_path(task: str, max_step_height: float, directory: str | Path | None = None) -> Path:
    """The result file of a ladder level: ``<directory>/<task>-<h>.json`` (default the shipped
    :data:`LADDER_DIR`), h with two decimals."""
    return Path(directory if directory is not None else LADDER_DIR) / f"{task}-{float(max_step_height):.2f}.json"


def optimize_ladder(task_name: str, directory: str | Path, **kwargs: Any) -> list[dict[str, Any]]:
    """:func:`optimize` at every level of the task's ladder, each level's result in
    :func:`level_path` of ``directory`` (resumed as :func:`optimize` resumes); returns them."""
    from hexrun_gym.eval.tasks import get

    task = get(task_name)
    if not task.ladder:
        raise ValueError(f"task {task_name!r} has no ladder (allowed for terrain)")
    return [
        optimize(task_name, out=level_path(task_name, h, directory), max_step_height=h, **kwargs) for h in task.ladder
    ]


def load_level(task: str, max_step_height: float) -> OpenLoopPolicy:
    """The shipped best constant gait of a ladder level (tuned at that level)."""
    p = level_path(task, max_step_height)
    if not p.exists():
        raise ValueError(f"no open-loop result for task {task!r} at max_step_height = {max_step_height} ({p.name})")
    return OpenLoopPolicy(json.loads(p.read_text()))


def load(task: str, path: str | Path | None = None) -> OpenLoopPolicy:
    """The shipped best open-loop gait of ``task`` (or the result file at ``path``)."""
    p = Path(path) if path is not None else DATA_DIR / f"{task}.json"
    if not p.exists():
        raise ValueError(f"no open-loop result for task {task!r} at {p}")
    return OpenLoopPolicy(json.loads(p.read_text()))


def is_finite_doc(doc: Mapping[str, Any]) -> bool:
    """All actions in the result are finite and within [-1, 1]."""
    vals = list(doc.get("action", []))
    for row in (doc.get("schedule") or {}).get("action", []):
        vals.extend(row)
    return bool(vals) and all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in vals)
