"""The research API and the CLI."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from hexrun_gym import ModelParams, Simulator, find_fixed_point
from hexrun_gym.cli import COMMANDS, command, main


def test_fixed_point_matches_the_spec() -> None:
    fp = find_fixed_point(ModelParams.paper())
    got = (fp.xd, fp.zd, fp.thd, fp.z, fp.th, fp.phase)
    assert np.allclose(got, (0.93108, 0, 0.00223, 1.05108, -0.12112, 2.5237), atol=1e-4)
    assert fp.spectral_radius < 1 and fp.newton
    assert abs(fp.mean_speed - 0.90) < 0.01
    assert abs(fp.positive_work_ratio - 0.1592) < 2e-3
    damped = find_fixed_point({"d_l": 0.1})
    assert abs(damped.xd - 0.86674) < 1e-3


def test_record_arrays() -> None:
    fp = find_fixed_point()
    sim = Simulator()
    sim.set_state(fp)
    rec = sim.run(half_strides=4, dt=0.01)
    n = len(rec.time)
    assert rec.body.shape == (n, 6) and rec.force.shape == (n, 6, 2) and rec.contacts.shape == (n, 6)
    assert rec.is_apex.sum() == 4 and rec.failure is None
    # Four half strides of the orbit: back at the apex, half period apart.
    apex_t = rec.time[rec.is_apex]
    assert np.allclose(np.diff(apex_t), fp.half_period, atol=1e-6)
    assert abs(rec.xd[-1] - fp.xd) < 1e-6
    assert abs(rec.cost_of_transport() - fp.cost_of_transport) < 1e-3
    kinds = {k for _, k, _ in rec.events}
    assert {"touchdown", "liftoff", "apex"} <= kinds
    # Force balance on average: the legs carry the weight over a stride.
    fz = rec.force[:, :, 1].sum(axis=1)
    assert abs(np.mean(fz[:-1]) - 1.0) < 0.05
    rec2 = sim.run(2.0, dt=0.1)
    assert len(rec2.time) == 21 and math.isclose(rec2.time[-1] - rec2.time[0], 2.0)


def test_simulator_errors() -> None:
    with pytest.raises(ValueError, match="h"):
        Simulator(h=-1.0)
    sim = Simulator()
    with pytest.raises(ValueError):
        sim.run()
    with pytest.raises(ValueError, match="frequency"):
        sim.set_feedforward(-1.0, 0.0, (0.25,) * 3, (0.5,) * 3)


def test_cli_fixed_point_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["fixed-point", "--frequency", "0.5", "--phi0", str(0.175 * math.pi), "--leg-damping", "0", "--json"]) == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert set(d) == {"xd", "zd", "thd", "z", "th", "phase", "floquet", "mean_speed"}
    assert abs(d["xd"] - 0.931054) < 1e-5 and len(d["floquet"]) >= 5
    assert main(["fixed-point", "--leg-damping", "-1", "--json"]) == 2


def test_cli_simulate_csv(tmp_path) -> None:
    out = tmp_path / "run.csv"
    assert main(["simulate", "--t-end", "2", "--dt", "0.05", "--out", str(out)]) == 0
    with open(out) as f:
        rows = list(csv.reader(f))
    assert rows[0][:8] == ["time", "x", "z", "theta", "xd", "zd", "thd", "phase"]
    assert len(rows) == 42


def test_cli_registry_takes_plugins(capsys: pytest.CaptureFixture[str]) -> None:
    @command("hello-test", help="a plug-in")
    def _hello(p):  # type: ignore[no-untyped-def]
        p.add_argument("--name", default="x")
        return lambda args: print("hello", args.name) or 0

    try:
        assert main(["hello-test", "--name", "hexapod"]) == 0
        assert "hello hexapod" in capsys.readouterr().out
    finally:
        COMMANDS.pop("hello-test")


def test_console_script_runs() -> None:
    r = subprocess.run([sys.executable, "-m", "hexrun_gym.cli", "--help"], capture_output=True, text=True, check=True)
    assert "fixed-point" in r.stdout and "simulate" in r.stdout and "bench" in r.stdout
