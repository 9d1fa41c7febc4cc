"""Means and rates with their 95 % confidence intervals: Student's t for means, Wilson's score
interval for rates (the intervals of :func:`hexrun_gym.eval.evaluate.evaluate`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

# Two-sided 97.5 % quantiles of Student's t for 1..30 degrees of freedom.
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip
_Z975 = 1.959963984540054


def t_quantile(df: int) -> float:
    """The 97.5 % quantile of Student's t with ``df`` degrees of freedom (table to 30, then the
    Cornish-Fisher expansion, accurate to 1e-4)."""
    if df < 1:
        return float("nan")
    if df <= 30:
        return _T975[df - 1]
    z = _Z975
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def mean_ci(values: Sequence[float]) -> dict[str, Any]:
    """Mean, sample standard deviation and the 95 % t interval of the finite values."""
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    n = len(v)
    if n == 0:
        return {"mean": None, "ci95": [None, None], "std": None, "n": 0}
    m = float(v.mean())
    if n == 1:
        return {"mean": m, "ci95": [m, m], "std": 0.0, "n": 1}
    s = float(v.std(ddof=1))
    h = t_quantile(n - 1) * s / math.sqrt(n)
    return {"mean": m, "ci95": [m - h, m + h], "std": s, "n": n}


def wilson_ci(successes: int, n: int) -> dict[str, Any]:
    """A rate with Wilson's 95 % score interval."""
    if n == 0:
        return {"mean": None, "ci95": [None, None], "n": 0}
    p, z = successes / n, _Z975
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    lo = 0.0 if successes == 0 else max(0.0, c - h)
    hi = 1.0 if successes == n else min(1.0, c + h)
    return {"mean": p, "ci95": [lo, hi], "n": n}
