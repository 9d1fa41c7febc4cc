"""Parameter studies (``hexrun sweep``): grids of model parameters and initial conditions.

Per grid point: the periodic orbit as the fixed point of the apex return map (its apex state),
the Floquet multipliers of the half-stride map and their spectral radius, the mean speed, the cost
of transport, and, when the grid gives a start, the full strides until the gait from that start
settles on the orbit (membership of the start in the orbit's region of attraction, Fig. 8).

The physics is ``hexrun_core::study`` behind one compiled call, ``_hexrun.study_chunk``, which
runs a chunk of points on a rayon pool. The points are split into chunks of fixed size; a chunk is
computed either in this process (``backend="rayon"``) or as a Ray task (``backend="ray"``: a local
embedded Ray by default, a cluster with ``address`` or ``RAY_ADDRESS``). Each point is computed
on its own, so the numbers are the same from either backend, with any number of threads.

An output directory holds::

    manifest.json           the grid, the settings and their fingerprint
    chunks/chunk-00000.csv  one file per finished chunk (written atomically)
    results.csv             all points, in grid order (results.parquet too with pyarrow)
    sweep.png               heat maps (2-D grids) or lines (1-D)

A killed sweep restarted on the same directory computes only the chunks that have no file; a
different grid or different settings are refused (or, with ``fresh=True``, started afresh).

>>> spec = SweepSpec.from_args(["frequency=0.5:0.7:3"], sets=["start.xd=0.6"])  # doctest: +SKIP
>>> result = run_sweep(spec, "sweep-out")  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import shutil
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hexrun_gym import _hexrun
from hexrun_gym._hexrun import ModelParams
from hexrun_gym.optional import require
from hexrun_gym.params import h_range

#: Version of the output directory's layout (part of the fingerprint).
FORMAT = "hexrun-sweep/1"
#: Initial-condition fields: grid name → key of ``_hexrun.study_chunk``'s start. Each replaces
#: the orbit's apex coordinate (ż: 0); ``start.dz`` is added to the height instead.
START_FIELDS: dict[str, str] = {
    "start.xd": "xd",
    "start.zd": "zd",
    "start.z": "z",
    "start.dz": "dz",
    "start.th": "th",
    "start.thd": "thd",
    "start.phase": "phase",
}
#: Leg positions of a per-position field (``k_l.front``); the bare name sets all three.
POSITIONS: tuple[str, ...] = tuple(_hexrun.POSITION_NAMES)
#: The columns of a point's orbit, after the grid's own columns.
ORBIT_COLUMNS: tuple[str, ...] = (
    "ok",
    "apex_xd",
    "apex_zd",
    "apex_thd",
    "apex_z",
    "apex_th",
    "apex_phase",
    "spectral_radius",
    "mean_speed",
    "cost_of_transport",
    "half_period",
    "half_stride_length",
    "body_energy_fluctuation",
    "positive_work_ratio",
    "residual",
    "newton",
    "floquet",
)
#: With a start: full strides to settle (empty if the body fell or did not settle within
#: ``max_strides``), the outcome, and whether the start lies in the region of attraction.
TRANSIENT_COLUMNS: tuple[str, ...] = ("strides_to_settle", "outcome", "in_region")
#: ``study_chunk``'s strides codes.
OUTCOMES = {-1: "fell", -2: "not settled", -3: ""}
#: The quantities plotted, with their labels.
PLOTTED: dict[str, str] = {
    "spectral_radius": "spectral radius |λ|max",
    "mean_speed": "mean speed",
    "cost_of_transport": "cost of transport",
    "strides_to_settle": "strides to settle",
}
#: Default points per chunk: the unit of resumption and of a Ray task.
DEFAULT_CHUNK = 16


# ---- the grid -------------------------------------------------------------------------------------


def _param_names() -> list[str]:
    return list(ModelParams.field_names())


def _is_bool_field(name: str) -> bool:
    return isinstance(ModelParams().to_dict()[name], bool)


def _is_per_position(name: str) -> bool:
    return isinstance(ModelParams().to_dict()[name], tuple)


def check_name(name: str) -> None:
    """A grid or ``--set`` name: a ModelParams field, ``field.front|middle|hind`` for a
    per-position one, or a start field; ValueError listing the known names otherwise."""
    base, _, pos = name.partition(".")
    if name in START_FIELDS:
        return
    if base in _param_names() and (not pos or (pos in POSITIONS and _is_per_position(base))):
        return
    per_pos = [n for n in _param_names() if _is_per_position(n)]
    raise ValueError(
        f"unknown sweep parameter {name!r}: known are the ModelParams fields ({', '.join(_param_names())}), "
        f"a per-position one with .{'/.'.join(POSITIONS)} ({', '.join(per_pos)}), "
        f"and the start fields ({', '.join(START_FIELDS)})"
    )


def _number(name: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{name} = {text!r}: not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} = {text}: allowed a finite number")
    return v


def _value(name: str, text: str) -> float | bool:
    if name in _param_names() and _is_bool_field(name):
        t = text.strip().lower()
        if t in ("1", "true", "yes", "on"):
            return True
        if t in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"{name} = {text!r}: allowed true or false")
    return _number(name, text)


#: Most points of a grid (and values of one axis), checked before any is made.
MAX_POINTS = 10_000_000


@dataclass(frozen=True)
class Axis:
    """One grid axis: a parameter name and its values."""

    name: str
    values: tuple[float | bool, ...]

    @staticmethod
    def parse(text: str) -> Axis:
        """``NAME=LO:HI:N`` (N values from LO to HI inclusive) or ``NAME=V1,V2,...``."""
        name, eq, spec = text.partition("=")
        name = name.strip()
        if not eq or not name or not spec.strip():
            raise ValueError(f"grid axis {text!r}: expected NAME=LO:HI:N or NAME=V1,V2,...")
        check_name(name)
        if ":" in spec:
            if name in _param_names() and _is_bool_field(name):
                raise ValueError(f"grid axis {name}: a bool, give its values (true,false), not LO:HI:N")
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError(f"grid axis {name}: {spec!r} is not LO:HI:N")
            lo, hi = _number(name, parts[0]), _number(name, parts[1])
            try:
                n = int(parts[2])
            except ValueError:
                raise ValueError(f"grid axis {name}: N = {parts[2]!r} is not an integer") from None
            if n < 1 or (n == 1 and lo != hi):
                raise ValueError(f"grid axis {name}: N = {n}: allowed >= 2 (or 1 with LO = HI)")
            if n > MAX_POINTS:
                # Before the values exist: 5e8 of them would take gigabytes.
                raise ValueError(f"grid axis {name}: N = {n}: allowed at most {MAX_POINTS} (a grid's points)")
            values: tuple[float | bool, ...] = tuple(float(v) for v in np.linspace(lo, hi, n))
        else:
            values = tuple(_value(name, v) for v in spec.split(","))
        if len(set(values)) != len(values):
            raise ValueError(f"grid axis {name}: repeated values {list(values)}")
        return Axis(name, values)


def _parse_set(text: str) -> tuple[str, float | bool]:
    name, eq, v = text.partition("=")
    name = name.strip()
    if not eq or not name:
        raise ValueError(f"--set {text!r}: expected NAME=VALUE")
    check_name(name)
    return name, _value(name, v.strip())


@dataclass(frozen=True)
class SweepSpec:
    """A study: the grid (axes, outermost first), fixed values, and the settings of every point.
    The model starts from ``ModelParams.paper()`` (the paper's running gait)."""

    axes: tuple[Axis, ...]
    fixed: tuple[tuple[str, float | bool], ...] = ()
    #: RK4 step.
    h: float = 0.025
    #: Settling: the apex within ``tol`` of the orbit's (largest coordinate difference) ...
    tol: float = 1e-3
    #: ... for every later apex, within this many full strides.
    max_strides: int = 60
    #: Points per chunk.
    chunk: int = DEFAULT_CHUNK

    @staticmethod
    def from_args(
        grid: Sequence[str],
        sets: Sequence[str] = (),
        *,
        h: float = 0.025,
        tol: float = 1e-3,
        max_strides: int = 60,
        chunk: int = DEFAULT_CHUNK,
    ) -> SweepSpec:
        """From ``NAME=LO:HI:N`` axes and ``NAME=VALUE`` fixed values; checks every point."""
        spec = SweepSpec(
            axes=tuple(Axis.parse(g) for g in grid),
            fixed=tuple(_parse_set(s) for s in sets),
            h=h,
            tol=tol,
            max_strides=max_strides,
            chunk=chunk,
        )
        spec.validate()
        return spec

    def to_json(self) -> dict[str, Any]:
        return {
            "axes": [{"name": a.name, "values": list(a.values)} for a in self.axes],
            "fixed": [[k, v] for k, v in self.fixed],
            "h": self.h,
            "tol": self.tol,
            "max_strides": self.max_strides,
            "chunk": self.chunk,
        }

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> SweepSpec:
        return SweepSpec(
            axes=tuple(Axis(a["name"], tuple(a["values"])) for a in d["axes"]),
            fixed=tuple((k, v) for k, v in d["fixed"]),
            h=float(d["h"]),
            tol=float(d["tol"]),
            max_strides=int(d["max_strides"]),
            chunk=int(d["chunk"]),
        )

    def fingerprint(self) -> str:
        """SHA-256 of the grid, the settings, the layout version and hexrun's version."""
        blob = json.dumps({"format": FORMAT, "version": _hexrun.__version__, **self.to_json()}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_points // self.chunk)

    @property
    def has_start(self) -> bool:
        return any(n in START_FIELDS for n in self.names())

    def names(self) -> list[str]:
        return [a.name for a in self.axes] + [k for k, _ in self.fixed]

    def validate(self) -> None:
        """ValueError for a bad grid: naming the parameter and its allowed range."""
        self._validate_names()
        self._validate_numerics()
        self._validate_points()

    def _validate_names(self) -> None:
        """Axes given, and no parameter given twice (also not for all positions and for one)."""
        if not self.axes:
            raise ValueError("a sweep needs at least one grid axis (--grid NAME=LO:HI:N)")
        names = self.names()
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"parameters given twice (as axes or --set): {', '.join(dup)}")
        bases = [n.partition(".")[0] for n in names if n not in START_FIELDS]
        clash = sorted({b for b in bases if b in names and bases.count(b) > 1})
        if clash:
            raise ValueError(f"{', '.join(clash)}: given both for all positions and for one position")

    def _validate_numerics(self) -> None:
        """The step, tolerance, stride limit, chunk size and grid size in their ranges."""
        h_lo, h_hi, h_allowed = h_range()
        if not (math.isfinite(self.h) and h_lo <= self.h <= h_hi):
            raise ValueError(f"h = {self.h}: allowed {h_allowed}")
        if not (math.isfinite(self.tol) and self.tol > 0):
            raise ValueError(f"tol = {self.tol}: allowed (0, inf)")
        if not 1 <= self.max_strides <= 10_000:
            raise ValueError(f"max_strides = {self.max_strides}: allowed [1, 10000]")
        if not 1 <= self.chunk <= 1024:
            raise ValueError(f"chunk = {self.chunk}: allowed [1, 1024] points")
        if self.n_points > MAX_POINTS:
            raise ValueError(f"{self.n_points} points: at most {MAX_POINTS}")

    def _validate_points(self) -> None:
        """Valid model parameters at every grid point."""
        # Each axis value on its own first (so that the error names that axis), then every point.
        for a in self.axes:
            for v in a.values:
                try:
                    self.params_of({a.name: v})
                except ValueError as e:
                    raise ValueError(f"grid {a.name} = {v}: {e}") from None
        for k in range(self.n_points):
            try:
                self.params_of(self.point(k))
            except ValueError as e:
                raise ValueError(f"grid point {self.point(k)}: {e}") from None

    def point(self, k: int) -> dict[str, float | bool]:
        """The axis values of point ``k`` (row-major: the last axis varies fastest)."""
        idx = np.unravel_index(k, self.shape)
        return {a.name: a.values[int(i)] for a, i in zip(self.axes, idx)}

    def params_of(self, point: Mapping[str, float | bool]) -> ModelParams:
        """``ModelParams.paper()`` with the fixed values and ``point`` applied (ValueError from
        ModelParams names the parameter and its allowed range)."""
        values = {**dict(self.fixed), **point}
        base = ModelParams.paper()
        d = base.to_dict()
        over: dict[str, Any] = {}
        for name, v in values.items():
            if name in START_FIELDS:
                continue
            field_name, _, pos = name.partition(".")
            if pos:
                cur = list(over.get(field_name, d[field_name]))
                cur[POSITIONS.index(pos)] = float(v)
                over[field_name] = tuple(cur)
            else:
                over[field_name] = v
        return base.replace(**over)

    def start_of(self, point: Mapping[str, float | bool]) -> dict[str, float] | None:
        values = {**dict(self.fixed), **point}
        s = {START_FIELDS[n]: float(v) for n, v in values.items() if n in START_FIELDS}
        return s or None

    def chunk_range(self, c: int) -> range:
        return range(c * self.chunk, min((c + 1) * self.chunk, self.n_points))


# ---- one chunk: what a Ray worker and this process both run --------------------------------------

Table = dict[str, list[Any]]


def compute_chunk(spec_json: Mapping[str, Any], c: int, threads: int | None = None) -> Table:
    """The rows of chunk ``c`` (``_hexrun.study_chunk`` on ``threads`` rayon threads; None: all
    cores). A module-level function of plain data, so that a Ray worker can run it."""
    spec = SweepSpec.from_json(spec_json)
    ks = list(spec.chunk_range(c))
    points = [spec.point(k) for k in ks]
    starts = [spec.start_of(p) for p in points]
    r = _hexrun.study_chunk(
        [spec.params_of(p) for p in points],
        starts if spec.has_start else None,
        h=spec.h,
        tol=spec.tol,
        max_strides=spec.max_strides,
        threads=threads,
    )
    t: Table = {"index": ks}
    for a in spec.axes:
        t[a.name] = [p[a.name] for p in points]
    apex = r["apex"]
    t["ok"] = [bool(v) for v in r["ok"]]
    for i, name in enumerate(("xd", "zd", "thd", "z", "th", "phase")):
        t[f"apex_{name}"] = [float(v) for v in apex[:, i]]
    for key in ORBIT_COLUMNS:
        if key in r and key not in ("ok", "floquet", "newton"):
            t[key] = [float(v) for v in r[key]]
    t["newton"] = [bool(v) for v in r["newton"]]
    t["floquet"] = [json.dumps([[float(re), float(im)] for re, im in f]) for f in r["floquet"]]
    if spec.has_start:
        codes = [int(v) for v in r["strides"]]
        t["strides_to_settle"] = [c if c >= 0 else None for c in codes]
        t["outcome"] = ["settled" if c >= 0 else OUTCOMES[c] for c in codes]
        t["in_region"] = [None if c == -3 else c >= 0 for c in codes]
    t["error"] = [e or "" for e in r["error"]]
    return t


def columns(spec: SweepSpec) -> list[str]:
    cols = ["index", *(a.name for a in spec.axes), *ORBIT_COLUMNS]
    if spec.has_start:
        cols += TRANSIENT_COLUMNS
    return [*cols, "error"]


# ---- files ------------------------------------------------------------------------------------------


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def write_csv(path: Path, table: Table, cols: Sequence[str]) -> None:
    """Atomically (a temporary file, then a rename): a killed sweep leaves whole files only.
    Floats are written with ``repr``, which reads back bit for bit."""
    tmp = path.with_name(path.name + ".tmp")
    n = len(table["index"])
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for i in range(n):
            w.writerow([_cell(table[c][i]) for c in cols])
    os.replace(tmp, path)


def read_csv(path: Path) -> Table:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {h: [r[j] for r in body] for j, h in enumerate(header)}


def chunk_path(out: Path, c: int) -> Path:
    return out / "chunks" / f"chunk-{c:05d}.csv"


def _chunk_is_whole(path: Path, spec: SweepSpec, c: int) -> bool:
    """A chunk file of this grid: its rows are the chunk's points in order."""
    try:
        t = read_csv(path)
    except (OSError, csv.Error, IndexError):
        return False
    return t.get("index") == [str(k) for k in spec.chunk_range(c)] and list(t) == columns(spec)


def prepare(out: Path, spec: SweepSpec, fresh: bool) -> list[int]:
    """Creates or checks ``out``'s manifest; returns the chunks still to compute. A manifest of
    another grid or other settings is refused (ValueError), unless ``fresh``: then its chunks and
    results are deleted and the sweep starts afresh."""
    manifest = out / "manifest.json"
    fp = spec.fingerprint()
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except json.JSONDecodeError:
            old = {}
        if old.get("fingerprint") != fp:
            done = len(list((out / "chunks").glob("chunk-*.csv"))) if (out / "chunks").is_dir() else 0
            if not fresh:
                diff = _differences(old.get("spec", {}), spec.to_json())
                raise ValueError(
                    f"{out} holds another sweep ({done} finished chunks; differs in {diff}): "
                    "pass --fresh to discard it and start afresh, or choose another --out"
                )
            shutil.rmtree(out / "chunks", ignore_errors=True)
            for name in ("results.csv", "results.parquet", "sweep.png"):
                (out / name).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "chunks").mkdir(exist_ok=True)
    if not manifest.exists() or json.loads(manifest.read_text()).get("fingerprint") != fp:
        m = {
            "format": FORMAT,
            "hexrun": _hexrun.__version__,
            "fingerprint": fp,
            "points": spec.n_points,
            "chunks": spec.n_chunks,
            "columns": columns(spec),
            "spec": spec.to_json(),
        }
        tmp = manifest.with_name("manifest.json.tmp")
        tmp.write_text(json.dumps(m, indent=1) + "\n")
        os.replace(tmp, manifest)
    return [c for c in range(spec.n_chunks) if not _chunk_is_whole(chunk_path(out, c), spec, c)]


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    return ", ".join(keys) or "the hexrun version or the layout"


