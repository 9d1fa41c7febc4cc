"""The data behind the figures of the paper's section III, without plotting.

Each ``figN`` function returns a :class:`FigureData`: named tables (the CSVs behind the plot, one
dict of equal-length columns each) and a ``summary`` of the numbers ``docs/paper.md`` compares with
the paper. The sweeps (Figs. 4, 8, 11 and the Floquet maps) run in parallel in Rust
(``_hexrun.orbit_sweep`` and ``_hexrun.PaperOrbit.region_of_attraction``, over
``hexrun_core::sweep``); Python only splits them into chunks so that a progress bar advances.
A :class:`Grid` sets the sweep resolutions: :meth:`Grid.paper` is the full run, :meth:`Grid.quick`
the reduced one of the tests.

Everything is dimensionless (m = g = h0 = 1). Legs are ordered LF, RM, LH, RF, LM, RH; the left
tripod is LF, RM, LH.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexrun_gym import _hexrun
from hexrun_gym.research.simulator import LEGS, FixedPoint, ModelParams, Record, Simulator, find_fixed_point

PI = math.pi
#: The SLIP-like interleg phase of the paper (Figs. 7-11).
PHI0_SLIP = 0.175 * PI
#: The three interleg phases of Figs. 5 and 6: hind leg leads, simultaneous touchdown, front leads.
PHI0_CASES = (0.0, 0.175 * PI, 0.35 * PI)
#: Left tripod and the index of each of its legs in the per-leg arrays.
LEFT_TRIPOD = ("LF", "RM", "LH")
POSITIONS = ("front", "middle", "hind")
#: Legs per position (left tripod leg first).
POSITION_LEGS = {"front": ("LF", "RF"), "middle": ("RM", "LM"), "hind": ("LH", "RH")}
#: The four Fig. 8 variants of the other initial states: (name, z offset, θ_b, θ̇_b).
ROA_VARIANTS: tuple[tuple[str, float, float | None, float | None], ...] = (
    ("fixed point", 0.0, None, None),
    ("z* + 0.2", 0.2, None, None),
    ("theta_b = 0", 0.0, 0.0, None),
    ("theta_b_dot = 0.5", 0.0, None, 0.5),
)
#: Fig. 8's leg dampings: left column, right column.
ROA_DAMPINGS = (0.01, 0.1)

Table = dict[str, Any]
Progress = Callable[[int], None]


def leg_index(name: str) -> int:
    return LEGS.index(name)


@dataclass(frozen=True)
class Grid:
    """Resolutions of the sweeps."""

    #: Fig. 4: frequencies and leg dampings (φ0 = 0), plus the φ0 = 0.175π, d_l = 0 curve.
    fig4_frequency: tuple[float, ...]
    fig4_damping: tuple[float, ...] = (0.0, 0.05, 0.1, 0.2)
    #: Fig. 3: frequencies of the orbits drawn.
    fig3_frequency: tuple[float, ...] = (0.5, 0.7, 0.9, 1.1)
    #: Fig. 8: the grid of initial (ẋ, ż) and the settle criterion.
    roa_xd: tuple[float, float, int] = (0.0, 2.0, 20)
    roa_zd: tuple[float, float, int] = (-1.0, 1.0, 20)
    roa_tol: float = 1e-3
    roa_max_strides: int = 60
    #: Fig. 11: leg dampings and frequencies (φ0 = 0.175π).
    fig11_damping: tuple[float, ...] = tuple(round(0.02 * k, 10) for k in range(11))
    fig11_frequency: tuple[float, ...] = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    #: Floquet map: frequencies × interleg phases (d_l = 0).
    floquet_frequency: tuple[float, ...] = tuple(round(0.3 + 0.025 * k, 10) for k in range(37))
    floquet_phi0: tuple[float, ...] = tuple(round(0.025 * k * PI, 12) for k in range(21))
    #: Points per call into Rust (the progress bar advances per chunk).
    chunk: int = 16

    @staticmethod
    def paper() -> Grid:
        """The full run of ``hexrun paper``."""
        return Grid(fig4_frequency=tuple(round(0.3 + 0.05 * k, 10) for k in range(19)))

    @staticmethod
    def quick() -> Grid:
        """A reduced grid for tests (a few seconds in all)."""
        return Grid(
            fig4_frequency=(0.5, 0.75, 1.0),
            fig4_damping=(0.0, 0.1),
            fig3_frequency=(0.5, 0.9),
            roa_xd=(0.4, 1.4, 3),
            roa_zd=(-0.4, 0.4, 2),
            roa_max_strides=40,
            fig11_damping=(0.0, 0.1),
            fig11_frequency=(0.5, 0.8),
            floquet_frequency=(0.5, 0.8),
            floquet_phi0=(0.0, PHI0_SLIP),
        )


@dataclass
class FigureData:
    """The tables (CSV name → columns) and summary numbers of one figure."""

    tables: dict[str, Table]
    summary: dict[str, Any] = field(default_factory=dict)


# ---- helpers ---------------------------------------------------------------------------------


def params(frequency: float = 0.5, phi0: float = 0.0, d_l: float = 0.0, slip: bool = False) -> ModelParams:
    """Table II with the swept parameters of section III."""
    return ModelParams(frequency=frequency, phi0=phi0, d_l=d_l, slip=slip)


def orbit(frequency: float, phi0: float, d_l: float, slip: bool = False) -> FixedPoint:
    """The periodic orbit (ValueError if there is none)."""
    return find_fixed_point(params(frequency, phi0, d_l, slip))


def run_orbit(fp: FixedPoint, p: ModelParams, half_strides: int, dt: float) -> Record:
    """Records ``half_strides`` half strides from the orbit's apex."""
    sim = Simulator(p)
    sim.set_state(fp)
    return sim.run(half_strides=half_strides, dt=dt)


