"""``hexrun fixed-point`` and ``hexrun simulate``: the research API (:mod:`hexrun_gym.research`)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from hexrun_gym.cli import Runner, command, finite_float, output_file, positive_float, rk4_step


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frequency", type=finite_float, default=0.5, help="actuation frequency ω/2π (default 0.5)")
    p.add_argument(
        "--phi0", type=finite_float, default=0.175 * math.pi, help="interleg phase φ0 in rad (default 0.175π)"
    )
    p.add_argument("--leg-damping", type=finite_float, default=0.0, help="leg damping d_l, all legs (default 0)")
    p.add_argument("--hip-damping", type=finite_float, default=0.0, help="hip damping d_h, all legs (default 0)")
    p.add_argument("--h", type=rk4_step, default=0.025, help="RK4 step (default 0.025)")


def _params(args: argparse.Namespace) -> Any:
    from hexrun_gym import ModelParams

    return ModelParams(frequency=args.frequency, phi0=args.phi0, d_l=args.leg_damping, d_h=args.hip_damping)


@command("fixed-point", help="the apex fixed point of the gait, its Floquet multipliers and speed")
def _fixed_point(p: argparse.ArgumentParser) -> Runner:
    _model_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym import find_fixed_point

        fp = find_fixed_point(_params(args), h=args.h)
        d = fp.to_json_dict()
        if args.json:
            print(json.dumps(d))
        else:
            print(
                "apex (xd, zd, thd, z, th, phase):",
                ", ".join(f"{d[k]:.6f}" for k in ("xd", "zd", "thd", "z", "th", "phase")),
            )
            print(f"mean speed {fp.mean_speed:.6f}, half period {fp.half_period:.6f}, COT {fp.cost_of_transport:.6f}")
            print("Floquet multipliers:", ", ".join(f"{c.real:+.4f}{c.imag:+.4f}j" for c in fp.floquet))
            print(f"spectral radius {fp.spectral_radius:.4f} ({'stable' if fp.spectral_radius < 1 else 'unstable'})")
        return 0

    return run


@command("simulate", help="simulate the open-loop gait and write a CSV of the samples")
def _simulate(p: argparse.ArgumentParser) -> Runner:
    _model_args(p)
    p.add_argument("--t-end", type=positive_float, required=True, help="simulated time")
    p.add_argument("--dt", type=positive_float, default=0.01, help="sampling interval (default 0.01)")
    p.add_argument(
        "--start",
        default="fixed-point",
        help="'fixed-point' (the orbit's apex) or 'z,theta,xd,zd,thd,phase' (default fixed-point)",
    )
    p.add_argument("--out", type=output_file(".csv"), required=True, help="CSV file to write")

    def run(args: argparse.Namespace) -> int:
        from hexrun_gym import Simulator, _hexrun, find_fixed_point

        samples = args.t_end / args.dt + 1
        if samples > _hexrun.MAX_RECORD_SAMPLES:
            raise ValueError(
                f"--t-end {args.t_end} / --dt {args.dt} is {samples:.3g} samples; at most "
                f"{_hexrun.MAX_RECORD_SAMPLES:.0e}: raise --dt"
            )
        params = _params(args)
        sim = Simulator(params, h=args.h)
        if args.start == "fixed-point":
            sim.set_state(find_fixed_point(params, h=args.h))
        else:
            vals = [float(v) for v in args.start.split(",")]
            if len(vals) != 6:
                raise ValueError("--start takes six numbers: z,theta,xd,zd,thd,phase")
            z, th, xd, zd, thd, phase = vals
            sim.reset(z=z, theta=th, xd=xd, zd=zd, thd=thd, phase=phase)
        rec = sim.run(args.t_end, dt=args.dt)
        rec.to_csv(args.out)
        status = f"fell ({rec.failure})" if rec.failure else "ran"
        print(f"{status}: {len(rec.time)} samples to t = {rec.time[-1]:.3f}, x = {rec.x[-1]:.3f}; wrote {args.out}")
        return 0

    return run