# ---- backends ---------------------------------------------------------------------------------------

OnResult = Callable[[int, Table], None]


def _run_rayon(spec: SweepSpec, pending: Sequence[int], threads: int | None, on_result: OnResult) -> None:
    sj = spec.to_json()
    for c in pending:
        on_result(c, compute_chunk(sj, c, threads))


def _run_ray(
    spec: SweepSpec,
    pending: Sequence[int],
    address: str | None,
    cpus: int | None,
    threads: int,
    on_result: OnResult,
) -> None:
    ray = require("ray", "hexrun sweep's Ray backend")
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        else:
            # A new local Ray of our own: "local", since a bare ray.init() would join any Ray
            # already running on this machine (the last `ray start`, or another user's).
            ray.init(
                address="local",
                num_cpus=cpus or os.cpu_count() or 1,
                include_dashboard=False,
                logging_level=logging.WARNING,
            )
        started = True
    try:
        task: Any = ray.remote(num_cpus=threads)(compute_chunk)
        sj = spec.to_json()
        refs = {task.remote(sj, c, threads): c for c in pending}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                on_result(refs.pop(ref), ray.get(ref))
    finally:
        if started:
            ray.shutdown()


def choose_backend(backend: str, address: str | None) -> tuple[str, str | None]:
    """The backend and Ray address: ``auto`` is Ray when ``address`` is given or ``RAY_ADDRESS``
    is set, rayon otherwise; ``ray`` without an address starts a local embedded Ray (or joins
    ``RAY_ADDRESS``); ``rayon`` runs in this process (an explicit address is then an error)."""
    if backend not in ("auto", "rayon", "ray"):
        raise ValueError(f"backend = {backend!r}: allowed auto, rayon, ray")
    if backend == "rayon":
        if address:
            raise ValueError("--address is for the Ray backend (--backend ray or auto), not rayon")
        return "rayon", None
    address = address or os.environ.get("RAY_ADDRESS") or None
    if backend == "auto" and not address:
        return "rayon", None
    return "ray", address


