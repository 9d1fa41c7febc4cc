"""The figure data of ``hexrun paper`` against SPEC §9 and the paper's text, on a reduced grid,
and the ``hexrun baseline`` scoring path."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from ids import FLAT, SPEED

from hexrun_gym import _hexrun
from hexrun_gym.cli import main
from hexrun_gym.eval.evaluate import METRICS, SCHEMA, evaluate
from hexrun_gym.eval.stats import mean_ci, t_quantile, wilson_ci
from hexrun_gym.research.paper import data as D

PI = math.pi

# SPEC §9, "this model, independently": (ẋ, ż, θ̇_b, z, θ_b, φ) at apex, ω/2π = 0.5, φ0 = 0.175π,
# printed to 7 decimals.
SPEC_FIXED_POINTS = {
    0.01: (0.9243050, 0.0, 0.0024345, 1.0514019, -0.1211371, 2.5137766),
    0.0: (0.9310538, 0.0, 0.0022223, 1.0510922, -0.1211162, 2.5237045),
    0.1: (0.8667198, 0.0, 0.0048550, 1.0550183, -0.1205686, 2.4297069),
}
# At the default step h = 0.025 hexrun lies within 2e-7 of the column (measured 1.3e-7); at
# h = 0.005 it is within 1e-9 of its h -> 0 limit, so within half a unit of the printed 7th decimal
# (5e-8) plus 1e-9 of the column: every printed digit.
SPEC_TOL = {0.025: 2e-7, 0.005: 5e-8 + 1e-9}


@pytest.fixture(scope="module")
def grid() -> D.Grid:
    return D.Grid.quick()


@pytest.mark.parametrize("h", sorted(SPEC_TOL))
@pytest.mark.parametrize("d_l", sorted(SPEC_FIXED_POINTS))
def test_fixed_points_of_fig8_caption_match_spec(d_l: float, h: float) -> None:
    r = _hexrun.orbit_sweep([0.5], [0.175 * PI], [d_l], h=h)
    assert r["ok"][0], r["error"][0]
    got = r["apex"][0]
    for k, want in enumerate(SPEC_FIXED_POINTS[d_l]):
        assert abs(got[k] - want) <= SPEC_TOL[h], (k, got[k], want)
    assert r["spectral_radius"][0] < 1


def test_fig8_orbits_with_slip_stay_within_1e4_of_the_slip_free_ones() -> None:
    for d_l in (0.01, 0.1):
        slip = np.array(_hexrun.PaperOrbit(0.5, 0.175 * PI, d_l, slip=True).apex)
        free = _hexrun.orbit_sweep([0.5], [0.175 * PI], [d_l])["apex"][0]
        assert np.max(np.abs(slip - free)) < 1e-4


def test_speeds_of_fig4_match_spec(grid: D.Grid) -> None:
    fd = D.fig4(grid)
    t = fd.tables["fig4_speed"]
    slip_like = fd.summary["curves"]["phi0=0.175pi,d_l=0"]["speed"]
    assert slip_like["0.5"] == pytest.approx(0.90, abs=0.005)
    assert slip_like["1"] == pytest.approx(1.67, abs=0.005)
    # Almost linear in frequency, and leg damping lowers the speed (φ0 = 0).
    assert fd.summary["curves"]["phi0=0pi,d_l=0"]["linear_fit"]["r2"] > 0.99
    for f in grid.fig4_frequency:
        v = {
            d: t["mean_speed"][(t["phi0"] == 0) & (t["d_l"] == d) & (t["frequency"] == f)][0] for d in grid.fig4_damping
        }
        assert v[0.1] < v[0.0]


def test_footfall_sequences_of_fig5(grid: D.Grid) -> None:
    cases = D.fig5_6(grid).summary["cases"]
    zero, slip, front = cases["0pi"], cases["0.175pi"], cases["0.35pi"]
    assert zero["footfall"] == "hind-middle-front"
    assert zero["touchdown_spread_of_half_stride"] > 0.2
    assert zero["flight_fraction"] == 0.0
    # SLIP-like: almost simultaneous touchdown, a flight phase, little pitching.
    assert slip["touchdown_spread_of_half_stride"] < 0.05
    assert slip["flight_fraction"] > 0.1
    assert slip["pitch_peak_to_peak"] < 0.2 * zero["pitch_peak_to_peak"]
    # Larger φ0: the front leg leads again and the flight phase is gone.
    assert front["footfall"] == "front-middle-hind"
    assert front["flight_fraction"] == 0.0


def test_leg_specialisation_and_energetics(grid: D.Grid) -> None:
    s = D.fig2(grid).summary
    imp = s["fx_impulse_per_half_stride"]
    assert -imp["LF"]["braking"] > 10 * imp["LF"]["propulsive"]  # the front leg brakes
    assert imp["LH"]["propulsive"] > 5 * -imp["LH"]["braking"]  # the hind leg propels
    e = D.fig10(grid).summary
    w = e["per_actuator"]
    assert w["front leg"]["net_work_per_stride"] < 0 < w["hind leg"]["net_work_per_stride"]
    assert w["front hip"]["net_work_per_stride"] > 0 > w["hind hip"]["net_work_per_stride"]
    # SPEC §9: 8.1646 % and 15.9256 %, to half a unit of the last printed digit.
    assert e["body_energy_fluctuation"] == pytest.approx(0.081646, abs=5e-7)
    assert e["positive_work_ratio"] == pytest.approx(0.159256, abs=5e-7)


def test_region_of_attraction_on_a_tiny_grid() -> None:
    orbits = {d: _hexrun.PaperOrbit(0.5, 0.175 * PI, d, slip=True) for d in (0.01, 0.1)}
    o = orbits[0.1]
    xd_star = o.apex[0]
    m = o.region_of_attraction([xd_star, 0.5], [0.0, -3.0], max_strides=40)
    assert m.shape == (2, 2) and m.dtype == np.int64
    assert m[0, 0] == 0  # on the orbit: settled at once
    assert 0 < m[0, 1] < 40  # off it: settles after some strides
    assert m[1, 0] == -1 and m[1, 1] == -1  # dropped hard: falls
    # Leg damping shortens the transient (Fig. 8, left against right column).
    slow = orbits[0.01].region_of_attraction([0.5], [0.0], max_strides=60)[0, 0]
    assert 0 < m[0, 1] < slow


def test_steps_of_fig9_are_rejected_with_leg_damping(grid: D.Grid) -> None:
    cases = D.fig9(grid).summary["cases"]
    for name in ("step down, d_l=0.1", "step up, d_l=0.1"):
        assert cases[name]["fell"] is None
        assert cases[name]["strides_to_1e-2"] is not None and cases[name]["strides_to_1e-2"] <= 15
        assert cases[name]["final_apex_deviation"] < 1e-4


def test_hexrun_paper_only_fig4_writes_png_and_csv(
    tmp_path: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "figs"
    assert main(["paper", "--only", "fig4", "--out", str(out), "--no-progress"]) == 0
    png = (out / "fig4.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    with open(out / "fig4_speed.csv") as f:
        rows = list(csv.DictReader(f))
    assert {"frequency", "phi0", "d_l", "ok", "mean_speed", "spectral_radius", "apex_xd"} <= set(rows[0])
    assert len(rows) == 19 * 5
    summary = json.loads((out / "summary.json").read_text())
    assert summary["_run"]["figures"] == ["fig4"]
    assert "fig4" in capsys.readouterr().out


def test_unknown_figure_is_an_error(tmp_path: pytest.TempPathFactory) -> None:
    assert main(["paper", "--only", "fig99", "--out", str(tmp_path), "--no-progress"]) == 2


def test_confidence_intervals() -> None:
    assert t_quantile(1) == pytest.approx(12.706)
    assert t_quantile(100) == pytest.approx(1.984, abs=1e-3)
    m = mean_ci([1.0, 2.0, 3.0])
    assert m["mean"] == 2.0 and m["ci95"][0] == pytest.approx(2 - 4.303 / math.sqrt(3), rel=1e-3)
    w = wilson_ci(10, 10)
    assert w["mean"] == 1.0 and w["ci95"][1] == 1.0 and 0.65 < w["ci95"][0] < 0.75


def test_baseline_evaluation_schema_and_determinism() -> None:
    a = evaluate(None, "HexRun-v2", episodes=3, seed=7, env_kwargs=FLAT)
    b = evaluate(None, "HexRun-v2", episodes=3, seed=7, env_kwargs=FLAT)
    assert a["schema"] == SCHEMA and a["episodes"] == 3 and a["seed"] == 7
    assert set(a["metrics"]) == set(METRICS)
    for key in METRICS:
        m = a["metrics"][key]
        assert m["n"] == 3
        lo, hi = m["ci95"]
        assert lo <= m["mean"] <= hi
    assert a["episodes_data"] == b["episodes_data"]
    assert a["metrics"]["survival"]["mean"] == 1.0
    assert a["metrics"]["mean_speed"]["mean"] == pytest.approx(0.90, abs=0.01)
    assert a["metrics"]["cost_of_transport"]["mean"] == pytest.approx(0.262, abs=0.01)
    json.dumps(a)  # JSON-ready


def test_trained_policies_are_scored_by_the_same_code() -> None:
    faster = evaluate(
        lambda obs: np.array([0.5, 0, 0, 0, 0, 0, 0, 0], dtype=np.float32),
        "HexRun-v2",
        episodes=2,
        seed=0,
        env_kwargs=FLAT,
    )
    base = evaluate(None, "HexRun-v2", episodes=2, seed=0, env_kwargs=FLAT)
    assert faster["metrics"]["mean_speed"]["mean"] > base["metrics"]["mean_speed"]["mean"] + 0.1


def test_hexrun_baseline_cli_writes_json(tmp_path: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["baseline", "--env", "flat", "--episodes", "2", "--out", str(tmp_path), "--no-plot"]) == 0
    doc = json.loads((tmp_path / "baseline.json").read_text())
    assert doc["schema"] == SCHEMA
    (r,) = doc["results"]
    assert r["name"] == "flat" and r["env_id"] == "HexRun-v2"
    assert "mean speed" in capsys.readouterr().out


def test_speed_task_reports_the_tracking_error() -> None:
    r = evaluate(None, "HexRunSpeed-v4", episodes=3, seed=0, env_kwargs=SPEED)
    assert r["metrics"]["speed_error"]["n"] == 3
    # The open-loop gait runs at 0.902 whatever the target, so its error is |0.902 − v*| for
    # targets drawn per episode: positive, different per seed, and below the range's width.
    errors = r["episodes_data"]["speed_error"]
    speeds = r["episodes_data"]["mean_speed"]
    assert all(s == pytest.approx(0.902, abs=0.005) for s in speeds)
    assert all(0.0 < e < 1.0 for e in errors) and len(set(errors)) == 3
    assert "speed_error" not in evaluate(None, "HexRun-v2", episodes=1, seed=0, env_kwargs=FLAT)["metrics"]


def test_every_subcommand_help_renders(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for sub in ("fixed-point", "simulate", "bench", "paper", "baseline"):
        assert sub in out
        with pytest.raises(SystemExit) as e:
            main([sub, "--help"])
        assert e.value.code == 0
