r"""The rows of a comparison video: the paper gait, the best open-loop gait and a trained policy of
a task (``hexrun render --compare TASK``), as :class:`hexrun_gym.envs.rendering.Runner`\ s for
:func:`hexrun_gym.envs.rendering.side_by_side`."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexrun_gym.envs.base import OBS_SLICES
from hexrun_gym.envs.rendering import Runner


def _data_file(*parts: str) -> Path | None:
    from importlib import resources

    p = Path(str(resources.files("hexrun_gym").joinpath("data", *parts)))
    return p if p.exists() else None


def task_env(task: str) -> tuple[str, dict[str, Any]]:
    """The env id and settings of a training task (``hexrun_gym.eval.tasks``)."""
    from hexrun_gym.eval.tasks import get

    t = get(task)
    return t.env_id, dict(t.env_kwargs)


def open_loop_runner(doc: Mapping[str, Any] | str | os.PathLike[str], label: str = "best open loop") -> Runner:
    """A constant action from an open-loop result (a dict, or the path of its JSON file): ``action``
    (floats in [-1, 1] for the action components named in ``actions``), or for the speed task a
    ``schedule`` {target_speed: [...], action: [[...], ...]} interpolated at the target in force
    (the observation's first task component, which shows a change before the decision it applies to)."""
    d: Mapping[str, Any]
    if isinstance(doc, Mapping):
        d = doc
    else:
        with open(doc) as f:
            d = json.load(f)
    doc = d
    for key in ("env_id", "actions"):
        if key not in doc:
            raise ValueError(f"open-loop result: missing {key!r}")
    kwargs = dict(doc.get("env_kwargs") or {})
    kwargs["actions"] = list(doc["actions"])
    if "schedule" in doc:
        from hexrun_gym.eval.open_loop import schedule_action

        schedule = doc["schedule"]

        def act(obs: NDArray[np.float64], info: Mapping[str, Any]) -> NDArray[np.float32]:
            return schedule_action(schedule, float(obs[OBS_SLICES["task"].start])).astype(np.float32)
    elif "action" in doc:
        action = np.asarray(doc["action"], np.float32)

        def act(obs: NDArray[np.float64], info: Mapping[str, Any]) -> NDArray[np.float32]:
            return action
    else:
        raise ValueError("open-loop result: needs 'action' or 'schedule'")
    return Runner(label, str(doc["env_id"]), kwargs, act)


def policy_runner(policy: Any, label: str = "trained policy") -> Runner:
    """A runner of an object with ``.env_id``, ``.env_kwargs`` and ``.act(obs)`` (as
    ``hexrun_gym.eval.pretrained.load`` returns)."""
    return Runner(
        label, str(policy.env_id), dict(policy.env_kwargs), lambda obs, info: np.asarray(policy.act(obs), np.float32)
    )


def standard_runners(
    task: str, open_loop: str | os.PathLike[str] | None = None, policy: Any = None, notes: list[str] | None = None
) -> list[Runner]:
    """The paper gait, the best open-loop gait (``open_loop``, else the task's shipped result in
    ``hexrun_gym/data/open_loop/<task>.json``) and a trained policy (``policy``, else
    ``hexrun_gym.eval.pretrained.load(task)``), those that exist. What is missing goes to ``notes``."""
    notes = notes if notes is not None else []
    rows: list[Runner] = []
    if policy is None:
        try:
            from hexrun_gym.eval import pretrained  # type: ignore[attr-defined, unused-ignore]

            policy = pretrained.load(task)
        except (ImportError, FileNotFoundError, KeyError, ValueError) as e:
            notes.append(f"no trained policy for {task!r} ({type(e).__name__}: {e})")
    path = open_loop if open_loop is not None else _data_file("open_loop", f"{task}.json")
    loop = open_loop_runner(path) if path is not None else None
    if loop is None:
        notes.append(f"no open-loop result for {task!r} (hexrun_gym/data/open_loop/{task}.json)")
    pol = policy_runner(policy) if policy is not None else None
    env_id, kwargs = task_env(task)
    # The paper gait runs in the env of the others (same terrain draws), with all actions.
    for other in (pol, loop):
        if other is not None:
            env_id, kwargs = other.env_id, {k: v for k, v in other.env_kwargs.items() if k != "actions"}
            break
    rows.append(Runner("paper gait", env_id, kwargs, None))
    rows += [r for r in (loop, pol) if r is not None]
    return rows
