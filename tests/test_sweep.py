"""`hexrun sweep`: parameter studies, in process (rayon) and on a real local Ray, resumable."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from hexrun_gym import ModelParams, _hexrun, find_fixed_point
from hexrun_gym.cli import main
from hexrun_gym.params import h_range
from hexrun_gym.research import sweep as S

PI = math.pi


def tiny(chunk: int = 2, max_strides: int = 40) -> S.SweepSpec:
    """3 frequencies x 2 initial speeds of the paper's gait: 6 points, 3 chunks, ~0.1 s."""
    return S.SweepSpec.from_args(["frequency=0.5:0.7:3", "start.xd=0.6,1.2"], chunk=chunk, max_strides=max_strides)


def test_a_tiny_sweep_in_process_gives_the_research_api_numbers(tmp_path: Path) -> None:
    spec = tiny()
    r = S.run_sweep(spec, tmp_path, backend="rayon")
    assert (r.computed_chunks, r.reused_chunks) == (3, 0)
    t = r.table
    assert t["frequency"] == [repr(f) for f in (0.5, 0.5, 0.6, 0.6, 0.7, 0.7)]
    assert t["start.xd"] == ["0.6", "1.2"] * 3
    assert all(v == "1" for v in t["ok"])
    assert (tmp_path / "results.csv").read_text().count("\n") == 7
    # Each point is the research API's orbit (bit for bit, through the CSV) ...
    for k, f in enumerate((0.5, 0.5, 0.6, 0.6, 0.7, 0.7)):
        fp = find_fixed_point(ModelParams.paper().replace(frequency=f))
        assert float(t["apex_xd"][k]) == fp.xd and float(t["apex_phase"][k]) == fp.phase
        # (The core's radius, max hypot(re, im); numpy's abs may differ in the last bit.)
        assert float(t["spectral_radius"][k]) == max(math.hypot(z.real, z.imag) for z in fp.floquet)
        assert float(t["mean_speed"][k]) == fp.mean_speed
        assert float(t["cost_of_transport"][k]) == fp.cost_of_transport
        assert [complex(*z) for z in json.loads(t["floquet"][k])] == list(fp.floquet)
    # ... and each start's strides to settle Fig. 8's region-of-attraction map (ż = 0 there).
    for k, (f, xd) in enumerate([(f, xd) for f in (0.5, 0.6, 0.7) for xd in (0.6, 1.2)]):
        orb = _hexrun.PaperOrbit(f, 0.175 * PI, 0.0)
        code = int(orb.region_of_attraction([xd], [0.0], tol=1e-3, max_strides=40)[0, 0])
        assert code >= 0, "the tiny grid's starts all settle"
        assert int(t["strides_to_settle"][k]) == code and t["in_region"][k] == "1"
    # With pyarrow, the same table as Parquet (typed columns).
    try:
        import pyarrow.parquet as pq
    except ImportError:
        pq = None
    if pq is not None:
        p = pq.read_table(tmp_path / "results.parquet").to_pydict()
        assert list(p) == list(t) and p["index"] == list(range(6)) and p["ok"] == [True] * 6
        assert p["spectral_radius"] == [float(v) for v in t["spectral_radius"]]
        assert p["strides_to_settle"] == [int(v) for v in t["strides_to_settle"]]
    else:
        assert not (tmp_path / "results.parquet").exists()
    # The faster gaits run faster.
    speeds = [float(v) for v in t["mean_speed"][::2]]
    assert speeds == sorted(speeds) and speeds[0] < speeds[-1]


def test_thread_count_and_chunking_do_not_change_the_numbers() -> None:
    a = S.compute_chunk(tiny(chunk=6).to_json(), 0, threads=1)
    b = S.compute_chunk(tiny(chunk=6).to_json(), 0, threads=2)
    c = {k: S.compute_chunk(tiny(chunk=2).to_json(), 1, threads=1)[k] for k in a}
    assert a == b
    assert {k: v[2:4] for k, v in a.items()} == c