# ---- the sweep --------------------------------------------------------------------------------------


@dataclass
class SweepResult:
    """A finished sweep: the table (columns in grid order, as read back from the CSV: strings),
    the files written, and how much was computed now."""

    out: Path
    table: Table
    files: list[Path]
    computed_chunks: int
    reused_chunks: int
    seconds: float
    summary: dict[str, Any] = field(default_factory=dict)


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    backend: str = "auto",
    address: str | None = None,
    cpus: int | None = None,
    threads: int | None = None,
    fresh: bool = False,
    progress: bool = False,
    plot: bool = True,
) -> SweepResult:
    """Runs (or resumes) the sweep into ``out``. ``threads``: rayon threads per chunk (rayon
    backend, None: all cores) or per Ray task (default 1); ``cpus``: CPUs of a local Ray."""
    t0 = time.perf_counter()
    spec.validate()
    out = Path(out)
    kind, addr = choose_backend(backend, address)
    if threads is not None and not 1 <= threads <= 1024:
        raise ValueError(f"threads = {threads}: allowed [1, 1024]")
    if cpus is not None and not 1 <= cpus <= 4096:
        raise ValueError(f"cpus = {cpus}: allowed [1, 4096]")
    pending = prepare(out, spec, fresh)
    cols = columns(spec)
    bar = _progress_bar(spec.n_points, sum(len(spec.chunk_range(c)) for c in pending), progress)

    def on_result(c: int, table: Table) -> None:
        write_csv(chunk_path(out, c), table, cols)
        bar(len(table["index"]))

    try:
        if kind == "ray":
            _run_ray(spec, pending, addr, cpus, threads or 1, on_result)
        else:
            _run_rayon(spec, pending, threads, on_result)
    finally:
        bar(None)
    table = assemble(out, spec)
    files = [out / "results.csv"]
    write_csv(out / "results.csv", table, cols)
    if _write_parquet(out / "results.parquet", table, spec):
        files.append(out / "results.parquet")
    summary = summarize(table, spec)
    summary["backend"] = kind
    if plot:
        png = plot_sweep(out / "sweep.png", table, spec)
        if png is not None:
            files.append(png)
    return SweepResult(
        out=out,
        table=table,
        files=files,
        computed_chunks=len(pending),
        reused_chunks=spec.n_chunks - len(pending),
        seconds=time.perf_counter() - t0,
        summary=summary,
    )


