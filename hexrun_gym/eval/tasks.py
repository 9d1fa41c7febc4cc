"""The three training tasks, declared once: their env, their main metric and how it is ranked.

The open-loop optimizer (``hexrun baseline --optimize``), the shipped policies
(:mod:`hexrun_gym.eval.pretrained`), ``hexrun evaluate --pretrained`` and the training configs
(``training/configs``) all read them from here::

    from hexrun_gym.eval.tasks import TASKS
    TASKS["terrain"].env_id        # "HexRunTerrain-v2"
    TASKS["terrain"].metric        # "survival" (higher is better)

The env settings themselves (half-stride decisions, 50 decisions per episode, the healthy reward of
the terrain task, the changing targets of the speed task) are the registered settings of the latest
ids (``hexrun_gym.envs.ENV_IDS``); a task adds only what differs from its id (the efficient task:
one fixed target speed, each step's speed tracked, a healthy reward and a higher control cost:
bit for bit its episodes of 0.1.0 on ``HexRunSpeed-v3``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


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


#: The tasks by name.
TASKS: dict[str, Task] = {
    "terrain": Task(
        "terrain",
        "HexRunTerrain-v2",
        {},
        "survival",
        True,
        "rough terrain (steps up to ±25 % h0, pushes up to 1 m g): survive the 50 half strides",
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
