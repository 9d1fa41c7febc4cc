"""The three training tasks, declared once: their env, their main metric and how it is ranked.

The open-loop optimizer (``hexrun baseline --optimize``), the shipped policies
(:mod:`hexrun_gym.eval.pretrained`), ``hexrun evaluate --pretrained`` and the training configs
(``training/configs``) all read them from here::

    from hexrun_gym.eval.tasks import TASKS
    TASKS["terrain"].env_id        # "HexRunTerrain-v2"
    TASKS["terrain"].metric        # "success" (higher is better): survived at mean speed >= 0.6
    TASKS["terrain"].ladder        # (0.25, 0.35, ...): the step heights of the terrain ladder
    TASKS["terrain"].level_kwargs(0.45)   # {**TERRAIN_TOUCHDOWN, "max_step_height": 0.45, "max_level": 1.35}

The env settings themselves (half-stride decisions, 50 decisions per episode, the healthy reward of
the terrain task, the changing targets of the speed task) are the registered settings of the latest
ids (``hexrun_gym.envs.ENV_IDS``); a task adds only what differs from its id. The terrain task
decides at touchdowns (``hexrun_gym.envs.TERRAIN_TOUCHDOWN``: a step ends at the touchdown of either
tripod or the next apex, the landings observed), where a policy can react to the ground its feet
met; its episodes last 50 time units however often the policy decides, rewarded per unit of time. The efficient task runs one fixed target speed, each step's speed tracked, a
healthy reward and a higher control cost: bit for bit its episodes of 0.1.0 on ``HexRunSpeed-v3``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexrun_gym.envs import TERRAIN_TOUCHDOWN


@dataclass(frozen=True)
class Task:
    """A training task: ``env_id`` made with ``env_kwargs``, scored by ``metric`` of
    :func:`hexrun_gym.eval.evaluate.evaluate` (``higher_is_better`` says in which direction)."""

    name: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    metric: str = "return"
    higher_is_better: bool = True
    description: str = ""
    #: The success of an episode (the ``success`` metric): it survived the horizon (no fall) at a
    #: mean speed (distance / time) of at least ``min_speed``. Neither hopping in place nor
    #: running fast and falling succeeds. None: the task has no success metric.
    min_speed: float | None = None
    #: The step heights (h0) of the task's terrain ladder, easiest first (empty: no ladder).
    ladder: tuple[float, ...] = ()

    def success(self, survived: Any, mean_speed: Any) -> np.ndarray:
        """Per episode, 1.0 where it survived at a mean speed >= :attr:`min_speed`, else 0.0."""
        if self.min_speed is None:
            raise ValueError(f"task {self.name!r} has no success metric")
        ok = (np.asarray(survived, float) > 0.5) & (np.nan_to_num(np.asarray(mean_speed, float)) >= self.min_speed)
        return ok.astype(float)

    def level_kwargs(self, max_step_height: float) -> dict[str, Any]:
        """The env settings of a ladder level: steps up to ±``max_step_height`` and ground levels
        within ±max(0.75, 3·``max_step_height``) (0.75 is the id's default), on top of the task's."""
        h = float(max_step_height)
        return {**self.env_kwargs, "max_step_height": h, "max_level": round(max(0.75, 3.0 * h), 6)}


#: The tasks by name.
TASKS: dict[str, Task] = {
    "terrain": Task(
        "terrain",
        "HexRunTerrain-v2",
        {**TERRAIN_TOUCHDOWN},
        "success",
        True,
        "rough terrain (steps up to ±25 % h0, pushes up to 1 m g), decisions at touchdowns: survive the 50 "
        "time units at a mean speed >= 0.6; the ladder raises the steps to ±0.95 h0",
        min_speed=0.6,
        ladder=(0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95),
    ),
    "speed": Task(
        "speed",
        "HexRunSpeed-v4",
        {},
        "tracking_error",
        False,
        "flat ground, a target speed v* in (0.6, 1.2) that changes every 8 to 16 decisions: run at the v* in force",
    ),
    "efficient": Task(
        "efficient",
        "HexRunSpeed-v4",
        {
            "target_speed_range": [0.902, 0.902],
            "tracking_sigma": 0.12,
            "ctrl_cost_weight": 3.0,
            "tracking": "speed",
            "command_interval": [0, 0],
            "healthy_reward": 1.0,
        },
        "cost_of_transport",
        False,
        "flat ground at the paper gait's speed (0.902): the lowest cost of transport",
    ),
}


def get(task: str) -> Task:
    """The task named ``task``; a ValueError names the allowed ones."""
    if task not in TASKS:
        raise ValueError(f"task {task!r}: allowed {', '.join(TASKS)}")
    return TASKS[task]
