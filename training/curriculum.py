"""The terrain ladder's curriculum of the fast trainer (``training.fast``), legged_gym style: each
training member has a level of the ladder (a step height, ``hexrun_gym.eval.tasks.Task.ladder``);
a member whose episode succeeds (the task's success: survived the horizon at a mean speed >= 0.6)
moves up a level, one whose episode fails moves down, within the ladder's ends.

A member's next episode runs at its new level: the native batch takes a member's level at a
reset (``VecEnv.reset(..., mask=..., terrain=[...])``, the same mechanism as the vector env's
``reset(options={"terrain": ...})``), so the trainer resets each member whose level changed right
after its episode ended. The batch's same-step autoreset had already begun an episode there at the
old level; that episode is replaced before any decision is taken in it.

    cur = LevelCurriculum.start(n=256, levels=(0.25, 0.35, 0.45, 0.55), start="spread")
    moved = cur.record(members=np.array([0, 5]), success=np.array([True, False]))
    cur.level[moved]  # their new levels (indices into cur.levels)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The curriculum's settings (``curriculum`` in ``configs/fast.yaml``) and their defaults.
DEFAULTS: dict[str, Any] = {
    "levels": None,  # step heights (h0), easiest first; None: the task's ladder
    "start": "spread",  # "spread": the members spread evenly over the levels; "bottom": all at the first
}


def settings(cfg: Mapping[str, Any] | None, ladder: Sequence[float]) -> dict[str, Any] | None:
    """The curriculum settings of a config entry (None: no curriculum), checked (ValueError)."""
    if cfg is None or cfg is False:
        return None
    if cfg is True:
        cfg = {}
    if not isinstance(cfg, Mapping):
        raise ValueError(f"curriculum = {cfg!r}: allowed null, true or a mapping of {', '.join(DEFAULTS)}")
    unknown = sorted(set(cfg) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"curriculum keys {unknown}: allowed {', '.join(DEFAULTS)}")
    out = {**DEFAULTS, **dict(cfg)}
    levels = out["levels"] if out["levels"] is not None else list(ladder)
    if not levels or any(not (isinstance(h, (int, float)) and 0.0 <= float(h) <= 1.0) for h in levels):
        raise ValueError(f"curriculum.levels = {levels!r}: allowed a non-empty list of step heights in [0, 1]")
    if list(levels) != sorted(levels):
        raise ValueError(f"curriculum.levels = {levels!r}: allowed increasing step heights")
    out["levels"] = [float(h) for h in levels]
    if out["start"] not in ("spread", "bottom"):
        raise ValueError(f"curriculum.start = {out['start']!r}: allowed 'spread', 'bottom'")
    return out


@dataclass
class LevelCurriculum:
    """Per member the level it runs at (``level``, indices into ``levels``)."""

    levels: tuple[float, ...]
    level: np.ndarray

    @staticmethod
    def start(n: int, levels: Sequence[float], start: str = "spread") -> LevelCurriculum:
        """``n`` members: spread evenly over the levels (member i at level i·K // n), or all at
        the first (``start="bottom"``)."""
        k = len(levels)
        lv = np.zeros(n, np.int64) if start == "bottom" else (np.arange(n, dtype=np.int64) * k) // n
        return LevelCurriculum(tuple(float(h) for h in levels), lv)

    @property
    def top(self) -> int:
        return len(self.levels) - 1

    def record(self, members: np.ndarray, success: np.ndarray) -> np.ndarray:
        """Episodes of ``members`` (indices) ended with ``success`` (bools): each moves to the
        level above its own on success, below on failure (within the ladder). Returns the members
        whose level changed (their next episode must be reset at it)."""
        m = np.asarray(members, np.int64)
        new = np.clip(self.level[m] + np.where(np.asarray(success, bool), 1, -1), 0, self.top)
        moved = m[new != self.level[m]]
        self.level[m] = new
        return moved

    def heights(self, members: np.ndarray | None = None) -> np.ndarray:
        """The step heights of ``members`` (all: None)."""
        lv = self.level if members is None else self.level[np.asarray(members, np.int64)]
        return np.asarray(self.levels)[lv]

    def counts(self) -> np.ndarray:
        """Members per level, in level order."""
        return np.bincount(self.level, minlength=len(self.levels))

    def mean_height(self) -> float:
        """The members' mean step height (a progress figure)."""
        return float(np.mean(self.heights()))