def test_a_2d_grid_writes_a_heat_map_and_a_1d_grid_lines(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="the plot needs matplotlib (hexrun[render])")
    two = S.SweepSpec.from_args(["phi0=0:0.55:2", "start.zd=-0.3,0.3"], chunk=4, max_strides=20)
    r = S.run_sweep(two, tmp_path / "two")
    assert (tmp_path / "two" / "sweep.png").stat().st_size > 10_000
    assert r.summary["with_orbit"] == 4
    one = S.SweepSpec.from_args(["d_l=0:0.1:2"], chunk=4)
    r = S.run_sweep(one, tmp_path / "one")
    assert (tmp_path / "one" / "sweep.png").exists() and "strides_to_settle" not in r.table


def test_a_killed_sweep_resumes_without_redoing_finished_chunks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = tiny()
    S.run_sweep(spec, tmp_path / "whole")
    # A sweep killed while computing its third chunk: two chunk files on disk, no results.
    real = S.compute_chunk
    calls: list[int] = []

    def killed_at_chunk_2(sj: dict, c: int, threads: int | None = None) -> S.Table:
        calls.append(c)
        if c == 2:
            raise KeyboardInterrupt
        return real(sj, c, threads)

    monkeypatch.setattr(S, "compute_chunk", killed_at_chunk_2)
    with pytest.raises(KeyboardInterrupt):
        S.run_sweep(spec, tmp_path / "run")
    chunks = sorted(p.name for p in (tmp_path / "run" / "chunks").iterdir())
    assert chunks == ["chunk-00000.csv", "chunk-00001.csv"]
    assert not (tmp_path / "run" / "results.csv").exists()
    # A half-written file of the killed chunk (as a crash mid-write would leave) is not taken.
    (tmp_path / "run" / "chunks" / "chunk-00002.csv").write_text("index,frequency\n4,0.7\n")
    mtimes = {c: (tmp_path / "run" / "chunks" / c).stat().st_mtime_ns for c in chunks}
    monkeypatch.setattr(S, "compute_chunk", real)
    calls.clear()
    r = S.run_sweep(spec, tmp_path / "run")
    assert (r.computed_chunks, r.reused_chunks) == (1, 2)
    assert {c: (tmp_path / "run" / "chunks" / c).stat().st_mtime_ns for c in chunks} == mtimes
    assert (tmp_path / "run" / "results.csv").read_bytes() == (tmp_path / "whole" / "results.csv").read_bytes()
    # Once finished, a rerun computes nothing.
    assert S.run_sweep(spec, tmp_path / "run").computed_chunks == 0


def test_another_grid_in_the_same_directory_is_refused_or_started_fresh(tmp_path: Path) -> None:
    S.run_sweep(tiny(), tmp_path)
    other = S.SweepSpec.from_args(["frequency=0.5:0.7:2"], chunk=2, max_strides=40)
    with pytest.raises(ValueError, match=r"another sweep \(3 finished chunks; differs in axes\).*--fresh"):
        S.run_sweep(other, tmp_path)
    with pytest.raises(ValueError, match="differs in max_strides"):
        S.run_sweep(tiny(max_strides=41), tmp_path)
    r = S.run_sweep(other, tmp_path, fresh=True)
    assert (r.computed_chunks, r.reused_chunks) == (1, 0)
    assert sorted(p.name for p in (tmp_path / "chunks").iterdir()) == ["chunk-00000.csv"]
    assert "start.xd" not in (tmp_path / "results.csv").read_text()