def regular(rec: Record) -> NDArray[np.bool_]:
    """The samples on the regular time grid (the apex samples are extra)."""
    return ~rec.is_apex


def apex_tuple(fp: FixedPoint) -> tuple[float, ...]:
    """SPEC §9's apex tuple (ẋ, ż, θ̇_b, z, θ_b, φ)."""
    return (fp.xd, fp.zd, fp.thd, fp.z, fp.th, fp.phase)


def apex_distances(rec: Record, fp: FixedPoint, ground: Callable[[float], float] | None = None) -> NDArray[np.float64]:
    """Distance of each apex of ``rec`` to the orbit's apex: the engine's
    ``hexrun_core::Apex::distance`` (largest coordinate difference) of the canonical state (the
    phase taken mod the tripod swap), z above the ground under the COM."""
    k = rec.is_apex
    body = rec.body[k]
    zg = np.array([ground(v) for v in body[:, 0]]) if ground else np.zeros(len(body))
    apex = (fp.xd, fp.thd, fp.z, fp.th, fp.phase)
    return np.asarray(_hexrun.apex_distances(body.tolist(), rec.phase[k].tolist(), zg.tolist(), apex))


def strides_to_settle(dist: NDArray[np.float64], tol: float) -> int | None:
    """Full strides after which every later apex is within ``tol``: the engine's one definition
    (``hexrun_core::sweep::settled``, used by the region-of-attraction maps too); None if the
    last apexes are still off."""
    n = _hexrun.strides_to_settle([float(d) for d in dist], float(tol))
    return None if n is None else int(n)


def footfall(rec: Record, legs: Sequence[str] = LEFT_TRIPOD) -> tuple[list[str], float]:
    """The touchdown order of a tripod and its spread in time: the tightest run of consecutive
    touchdowns that contains each leg once."""
    tds = sorted((t, str(leg)) for t, kind, leg in rec.events if kind == "touchdown" and leg in legs)
    best: tuple[float, list[str]] | None = None
    n = len(legs)
    for i in range(len(tds) - n + 1):
        run = tds[i : i + n]
        if {leg for _, leg in run} == set(legs):
            spread = run[-1][0] - run[0][0]
            if best is None or spread < best[0]:
                best = (spread, [leg for _, leg in run])
    if best is None:
        return [], float("nan")
    return [str(leg) for leg in best[1]], best[0]


def order_name(order: Sequence[str]) -> str:
    """'hind-middle-front' style name of a touchdown order."""
    pos = {"F": "front", "M": "middle", "H": "hind"}
    return "-".join(pos[leg[1]] for leg in order)


