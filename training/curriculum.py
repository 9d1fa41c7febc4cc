"""The terrain ladder's curriculum of the fast trainer (``training.fast``), legged_gym style: each
training member has a level of the ladder (a step height, ``hexrun_gym.eval.tasks.Task.ladder``);
a member whose episode succeeds (the task's success: survived the 50 half strides at a mean speed
>= 0.6) moves up a level, one whose episode fails moves down, within the ladder's ends.

The native batch fixes its settings when it is built, so a member's level is where it runs until
the batch is *regrouped*: every ``regroup_every`` rollouts the members are rebuilt as one native
batch per level, each level as many members as want it then (the members' running episodes end
there as time-outs, bootstrapped like any other). A member's wish is set by its last finished
episode since the previous regrouping; a member that finished none stays where it is.

    cur = LevelCurriculum.start(n=256, levels=(0.25, 0.35, 0.45, 0.55), start="spread")
    cur.record(members=np.array([0, 5]), success=np.array([True, False]))
    counts = cur.regroup()  # members per level, in level order; cur.level is sorted
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: The curriculum's settings (``curriculum`` in ``configs/fast.yaml``) and their defaults.
DEFAULTS: dict[str, Any] = {
    "levels": None,  # step heights (h0), easiest first; None: the task's ladder
    "regroup_every": 6,  # rollouts between regroupings of the batch
    "start": "spread",  # "spread": the members spread evenly over the levels; "bottom": all at the first
}

#: Training member seeds of regrouping g: REGROUP_SEED_BASE + seed * 10**7 + g * num_envs + i
#: (disjoint from the evaluation seeds 500,000 + k, the held-out 1,000,000 + i and the open-loop
#: search's 2,000,000 and 3,000,000 + k).
REGROUP_SEED_BASE = 10**9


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
    if isinstance(out["regroup_every"], bool) or not isinstance(out["regroup_every"], int) or out["regroup_every"] < 1:
        raise ValueError(f"curriculum.regroup_every = {out['regroup_every']!r}: allowed an integer >= 1")
    if out["start"] not in ("spread", "bottom"):
        raise ValueError(f"curriculum.start = {out['start']!r}: allowed 'spread', 'bottom'")
    return out


@dataclass
class LevelCurriculum:
    """Per member the level it runs at (``level``, indices into ``levels``, sorted: members of a
    level are contiguous) and the level its last finished episode asks for (``wanted``)."""

    levels: tuple[float, ...]
    level: np.ndarray
    wanted: np.ndarray

    @staticmethod
    def start(n: int, levels: Sequence[float], start: str = "spread") -> LevelCurriculum:
        """``n`` members: spread evenly over the levels (member i at level i·K // n), or all at
        the first (``start="bottom"``)."""
        k = len(levels)
        if start == "bottom":
            lv = np.zeros(n, np.int64)
        else:
            lv = (np.arange(n) * k) // n
        return LevelCurriculum(tuple(float(h) for h in levels), lv.astype(np.int64), lv.astype(np.int64).copy())

    @property
    def top(self) -> int:
        return len(self.levels) - 1

    def record(self, members: np.ndarray, success: np.ndarray) -> None:
        """Episodes of ``members`` (indices) ended with ``success`` (bools): each wants the level
        above its own on success, the level below on failure (within the ladder)."""
        m = np.asarray(members, np.int64)
        step = np.where(np.asarray(success, bool), 1, -1)
        self.wanted[m] = np.clip(self.level[m] + step, 0, self.top)

    def regroup(self) -> np.ndarray:
        """Moves every member to the level it wants (sorted, so each level's members are
        contiguous); returns the members per level."""
        self.level = np.sort(self.wanted)
        self.wanted = self.level.copy()
        return self.counts()

    def counts(self) -> np.ndarray:
        """Members per level, in level order."""
        return np.bincount(self.level, minlength=len(self.levels))

    def mean_height(self) -> float:
        """The members' mean step height (a progress figure)."""
        return float(np.mean(np.asarray(self.levels)[self.level]))
