"""``hexrun paper``: every result of the paper's section III regenerated as PNG + CSV.

>>> from hexrun_gym.research.paper import run                      # doctest: +SKIP
>>> summary = run("paper-out", only=["fig4"])             # doctest: +SKIP

Figures: fig2, fig3, fig4, fig5_6, fig7, fig8, fig9, fig10, fig11 and floquet (beyond the paper).
Each writes ``<name>.png`` and the CSVs behind it; :func:`run` also writes ``summary.json`` with
the numbers that ``docs/paper.md`` compares with the paper. The data come from
:mod:`hexrun_gym.research.paper.data`, the plots from :mod:`hexrun_gym.research.paper.figures`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hexrun_gym.research.paper.data import FIGURES, Grid

__all__ = ["FIGURES", "Grid", "run"]


def run(
    out: str | Path,
    only: Sequence[str] | None = None,
    grid: Grid | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Makes the figures ``only`` (default: all) into ``out`` with the sweep resolutions of
    ``grid`` (default: :meth:`Grid.paper`), with a progress bar; returns and writes the summary
    (``summary.json``, merged with an existing one so that ``--only`` updates in place)."""
    import json

    from tqdm import tqdm

    from hexrun_gym.research.paper.figures import make, to_json

    grid = grid or Grid.paper()
    names = list(only) if only else list(FIGURES)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}; known: {', '.join(FIGURES)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "summary.json"
    summary: dict[str, Any] = json.loads(path.read_text()) if path.exists() else {}
    total = sum(FIGURES[n][1](grid) for n in names)
    t_all = time.perf_counter()
    with tqdm(total=total, desc="hexrun paper", unit="sim", disable=not progress) as bar:
        for name in names:
            bar.set_postfix_str(name)
            t0 = time.perf_counter()
            s = make(name, out, grid, bar.update)
            s["seconds"] = round(time.perf_counter() - t0, 3)
            summary[name] = s
    summary["_run"] = {"figures": names, "seconds": round(time.perf_counter() - t_all, 3)}
    path.write_text(to_json(summary) + "\n")
    return summary