def _progress_bar(total: int, todo: int, enabled: bool) -> Callable[[int | None], None]:
    if not enabled:
        return lambda n: None
    from tqdm import tqdm  # here, not at the CLI's start-up (this module is a subcommand's)

    bar = tqdm(total=total, initial=total - todo, unit="pt", desc="sweep", file=sys.stderr)

    def update(n: int | None) -> None:
        if n is None:
            bar.close()
        else:
            bar.update(n)

    return update


def assemble(out: Path, spec: SweepSpec) -> Table:
    """The chunk files, concatenated in grid order."""
    parts = [read_csv(chunk_path(out, c)) for c in range(spec.n_chunks)]
    return {k: [v for p in parts for v in p[k]] for k in columns(spec)}


def numeric(table: Table, key: str) -> np.ndarray:
    """A column of the table as floats (empty cells: NaN)."""
    return np.array([float(v) if v != "" else math.nan for v in table[key]], dtype=float)


def _write_parquet(path: Path, table: Table, spec: SweepSpec) -> bool:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    text = {"floquet", "outcome", "error"}
    ints = {"index", "strides_to_settle"}
    bools = {"ok", "newton", "in_region"}
    cols: dict[str, Any] = {}
    for k, vals in table.items():
        if k in text:
            cols[k] = pa.array(vals, pa.string())
        elif k in ints:
            cols[k] = pa.array([int(v) if v != "" else None for v in vals], pa.int64())
        elif k in bools or (k in spec.names() and k in _param_names() and _is_bool_field(k)):
            cols[k] = pa.array([bool(int(v)) if v != "" else None for v in vals], pa.bool_())
        else:
            cols[k] = pa.array([float(v) if v != "" else None for v in vals], pa.float64())
    pq.write_table(pa.table(cols), path.with_name(path.name + ".tmp"))
    os.replace(path.with_name(path.name + ".tmp"), path)
    return True