def flight_fraction(rec: Record) -> float:
    """Fraction of the regular samples with no leg in stance."""
    r = regular(rec)
    return float(np.mean(np.all(rec.contacts[r] == 0, axis=1)))


def linspace(spec: tuple[float, float, int]) -> NDArray[np.float64]:
    lo, hi, n = spec
    return np.linspace(lo, hi, int(n))


def chunks(n: int, size: int) -> Iterable[slice]:
    for a in range(0, n, size):
        yield slice(a, min(a + size, n))


def _noop(_: int) -> None:
    return None


def sweep(
    frequency: Sequence[float],
    phi0: Sequence[float],
    d_l: Sequence[float],
    chunk: int = 16,
    progress: Progress = _noop,
    continuation: bool = True,
) -> dict[str, Any]:
    """Periodic orbits for the points (frequency[k], phi0[k], d_l[k]), in Rust chunks. With
    ``continuation``, points without an orbit from the core's default start are retried from the
    apex of the nearest point that has one (a few rounds, in parallel); the ``start`` column says
    which start found each orbit."""
    f, p, d = (np.asarray(v, dtype=float) for v in (frequency, phi0, d_l))
    n = len(f)
    parts: list[dict[str, Any]] = []
    for s in chunks(n, chunk):
        parts.append(_hexrun.orbit_sweep(list(f[s]), list(p[s]), list(d[s])))
        progress(s.stop - s.start)
    out = _concatenate(parts)
    out["start"] = np.array(["default"] * n, dtype=object)
    if continuation:
        _continue_from_neighbours(out, f, p, d)
    out["frequency"], out["phi0"], out["d_l"] = f, p, d
    return out


