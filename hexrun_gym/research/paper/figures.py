"""Plots of the paper's section III figures and the CSVs behind them (``hexrun paper``).

:func:`make` computes one figure's data (:mod:`hexrun_gym.research.paper.data`), writes each of its tables
as ``<table>.csv`` and the plot as ``<figure>.png`` into a directory, and returns the summary.
matplotlib is imported here only (headless ``Agg`` backend).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hexrun_gym.research.paper import data as D

PI = math.pi
DPI = 100
TRIPOD_COLORS = {"LF": "tab:red", "RM": "tab:green", "LH": "tab:blue"}
POSITION_COLORS = {"front": "tab:red", "middle": "tab:green", "hind": "tab:blue"}


def write_csv(path: Path, table: D.Table) -> None:
    """Writes columns of equal length as CSV (floats with full precision)."""
    keys = list(table)
    cols = [np.asarray(table[k]) for k in keys]
    n = len(cols[0])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for i in range(n):
            w.writerow([_cell(c[i]) for c in cols])


def _cell(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return "" if math.isnan(v) else repr(float(v))
    return v


def _plt() -> Any:
    from hexrun_gym.optional import require

    matplotlib = require("matplotlib", "hexrun paper")

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 8, "axes.titlesize": 9, "legend.fontsize": 7, "figure.dpi": DPI})
    return plt


def _phi_label(phi0: float) -> str:
    return "0" if phi0 == 0 else f"{phi0 / PI:g}π"


# ---- one plot per figure ------------------------------------------------------------------------


def plot_fig2(fd: D.FigureData, plt: Any) -> Any:
    a, b = fd.tables["fig2a_trajectories"], fd.tables["fig2b_grf"]
    fig, ax = plt.subplots(2, 2, figsize=(8, 5), constrained_layout=True)
    t = a["time"]
    for axis, key, label in (
        (ax[0, 0], "xd", "ẋ_b"),
        (ax[0, 0], "z", "z_b"),
        (ax[1, 0], "theta", "θ_b"),
        (ax[1, 0], "thd", "θ̇_b"),
    ):
        axis.plot(t, a[key], label=label, lw=0.8)
    for axis in ax[:, 0]:
        axis.legend(loc="lower right")
        axis.set_xlabel("t")
    ax[0, 0].set_title("(a) from a plain start (z = 1, ẋ = 0.9, θ = 0, φ = 0)")
    tb = b["time"] - b["time"][0]
    for leg, c in TRIPOD_COLORS.items():
        ax[0, 1].plot(tb, b[f"fx_{leg}"], color=c, label=leg)
        ax[1, 1].plot(tb, b[f"fz_{leg}"], color=c, label=leg)
    # The dashed line through the maximum of the horizontal velocity (the paper's Fig. 2a).
    k = int(np.argmax(b["xd"][: len(tb) // 2]))
    for axis in ax[:, 1]:
        axis.axvline(tb[k], ls="--", color="gray", lw=0.8)
        axis.set_xlabel("t (from an apex of the orbit)")
        axis.legend()
    ax[0, 1].set_ylabel("f_x")
    ax[1, 1].set_ylabel("f_z")
    s = fd.summary
    ax[0, 1].set_title(f"(b) left tripod GRF on the orbit\ntouchdown {s['footfall']}")
    fig.suptitle("Fig. 2: steady running, ω/2π = 0.5, φ0 = 0, d_l = d_h = 0")
    return fig


def plot_fig3(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig3_orbits"]
    fig, ax = plt.subplots(1, 3, figsize=(10, 3.2), constrained_layout=True)
    for f in np.unique(t["frequency"]):
        m = t["frequency"] == f
        ax[0].plot(t["z"][m], t["zd"][m], label=f"ω/2π = {f:g}")
        ax[1].plot(t["theta"][m], t["thd"][m])
        ax[2].plot(t["z"][m], t["xd"][m])
    ax[0].set(xlabel="z_b", ylabel="ż_b")
    ax[1].set(xlabel="θ_b", ylabel="θ̇_b")
    ax[2].set(xlabel="z_b", ylabel="ẋ_b")
    ax[0].legend()
    fig.suptitle("Fig. 3: periodic orbits in state space (one stride), φ0 = 0, d = 0")
    return fig


def plot_fig4(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig4_speed"]
    fig, ax = plt.subplots(figsize=(5.5, 3.8), constrained_layout=True)
    for phi0 in np.unique(t["phi0"]):
        for d in np.unique(t["d_l"][t["phi0"] == phi0]):
            m = (t["phi0"] == phi0) & (t["d_l"] == d)
            ls = "--" if phi0 else "-"
            (line,) = ax.plot(
                t["frequency"][m],
                t["mean_speed"][m],
                ls,
                marker="o",
                ms=3,
                label=f"φ0 = {_phi_label(phi0)}, d_l = {d:g}",
            )
            bad = m & (t["ok"] == 0)
            ax.plot(t["frequency"][bad], np.full(bad.sum(), 0.5), "x", color=line.get_color(), ms=5)
    ax.set(
        xlabel="actuation frequency ω/2π",
        ylabel="mean forward speed",
        title="Fig. 4: speed against frequency (× : no orbit found)",
    )
    ax.legend()
    ax.grid(alpha=0.3)
    return fig


def plot_fig5_6(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig5_6_phases"]
    cases = fd.summary["cases"]
    phis = list(np.unique(t["phi0"]))
    fig, ax = plt.subplots(4, len(phis), figsize=(11, 9), constrained_layout=True, squeeze=False)
    for j, phi0 in enumerate(phis):
        m = t["phi0"] == phi0
        tt = t["time"][m]
        c = cases[f"{phi0 / PI:g}pi"]
        for leg, col in TRIPOD_COLORS.items():
            ax[0, j].plot(tt, t[f"fx_{leg}"][m], color=col, label=f"{leg} f_x")
            ax[0, j].plot(tt, t[f"fz_{leg}"][m], color=col, ls="--", lw=0.8)
        ax[0, j].set_title(
            f"φ0 = {_phi_label(phi0)}: touchdown {c['footfall']}\n(spread {c['touchdown_spread']:.3f}); single legs (f_z dashed)"
        )
        ax[1, j].plot(tt, t["fx_total"][m], label="Σ f_x")
        ax[1, j].plot(tt, t["fz_total"][m], label="Σ f_z")
        ax[1, j].set_title(f"total GRF; flight {100 * c['flight_fraction']:.0f} % of the stride")
        ax[2, j].plot(tt, t["z"][m], label="z_b")
        ax[2, j].plot(tt, t["xd"][m], label="ẋ_b")
        ax[2, j].plot(tt, t["theta"][m] + 1, label="θ_b + 1")
        ax[2, j].set_title("trajectories (Fig. 6)")
        ax[3, j].plot(t["z"][m], t["zd"][m], label="(z_b, ż_b)")
        ax[3, j].plot(t["theta"][m] + 1, t["thd"][m], label="(θ_b + 1, θ̇_b), shifted")
        ax[3, j].set_title("orbits (Fig. 6)")
        for i in range(3):
            ax[i, j].set_xlabel("t")
        for i in range(4):
            ax[i, j].legend(loc="best")
    fig.suptitle("Figs. 5 and 6: interleg phase φ0 (ω/2π = 0.5, d = 0), one stride from the apex")
    return fig


def plot_fig7(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig7_transient"]
    cases = list(dict.fromkeys(t["case"]))
    fig, ax = plt.subplots(2, 2, figsize=(9, 5), constrained_layout=True)
    for j, case in enumerate(cases):
        m = t["case"] == case
        tt = t["time"][m]
        for key, lab in (("xd", "ẋ_b"), ("z", "z_b"), ("theta", "θ_b"), ("zd", "ż_b")):
            ax[0, j].plot(tt, t[key][m], label=lab, lw=0.8)
        for leg, col in TRIPOD_COLORS.items():
            ax[1, j].plot(tt, t[f"fx_{leg}"][m], color=col, lw=0.7, label=f"{leg} f_x")
        s = fd.summary[case]
        ax[0, j].set_title(f"{case}: within 1e-2 after {s['strides_to_1e-2']} strides; {s['slip_events']} slips")
        ax[1, j].set_title(
            f"left tripod f_x; largest |f_x|/f_z while sticking {s['friction_demand']['max_ratio_sticking']:.2f}"
        )
        for i in range(2):
            ax[i, j].legend(loc="best")
            ax[i, j].set_xlabel("t")
    fig.suptitle("Fig. 7: from the apex with zero initial velocities (ω/2π = 0.5, φ0 = 0.175π)")
    return fig


def plot_fig8(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig8_roa"]
    s = fd.summary
    xd, zd = np.unique(t["xd0"].astype(float)), np.unique(t["zd0"].astype(float))
    fig, ax = plt.subplots(4, 2, figsize=(8, 12), constrained_layout=True, squeeze=False)
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("lightgray")
    vmax = max(1, int(np.max(t["strides"].astype(float))))
    letters = "abcdefgh"
    im = None
    for k, panel in enumerate(letters):
        if panel not in s["panels"]:
            continue
        m = t["panel"] == panel
        grid = t["strides"][m].astype(float).reshape(len(zd), len(xd))
        img = np.where(grid >= 0, grid, np.nan)
        a = ax[k // 2, k % 2]
        dx = (xd[1] - xd[0]) / 2 if len(xd) > 1 else 0.5
        dz = (zd[1] - zd[0]) / 2 if len(zd) > 1 else 0.5
        im = a.imshow(
            img,
            origin="lower",
            aspect="auto",
            cmap=cmap,
            vmin=0,
            vmax=vmax,
            extent=(xd[0] - dx, xd[-1] + dx, zd[0] - dz, zd[-1] + dz),
        )
        fell = grid == -1
        if fell.any():
            X, Z = np.meshgrid(xd, zd)
            a.plot(X[fell], Z[fell], "x", color="k", ms=3)
        p = s["panels"][panel]
        fp = s["orbits"][f"d_l={p['d_l']:g}"]
        a.plot([fp[0]], [0.0], "o", color="white", mec="k", ms=5)
        a.set_title(f"({panel}) d_l = {p['d_l']:g}, {p['variant']}: settled {100 * p['settled_fraction']:.0f} %")
        a.set(xlabel="initial ẋ_b", ylabel="initial ż_b")
    if im is not None:
        fig.colorbar(im, ax=ax, shrink=0.5, label="full strides to settle (gray ×: fell)")
    c = s["criterion"]
    fig.suptitle(
        f"Fig. 8: region of attraction (slip on; settled: every later apex within {c['tol']:g}; {s['simulations']} simulations)"
    )
    return fig


def plot_fig9(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig9_steps"]
    fig, ax = plt.subplots(3, 2, figsize=(9, 7), constrained_layout=True, sharex=True)
    for j, case in enumerate(("step down", "step up")):
        for d, ls in ((0.1, "-"), (0.0, ":")):
            m = (t["case"] == case) & (t["d_l"] == d)
            s = fd.summary["cases"][f"{case}, d_l={d:g}"]
            lab = f"d_l = {d:g}: " + ("fell" if s["fell"] else f"settled (1e-2) in {s['strides_to_1e-2']} strides")
            ax[0, j].plot(t["x"][m], t["z"][m], ls, label=lab)
            ax[1, j].plot(t["x"][m], t["xd"][m], ls, label=f"d_l = {d:g}")
            ax[2, j].plot(t["x"][m], t["theta"][m], ls, label=f"d_l = {d:g}")
        m = (t["case"] == case) & (t["d_l"] == 0.1)
        ax[0, j].plot(t["x"][m], t["ground"][m], "k", lw=1.2, label="ground")
        ax[0, j].set_title(f"{case} of 0.25 h0 at x = {fd.summary['edge_x']:g}")
        ax[0, j].set_ylabel("z_b")
        ax[1, j].set_ylabel("ẋ_b")
        ax[2, j].set_ylabel("θ_b")
        ax[2, j].set_xlabel("x_b")
        for i in range(3):
            ax[i, j].legend(loc="best")
    fig.suptitle("Fig. 9: 25 % step-down and step-up (ω/2π = 0.5, φ0 = 0.175π)")
    return fig


def plot_fig10(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig10_power"]
    fig, ax = plt.subplots(2, 3, figsize=(10, 5), constrained_layout=True, sharex=True)
    for j, pos in enumerate(D.POSITIONS):
        for i, kind in enumerate(("leg", "hip")):
            for leg, ls in zip(D.POSITION_LEGS[pos], ("-", "--")):
                ax[i, j].plot(t["time"], t[f"power_{kind}_{leg}"], ls, color=POSITION_COLORS[pos], label=leg)
            w = fd.summary["per_actuator"][f"{pos} {kind}"]
            what = "telescoping leg f_r·l̇0" if kind == "leg" else "hip τ_h·θ̇0"
            ax[i, j].set_title(f"{pos} {what}\nnet work/stride {w['net_work_per_stride']:+.3f}")
            ax[i, j].axhline(0, color="gray", lw=0.5)
            ax[i, j].legend()
        ax[1, j].set_xlabel("t (one stride from the apex)")
    fig.suptitle("Fig. 10: actuator power over one stride (ω/2π = 0.5, φ0 = 0.175π, d = 0)")
    return fig


def plot_fig11(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["fig11_cot"]
    fig, ax = plt.subplots(figsize=(5.5, 3.8), constrained_layout=True)
    for f in np.unique(t["frequency"]):
        m = (t["frequency"] == f) & (t["ok"] == 1)
        ax.plot(t["d_l"][m], t["cost_of_transport"][m], marker="o", ms=3, label=f"ω/2π = {f:g}")
    ax.set(xlabel="leg damping d_l", ylabel="cost of transport (eq. 9)", title="Fig. 11: COT, φ0 = 0.175π, d_h = 0")
    ax.legend(ncol=2)
    ax.grid(alpha=0.3)
    return fig


def plot_floquet(fd: D.FigureData, plt: Any) -> Any:
    t = fd.tables["floquet_map"]
    f, p = np.unique(t["frequency"]), np.unique(t["phi0"])
    rho = np.full((len(p), len(f)), np.nan)
    for k in range(len(t["frequency"])):
        if t["ok"][k]:
            rho[np.searchsorted(p, t["phi0"][k]), np.searchsorted(f, t["frequency"][k])] = t["spectral_radius"][k]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    df = (f[1] - f[0]) / 2 if len(f) > 1 else 0.05
    dp = (p[1] - p[0]) / 2 / PI if len(p) > 1 else 0.05
    cmap = plt.get_cmap("magma").copy()
    cmap.set_bad("lightgray")
    im = ax[0].imshow(
        rho,
        origin="lower",
        aspect="auto",
        cmap=cmap,
        vmin=0.5,
        vmax=1.1,
        extent=(f[0] - df, f[-1] + df, p[0] / PI - dp, p[-1] / PI + dp),
    )
    if len(f) > 1 and len(p) > 1 and np.isfinite(rho).any() and np.nanmax(rho) > 1 > np.nanmin(rho):
        ax[0].contour(f, p / PI, np.ma.masked_invalid(rho), levels=[1.0], colors="cyan", linewidths=1)
    fig.colorbar(im, ax=ax[0], label="spectral radius (half-stride map)")
    ax[0].set(xlabel="ω/2π", ylabel="φ0 / π", title="Floquet spectral radius (gray: no orbit; cyan: 1)")
    for phi0 in (0.0, 0.175 * PI, 0.35 * PI):
        k = int(np.argmin(np.abs(p - phi0)))
        ax[1].plot(f, rho[k], marker="o", ms=3, label=f"φ0 = {p[k] / PI:.3g}π")
    ax[1].axhline(1, color="gray", lw=0.8)
    ax[1].set_ylim(0.5, 1.2)
    ax[1].set(xlabel="ω/2π", ylabel="spectral radius", title="against frequency (d_l = 0; > 1.2 off the axis)")
    ax[1].legend()
    fig.suptitle("Beyond the paper: stability of the periodic orbit")
    return fig


PLOTS: dict[str, Callable[[D.FigureData, Any], Any]] = {
    "fig2": plot_fig2,
    "fig3": plot_fig3,
    "fig4": plot_fig4,
    "fig5_6": plot_fig5_6,
    "fig7": plot_fig7,
    "fig8": plot_fig8,
    "fig9": plot_fig9,
    "fig10": plot_fig10,
    "fig11": plot_fig11,
    "floquet": plot_floquet,
}


def make(name: str, out: Path, grid: D.Grid, progress: D.Progress = lambda n: None) -> dict[str, Any]:
    """Computes figure ``name``, writes its CSVs and ``<name>.png`` into ``out``; returns its
    summary (with the file names)."""
    fn, _ = D.FIGURES[name]
    fd = fn(grid, progress)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for table, cols in fd.tables.items():
        write_csv(out / f"{table}.csv", cols)
        files.append(f"{table}.csv")
    plt = _plt()
    fig = PLOTS[name](fd, plt)
    fig.savefig(out / f"{name}.png", dpi=DPI)
    plt.close(fig)
    files.append(f"{name}.png")
    return {"files": files, **fd.summary}


def to_json(obj: Any) -> str:
    """JSON with numpy scalars and NaN (as null) handled."""

    def conv(o: Any) -> Any:
        if isinstance(o, dict):
            return {str(k): conv(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [conv(v) for v in o]
        if isinstance(o, (np.integer,)):
            return int(o)
        if isinstance(o, (float, np.floating)):
            return None if math.isnan(o) else float(o)
        if isinstance(o, np.ndarray):
            return conv(o.tolist())
        return o

    return json.dumps(conv(obj), indent=2)