def summarize(table: Table, spec: SweepSpec) -> dict[str, Any]:
    ok = numeric(table, "ok") == 1
    rho = numeric(table, "spectral_radius")
    s: dict[str, Any] = {
        "points": spec.n_points,
        "grid": {a.name: [a.values[0], a.values[-1], len(a.values)] for a in spec.axes},
        "with_orbit": int(ok.sum()),
        "stable": int((ok & (rho < 1)).sum()),
    }
    if ok.any():
        speed = numeric(table, "mean_speed")
        cot = numeric(table, "cost_of_transport")
        s["mean_speed_range"] = [float(np.nanmin(speed)), float(np.nanmax(speed))]
        s["cost_of_transport_range"] = [float(np.nanmin(cot)), float(np.nanmax(cot))]
        s["spectral_radius_range"] = [float(np.nanmin(rho)), float(np.nanmax(rho))]
    if spec.has_start:
        s["in_region"] = int(sum(v == "1" for v in table["in_region"]))
    return s


def plot_sweep(path: Path, table: Table, spec: SweepSpec) -> Path | None:
    """Heat maps for a 2-D grid, lines for a 1-D one, of the quantities of :data:`PLOTTED` that
    vary over the grid (None for more axes or without matplotlib)."""
    if len(spec.axes) > 2:
        return None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    # Only what varies over the grid (a grid of starts alone has one orbit: only its transients).
    varies = [k for k in PLOTTED if k in table and len({v for v in table[k] if v != ""}) > 1]
    keys = varies or [k for k in PLOTTED if k in table][:1]
    fig, axs = plt.subplots(1, len(keys), figsize=(3.6 * len(keys), 3.2), constrained_layout=True, squeeze=False)
    a0 = spec.axes[0]
    x0 = np.array([float(v) for v in a0.values])
    for ax, key in zip(axs[0], keys):
        z = numeric(table, key).reshape(spec.shape)
        if len(spec.axes) == 1:
            ax.plot(x0, z, "o-", ms=3)
            if key == "spectral_radius":
                ax.axhline(1.0, color="k", lw=0.6, ls="--")
            ax.set_xlabel(a0.name)
            ax.set_ylabel(PLOTTED[key])
        else:
            a1 = spec.axes[1]
            x1 = np.array([float(v) for v in a1.values])
            cmap = plt.get_cmap("viridis").with_extremes(bad="lightgrey")
            im = ax.pcolormesh(_edges(x1), _edges(x0), np.ma.masked_invalid(z), cmap=cmap, shading="flat")
            fig.colorbar(im, ax=ax)
            ax.set_xlabel(a1.name)
            ax.set_ylabel(a0.name)
        grey = "fell, not settled or no orbit" if key == "strides_to_settle" else "no orbit"
        ax.set_title(PLOTTED[key] + (f" (grey: {grey})" if len(spec.axes) == 2 else ""), fontsize=9)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _edges(v: np.ndarray) -> np.ndarray:
    """Cell edges around sorted or unsorted centres (midpoints; a half step beyond the ends)."""
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])