def _concatenate(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The chunks' columns joined: arrays concatenated, lists chained."""
    out: dict[str, Any] = {}
    for key in parts[0]:
        if isinstance(parts[0][key], np.ndarray):
            out[key] = np.concatenate([q[key] for q in parts])
        else:
            out[key] = [v for q in parts for v in q[key]]
    return out


def _continue_from_neighbours(out: dict[str, Any], f: np.ndarray, p: np.ndarray, d: np.ndarray) -> None:
    """Retries the points of ``out`` without an orbit from the apex of the nearest point with one
    (a few rounds, each point and neighbour pair once), updating ``out`` in place."""
    # Scaled so that one grid step of each parameter weighs about the same.
    coords = np.stack([f / 0.05, p / (0.025 * PI), d / 0.02], axis=1)
    tried: set[tuple[int, int]] = set()
    for _ in range(4):
        jobs = _nearest_orbit_jobs(out["ok"], coords, tried)
        if not jobs:
            break
        ks = [int(k) for k, _ in jobs]
        guesses: list[tuple[float, float, float, float, float] | None] = []
        for _, j in jobs:
            xd, _, thd, z, th, phase = (float(v) for v in out["apex"][j])
            guesses.append((xd, thd, z, th, phase))
        r = _hexrun.orbit_sweep(list(f[ks]), list(p[ks]), list(d[ks]), guesses=guesses)
        for m, (k, j) in enumerate(jobs):
            if r["ok"][m]:
                for key, v in r.items():
                    out[key][k] = v[m]
                out["start"][k] = f"from the orbit at f = {f[j]:g}, phi0 = {p[j] / PI:g}pi, d_l = {d[j]:g}"


def _nearest_orbit_jobs(ok_mask: np.ndarray, coords: np.ndarray, tried: set[tuple[int, int]]) -> list[tuple[int, int]]:
    """(point without an orbit, its nearest point with one) pairs not tried yet (added to ``tried``)."""
    ok = np.nonzero(ok_mask)[0]
    jobs = []
    for k in map(int, np.nonzero(~ok_mask)[0]):
        if len(ok) == 0:
            break
        dist = np.linalg.norm(coords[ok] - coords[k], axis=1)
        j = int(ok[np.argsort(dist)][0])
        if (k, j) not in tried:
            tried.add((k, j))
            jobs.append((k, j))
    return jobs


def sweep_table(r: dict[str, Any]) -> Table:
    """The CSV columns of an orbit sweep."""
    apex = r["apex"]
    t: Table = {
        "frequency": r["frequency"],
        "phi0": r["phi0"],
        "d_l": r["d_l"],
        "ok": r["ok"].astype(int),
        "mean_speed": r["mean_speed"],
        "half_period": r["half_period"],
        "spectral_radius": r["spectral_radius"],
        "cost_of_transport": r["cost_of_transport"],
        "body_energy_fluctuation": r["body_energy_fluctuation"],
        "positive_work_ratio": r["positive_work_ratio"],
    }
    for i, name in enumerate(("xd", "zd", "thd", "z", "th", "phase")):
        t[f"apex_{name}"] = apex[:, i]
    t["start"] = r["start"]
    t["error"] = np.array([e or "" for e in r["error"]], dtype=object)
    return t


def record_table(rec: Record, legs: Sequence[str] = LEGS, extra: dict[str, Any] | None = None) -> Table:
    """Regular samples of a record: time, body state, phase, per leg f_x, f_z, contact, powers."""
    r = regular(rec)
    t: Table = dict(extra or {})
    t["time"] = rec.time[r]
    for i, name in enumerate(("x", "z", "theta", "xd", "zd", "thd")):
        t[name] = rec.body[r, i]
    t["phase"] = rec.phase[r]
    for leg in legs:
        i = leg_index(leg)
        t[f"fx_{leg}"] = rec.force[r, i, 0]
        t[f"fz_{leg}"] = rec.force[r, i, 1]
        t[f"contact_{leg}"] = rec.contacts[r, i]
    t["fx_total"] = rec.force[r, :, 0].sum(axis=1)
    t["fz_total"] = rec.force[r, :, 1].sum(axis=1)
    return t


def concat(tables: Sequence[Table]) -> Table:
    """Stacks tables with the same columns."""
    return {k: np.concatenate([np.asarray(t[k]) for t in tables]) for k in tables[0]}


def with_constant(t: Table, **cols: Any) -> Table:
    n = len(next(iter(t.values())))
    return {**{k: np.full(n, v, dtype=object if isinstance(v, str) else float) for k, v in cols.items()}, **t}


# ---- the figures -------------------------------------------------------------------------------


def fig2(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Steady running at φ0 = 0, f = 0.5, d = 0: the transient from a plain start converging to
    the period-1 gait (a), and the left tripod's ground reaction forces on the orbit (b)."""
    p = params(0.5, 0.0, 0.0)
    fp = find_fixed_point(p)
    sim = Simulator(p)
    # A plain start: level body at the nominal height, forward speed 0.9, phase 0.
    sim.reset(z=1.0, theta=0.0, xd=0.9, zd=0.0, thd=0.0, phase=0.0)
    tr = sim.run(half_strides=80, dt=0.01)
    dist = apex_distances(tr, fp)
    steady = run_orbit(fp, p, 4, 0.005)
    order, spread = footfall(steady)
    r = regular(steady)
    t, xd, z = steady.time[r], steady.body[r, 3], steady.body[r, 1]
    one = t < fp.half_period
    # Horizontal kinetic and potential energy in phase: ẋ peaks near the apex (z's maximum).
    lag = float(t[one][np.argmax(xd[one])] - t[one][np.argmax(z[one])])
    lag = (lag + fp.half_period / 2) % fp.half_period - fp.half_period / 2
    peaks = {"xd_peak_minus_z_peak_of_half_stride": lag / fp.half_period}
    fx = {leg: steady.force[r, leg_index(leg), 0] for leg in LEFT_TRIPOD}
    dt = float(np.diff(t).mean())
    impulses = {
        leg: {"braking": float(np.sum(np.minimum(v, 0)) * dt), "propulsive": float(np.sum(np.maximum(v, 0)) * dt)}
        for leg, v in fx.items()
    }
    stance = {leg: float(np.mean(steady.contacts[r, leg_index(leg)] > 0)) for leg in LEFT_TRIPOD}
    fz_max = {leg: float(steady.force[r, leg_index(leg), 1].max()) for leg in LEFT_TRIPOD}
    progress(1)
    return FigureData(
        tables={
            "fig2a_trajectories": record_table(tr, legs=()),
            "fig2b_grf": record_table(steady, legs=LEFT_TRIPOD),
        },
        summary={
            "fixed_point": apex_tuple(fp),
            "mean_speed": fp.mean_speed,
            "spectral_radius": fp.spectral_radius,
            "transient_strides_to_1e-3": strides_to_settle(dist, 1e-3),
            "transient_fell": tr.failure,
            "footfall_order": order,
            "footfall": order_name(order),
            "touchdown_spread": spread,
            "flight_fraction": flight_fraction(steady),
            "stance_fraction": stance,
            "fz_max": fz_max,
            "fx_impulse_per_half_stride": {k: {kk: vv / 4 for kk, vv in v.items()} for k, v in impulses.items()},
            **peaks,
        },
    )


def fig3(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Periodic orbits in state space for several frequencies (φ0 = 0, d = 0): one stride each."""
    tables, amps = [], {}
    for f in grid.fig3_frequency:
        p = params(f, 0.0, 0.0)
        fp = find_fixed_point(p)
        rec = run_orbit(fp, p, 2, 0.005 / f)
        t = record_table(rec, legs=())
        t["time"] = t["time"] - t["time"][0]
        tables.append(with_constant(t, frequency=f))
        amp = {k: float(np.ptp(t[k])) for k in ("z", "theta", "xd", "zd", "thd")}
        amps[f"{f:g}"] = {"mean_speed": fp.mean_speed, "peak_to_peak": amp}
        progress(1)
    return FigureData(tables={"fig3_orbits": concat(tables)}, summary={"orbits": amps})


def fig4(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Mean forward speed against frequency for several leg dampings (φ0 = 0, d_h = 0), and the
    φ0 = 0.175π, d_l = 0 curve that SPEC §9 quotes."""
    fs, ds, ps = [], [], []
    for d in grid.fig4_damping:
        for f in grid.fig4_frequency:
            fs.append(f)
            ds.append(d)
            ps.append(0.0)
    for f in grid.fig4_frequency:
        fs.append(f)
        ds.append(0.0)
        ps.append(PHI0_SLIP)
    r = sweep(fs, ps, ds, grid.chunk, progress)
    t = sweep_table(r)
    summary: dict[str, Any] = {"curves": {}}
    for phi0, dampings in ((0.0, grid.fig4_damping), (PHI0_SLIP, (0.0,))):
        for d in dampings:
            m = (t["phi0"] == phi0) & (t["d_l"] == d)
            ok = m & (t["ok"] == 1)
            f, v = t["frequency"][ok], t["mean_speed"][ok]
            c: dict[str, Any] = {
                "converged": [float(x) for x in f],
                "no_orbit": [float(x) for x in t["frequency"][m & (t["ok"] == 0)]],
                "speed": {f"{a:g}": float(b) for a, b in zip(f, v)},
            }
            if len(f) >= 3:
                a, b = np.polyfit(f, v, 1)
                pred = a * f + b
                c["linear_fit"] = {
                    "slope": float(a),
                    "intercept": float(b),
                    "r2": float(1 - np.sum((v - pred) ** 2) / np.sum((v - v.mean()) ** 2)),
                }
            summary["curves"][f"phi0={phi0 / PI:g}pi,d_l={d:g}"] = c
    return FigureData(tables={"fig4_speed": t}, summary=summary)


def _phase_case(phi0: float) -> tuple[FixedPoint, Record, Record]:
    p = params(0.5, phi0, 0.0)
    fp = find_fixed_point(p)
    # One stride on a fine grid for the forces, and three for the footfall search.
    rec = run_orbit(fp, p, 2, 0.002)
    long = run_orbit(fp, p, 6, 0.01)
    return fp, rec, long


def fig5_6(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Single-leg and total ground reaction forces (Fig. 5), trajectories and orbits (Fig. 6) for
    the three interleg phases of PHI0_CASES (f = 0.5, d = 0)."""
    tables, cases = [], {}
    for phi0 in PHI0_CASES:
        fp, rec, long = _phase_case(phi0)
        order, spread = footfall(long)
        t = record_table(rec, legs=LEFT_TRIPOD)
        t["time"] = t["time"] - t["time"][0]
        tables.append(with_constant(t, phi0=phi0))
        r = regular(rec)
        fx_tot, fz_tot = rec.force[r, :, 0].sum(axis=1), rec.force[r, :, 1].sum(axis=1)
        cases[f"{phi0 / PI:g}pi"] = {
            "fixed_point": apex_tuple(fp),
            "mean_speed": fp.mean_speed,
            "spectral_radius": fp.spectral_radius,
            "footfall_order": order,
            "footfall": order_name(order),
            "touchdown_spread": spread,
            "touchdown_spread_of_half_stride": spread / fp.half_period,
            "flight_fraction": flight_fraction(rec),
            "total_fx_range": [float(fx_tot.min()), float(fx_tot.max())],
            "total_fz_max": float(fz_tot.max()),
            "pitch_peak_to_peak": float(np.ptp(rec.body[r, 2])),
            "xd_peak_to_peak": float(np.ptp(rec.body[r, 3])),
            "stance_duration": {
                leg: float(np.mean(rec.contacts[r, leg_index(leg)] > 0) * 2 * fp.half_period) for leg in LEFT_TRIPOD
            },
        }
        progress(1)
    return FigureData(tables={"fig5_6_phases": concat(tables)}, summary={"cases": cases})


def _friction_demand(rec: Record, mu: float = 0.8) -> dict[str, float]:
    """|f_x| / f_z of the sticking legs (f_z > 0.05, so that the instants of touchdown and
    lift-off do not count): its largest value and the fraction of stance samples above ``mu``."""
    fx, fz = rec.force[:, :, 0], rec.force[:, :, 1]
    m = (rec.contacts == 1) & (fz > 0.05)
    ratio = np.abs(fx[m]) / fz[m]
    return {
        "max_ratio_sticking": float(ratio.max()) if m.any() else 0.0,
        "fraction_above_mu": float(np.mean(ratio > mu)) if m.any() else 0.0,
    }


def fig7(grid: Grid, progress: Progress = _noop) -> FigureData:
    """The transient from the apex with zero initial velocities (f = 0.5, φ0 = 0.175π,
    d_l = 0.1, slip on), and for contrast slip off with d_l = 0."""
    tables, summary = [], {}
    for name, d, slip in (("d_l=0.1, slip on", 0.1, True), ("d_l=0, slip off", 0.0, False)):
        p = params(0.5, PHI0_SLIP, d, slip)
        fp = find_fixed_point(p)
        sim = Simulator(p)
        sim.reset(z=fp.z, theta=fp.th, xd=0.0, zd=0.0, thd=fp.thd, phase=fp.phase)
        rec = sim.run(half_strides=60, dt=0.01)
        dist = apex_distances(rec, fp)
        slips = sum(1 for _, kind, _ in rec.events if kind == "slip_start")
        t = record_table(rec, legs=LEFT_TRIPOD)
        tables.append(with_constant(t, case=name))
        summary[name] = {
            "fixed_point": apex_tuple(fp),
            "fell": rec.failure,
            "strides_to_1e-3": strides_to_settle(dist, 1e-3),
            "strides_to_1e-2": strides_to_settle(dist, 1e-2),
            "slip_events": slips,
            "friction_demand": _friction_demand(rec),
        }
        progress(1)
    return FigureData(tables={"fig7_transient": concat(tables)}, summary=summary)


def fig8(grid: Grid, progress: Progress = _noop) -> FigureData:
    """The eight region-of-attraction maps: full strides until the gait settles (within
    ``grid.roa_tol`` of the apex, every later apex) from the apex with initial (ẋ, ż) on the grid,
    for d_l = 0.01 (left) and 0.1 (right) and the four variants of ROA_VARIANTS; slip on."""
    xd, zd = linspace(grid.roa_xd), linspace(grid.roa_zd)
    cols: dict[str, list[Any]] = {k: [] for k in ("panel", "d_l", "variant", "xd0", "zd0", "strides")}
    summary: dict[str, Any] = {
        "grid": {"xd0": [float(xd[0]), float(xd[-1]), len(xd)], "zd0": [float(zd[0]), float(zd[-1]), len(zd)]},
        "criterion": {
            "tol": grid.roa_tol,
            "max_strides": grid.roa_max_strides,
            "codes": {"-1": "fell", "-2": "not settled"},
        },
        "orbits": {},
        "panels": {},
    }
    letters = iter("abcdefgh")
    for variant, z_off, th, thd in ROA_VARIANTS:
        for d in ROA_DAMPINGS:
            panel = next(letters)
            orb = _hexrun.PaperOrbit(0.5, PHI0_SLIP, d, slip=True)
            summary["orbits"][f"d_l={d:g}"] = list(orb.apex)
            rows = []
            for k in range(len(zd)):
                rows.append(
                    orb.region_of_attraction(
                        list(xd),
                        [float(zd[k])],
                        z_offset=z_off,
                        th=th,
                        thd=thd,
                        tol=grid.roa_tol,
                        max_strides=grid.roa_max_strides,
                    )[0]
                )
                progress(len(xd))
            m = np.array(rows)
            for i, v in enumerate(zd):
                for j, u in enumerate(xd):
                    for key, val in (("panel", panel), ("d_l", d), ("variant", variant)):
                        cols[key].append(val)
                    for key, val in (("xd0", float(u)), ("zd0", float(v)), ("strides", int(m[i, j]))):
                        cols[key].append(val)
            s = m[m >= 0]
            summary["panels"][panel] = {
                "d_l": d,
                "variant": variant,
                "settled_fraction": float(np.mean(m >= 0)),
                "fell_fraction": float(np.mean(m == -1)),
                "not_settled_fraction": float(np.mean(m == -2)),
                "median_strides": float(np.median(s)) if len(s) else None,
                "mean_strides": float(np.mean(s)) if len(s) else None,
            }
    summary["simulations"] = len(cols["panel"])
    return FigureData(
        tables={
            "fig8_roa": {k: np.array(v, dtype=object if k in ("panel", "variant") else float) for k, v in cols.items()}
        },
        summary=summary,
    )


def fig9(grid: Grid, progress: Progress = _noop) -> FigureData:
    """25 % step-down and step-up (f = 0.5, φ0 = 0.175π) at x = 2 from the orbit's apex, for
    d_l = 0.1 (the paper) and d_l = 0 (contrast)."""
    edge, dh = 2.0, 0.25
    tables, summary = [], {}
    for d in (0.1, 0.0):
        p = params(0.5, PHI0_SLIP, d)
        fp = find_fixed_point(p)
        for name, h in (("step down", -dh), ("step up", dh)):
            sim = Simulator(p, terrain=("steps", [edge], [h]))
            sim.set_state(fp)
            rec = sim.run(half_strides=60, dt=0.01)
            ground = lambda x, h=h: h if x >= edge else 0.0  # noqa: E731
            dist = apex_distances(rec, fp, ground)
            t = record_table(rec, legs=())
            t["ground"] = np.where(t["x"] >= edge, h, 0.0)
            tables.append(with_constant(t, case=name, d_l=d))
            summary[f"{name}, d_l={d:g}"] = {
                "fell": rec.failure,
                "strides_to_1e-3": strides_to_settle(dist, 1e-3),
                "strides_to_1e-2": strides_to_settle(dist, 1e-2),
                "largest_apex_deviation": float(dist.max()) if len(dist) else None,
                "final_apex_deviation": float(dist[-1]) if len(dist) else None,
            }
            progress(1)
    return FigureData(tables={"fig9_steps": concat(tables)}, summary={"edge_x": edge, "step": dh, "cases": summary})


def fig10(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Actuator power over one stride per leg and hip (f = 0.5, φ0 = 0.175π, d = 0)."""
    p = params(0.5, PHI0_SLIP, 0.0)
    fp = find_fixed_point(p)
    rec = run_orbit(fp, p, 2, 0.002)
    r = regular(rec)
    t: Table = {"time": rec.time[r] - rec.time[r][0]}
    dt = float(np.diff(t["time"]).mean())
    work: dict[str, Any] = {}
    for pos in POSITIONS:
        for kind, arr in (("leg", rec.power_leg), ("hip", rec.power_hip)):
            w_net, w_pos, w_neg = [], [], []
            for leg in POSITION_LEGS[pos]:
                v = arr[r, leg_index(leg)]
                t[f"power_{kind}_{leg}"] = v
                w_net.append(np.sum(v[:-1]) * dt)
                w_pos.append(np.sum(np.maximum(v[:-1], 0)) * dt)
                w_neg.append(np.sum(np.minimum(v[:-1], 0)) * dt)
            work[f"{pos} {kind}"] = {
                "net_work_per_stride": float(np.mean(w_net)),
                "positive_work_per_stride": float(np.mean(w_pos)),
                "negative_work_per_stride": float(np.mean(w_neg)),
            }
    progress(1)
    return FigureData(
        tables={"fig10_power": t},
        summary={
            "per_actuator": work,
            "body_energy_fluctuation": fp.body_energy_fluctuation,
            "positive_work_ratio": fp.positive_work_ratio,
            "cost_of_transport": fp.cost_of_transport,
        },
    )


def fig11(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Cost of transport (eq. 9) against leg damping and frequency (φ0 = 0.175π)."""
    fs, ds = [], []
    for f in grid.fig11_frequency:
        for d in grid.fig11_damping:
            fs.append(f)
            ds.append(d)
    r = sweep(fs, [PHI0_SLIP] * len(fs), ds, grid.chunk, progress)
    t = sweep_table(r)
    curves = {}
    for f in grid.fig11_frequency:
        m = (t["frequency"] == f) & (t["ok"] == 1)
        d, c = t["d_l"][m], t["cost_of_transport"][m]
        e: dict[str, Any] = {"cot": {f"{a:g}": float(b) for a, b in zip(d, c)}}
        if len(d) >= 2:
            a, b = np.polyfit(d, c, 1)
            e["slope"], e["intercept"] = float(a), float(b)
        curves[f"{f:g}"] = e
    cot0 = [v["cot"].get("0") for v in curves.values() if "0" in v["cot"]]
    return FigureData(
        tables={"fig11_cot": t},
        summary={"curves": curves, "cot_at_d0_range": [min(cot0), max(cot0)] if cot0 else None},
    )


def floquet(grid: Grid, progress: Progress = _noop) -> FigureData:
    """Beyond the paper: the spectral radius of the half-stride return map against frequency and
    φ0 (d_l = 0), and at the paper's gait against leg damping."""
    fs, ps = [], []
    for phi0 in grid.floquet_phi0:
        for f in grid.floquet_frequency:
            fs.append(f)
            ps.append(phi0)
    r = sweep(fs, ps, [0.0] * len(fs), grid.chunk, progress)
    t = sweep_table(r)
    ok = t["ok"] == 1
    rho = t["spectral_radius"]
    stable = ok & (rho < 1)
    best = int(np.nanargmin(np.where(ok, rho, np.nan))) if ok.any() else None
    return FigureData(
        tables={"floquet_map": t},
        summary={
            "points": len(fs),
            "with_orbit": int(ok.sum()),
            "stable": int(stable.sum()),
            "unstable_orbits": int((ok & (rho >= 1)).sum()),
            "smallest_radius": None
            if best is None
            else {
                "frequency": float(t["frequency"][best]),
                "phi0_over_pi": float(t["phi0"][best] / PI),
                "radius": float(rho[best]),
            },
        },
    )


#: Figure name → (data function, number of progress units for a grid).
FIGURES: dict[str, tuple[Callable[[Grid, Progress], FigureData], Callable[[Grid], int]]] = {
    "fig2": (fig2, lambda g: 1),
    "fig3": (fig3, lambda g: len(g.fig3_frequency)),
    "fig4": (fig4, lambda g: len(g.fig4_frequency) * (len(g.fig4_damping) + 1)),
    "fig5_6": (fig5_6, lambda g: len(PHI0_CASES)),
    "fig7": (fig7, lambda g: 2),
    "fig8": (fig8, lambda g: 8 * g.roa_xd[2] * g.roa_zd[2]),
    "fig9": (fig9, lambda g: 4),
    "fig10": (fig10, lambda g: 1),
    "fig11": (fig11, lambda g: len(g.fig11_frequency) * len(g.fig11_damping)),
    "floquet": (floquet, lambda g: len(g.floquet_frequency) * len(g.floquet_phi0)),
}