@pytest.mark.parametrize(
    ("grid", "sets", "message"),
    [
        (["k_l=-1:1:3"], [], r"grid k_l = -1.0: parameter legs.front.k_l = -1 is out of range: allowed \(0, 1000\]"),
        (["frequency=0:1:3"], [], r"grid frequency = 0.0: parameter frequency = 0 is out of range: allowed"),
        (["d_l.hind=0,-0.5"], [], r"grid d_l.hind = -0.5: parameter legs.hind.d_l = -0.5 is out of range: allowed"),
        (["mu_kinetic=0.5,0.9"], ["slip=true"], r"mu_kinetic = 0.9: parameter .*mu_kinetic.* allowed"),
        (["bogus=1:2:2"], [], r"unknown sweep parameter 'bogus'.*frequency.*start\.xd"),
        (["frequency=0.5:0.6:0"], [], r"grid axis frequency: N = 0: allowed >= 2"),
        (["frequency=0.5:0.6"], [], r"grid axis frequency: '0.5:0.6' is not LO:HI:N"),
        (["start.xd=nan,1"], [], r"start.xd = nan: allowed a finite number"),
        (["frequency=0.5,0.5"], [], r"repeated values"),
        (["frequency=0.5,0.6"], ["frequency=0.7"], r"given twice.*frequency"),
        (["slip=true,maybe"], [], r"slip = 'maybe': allowed true or false"),
        (["slip=0:1:2"], [], r"grid axis slip: a bool, give its values \(true,false\)"),
        ([], [], r"at least one grid axis"),
    ],
)
def test_bad_grids_raise_value_error_naming_the_parameter_and_its_range(
    grid: list[str], sets: list[str], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        S.SweepSpec.from_args(grid, sets)


def test_the_rk4_step_is_checked_against_the_range_the_engine_takes() -> None:
    # The env setting h's range (one home): a step the binding would refuse is refused before
    # the sweep writes anything.
    lo, hi, allowed = h_range()
    for h in (0.5 * lo, 2 * hi, float("nan")):
        with pytest.raises(ValueError, match=re.escape(f"h = {h}: allowed {allowed}")):
            S.SweepSpec.from_args(["frequency=0.5,0.6"], [], h=h)
    assert S.SweepSpec.from_args(["frequency=0.5,0.6"], [], h=lo).h == lo


def test_the_command_runs_and_reports_bad_grids_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    argv = ["sweep", "--grid", "frequency=0.5,0.6", "--set", "start.dz=0.1", "--out", str(out), "--no-plot"]
    assert main([*argv, "--chunk", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert (
        json.loads(lines[0])["with_orbit"] == 2 and "2 points in 2 chunks (2 computed, 0 reused) on rayon" in lines[1]
    )
    assert main(["sweep", "--grid", "k_l=-1,1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "hexrun sweep: error: grid k_l = -1.0: parameter legs.front.k_l = -1 is out of range" in err
    assert main([*argv, "--chunk", "2"]) == 2
    assert "pass --fresh" in capsys.readouterr().err
    assert main(["sweep", "--grid", "frequency=0.5", "--backend", "rayon", "--address", "x:1", "--out", str(out)]) == 2


def test_the_backend_choice(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    assert S.choose_backend("auto", None) == ("rayon", None)
    assert S.choose_backend("auto", "10.0.0.1:6379") == ("ray", "10.0.0.1:6379")
    assert S.choose_backend("ray", None) == ("ray", None)
    monkeypatch.setenv("RAY_ADDRESS", "10.0.0.2:6379")
    assert S.choose_backend("auto", None) == ("ray", "10.0.0.2:6379")
    assert S.choose_backend("rayon", None) == ("rayon", None)
    with pytest.raises(ValueError, match="--address is for the Ray backend"):
        S.choose_backend("rayon", "10.0.0.1:6379")


def test_a_tiny_sweep_on_a_real_local_ray_equals_the_in_process_one(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray", reason="the Ray backend needs the [ray] extra (pip install 'hexrun[ray]')")
    spec = tiny()
    local = S.run_sweep(spec, tmp_path / "rayon", backend="rayon")
    # Resumption across backends too: one chunk from rayon, the other two as Ray tasks.
    S.prepare(tmp_path / "ray", spec, fresh=False)
    S.write_csv(S.chunk_path(tmp_path / "ray", 0), S.compute_chunk(spec.to_json(), 0), S.columns(spec))
    r = S.run_sweep(spec, tmp_path / "ray", backend="ray", cpus=2)
    assert not ray.is_initialized(), "the sweep shuts down the Ray it started"
    assert (r.computed_chunks, r.reused_chunks, r.summary["backend"]) == (2, 1, "ray")
    assert (tmp_path / "ray" / "results.csv").read_bytes() == (tmp_path / "rayon" / "results.csv").read_bytes()
    assert r.table == local.table
