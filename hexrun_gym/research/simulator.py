"""The research API: the engine without the RL task, with results as numpy arrays.

>>> from hexrun_gym import ModelParams, Simulator, find_fixed_point
>>> fp = find_fixed_point(ModelParams.paper())
>>> sim = Simulator(ModelParams.paper())
>>> sim.set_state(fp.state)
>>> rec = sim.run(half_strides=2, dt=0.01)
>>> rec.body.shape[1]
6

Everything is dimensionless (m = g = h0 = 1). Legs are ordered LF, RM, LH, RF, LM, RH.
"""

from __future__ import annotations

import csv
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hexrun_gym import _hexrun
from hexrun_gym._hexrun import ModelParams, SimState

#: Leg order of every per-leg array.
LEGS: tuple[str, ...] = tuple(_hexrun.LEG_NAMES)

Event = tuple[float, str, "str | None"]


@dataclass(frozen=True)
class Record:
    """A recorded run. Arrays have one row per sample (every ``dt``, plus apex states when
    running for half strides; ``is_apex`` marks those)."""

    #: Time (n,).
    time: NDArray[np.float64]
    #: Body state (n, 6): x, z, θ_b, ẋ, ż, θ̇_b.
    body: NDArray[np.float64]
    #: Actuation phase φ in [0, 2π) (n,).
    phase: NDArray[np.float64]
    #: Ground reaction force of each leg on the body (n, 6, 2): (f_x, f_z); zero in swing.
    force: NDArray[np.float64]
    #: Radial leg force f_r (n, 6).
    f_r: NDArray[np.float64]
    #: Hip torque τ_h (n, 6).
    tau: NDArray[np.float64]
    #: Leg actuator power f_r·l̇0 (n, 6).
    power_leg: NDArray[np.float64]
    #: Hip actuator power τ_h·θ̇0 (n, 6).
    power_hip: NDArray[np.float64]
    #: Contact per leg (n, 6), codes of ``_hexrun.CONTACT_CODES``: 0 swing, 1 stick, 2 slipping
    #: forward, 3 slipping backward (stance: > 0).
    contacts: NDArray[np.int8]
    #: Positive actuator work since the simulator's last reset (n,).
    positive_work: NDArray[np.float64]
    #: Body mechanical energy (n,).
    body_energy: NDArray[np.float64]
    #: Whether the sample is an apex (n,).
    is_apex: NDArray[np.bool_]
    #: Engine events in time order: (t, kind, leg).
    events: tuple[Event, ...]
    #: The failure reason if the body fell, else None.
    failure: str | None
    #: Why the run stopped: "t_end", "half_strides", "fell" or "no_apex" (no apex within 2.5
    #: periods per asked half stride).
    stop: str | None = None

    @property
    def x(self) -> NDArray[np.float64]:
        return self.body[:, 0]

    @property
    def z(self) -> NDArray[np.float64]:
        return self.body[:, 1]

    @property
    def theta(self) -> NDArray[np.float64]:
        return self.body[:, 2]

    @property
    def xd(self) -> NDArray[np.float64]:
        return self.body[:, 3]

    @property
    def actuator_power(self) -> NDArray[np.float64]:
        """Total actuator power per leg, leg + hip (n, 6)."""
        return self.power_leg + self.power_hip

    def cost_of_transport(self) -> float:
        """Positive actuator work over the run / distance (eq. 9, m = g = 1)."""
        dx = float(self.body[-1, 0] - self.body[0, 0])
        work = float(self.positive_work[-1] - self.positive_work[0])
        return work / dx if dx > 0 else float("inf")

    def to_csv(self, path: str | Path) -> None:
        """Writes the samples as CSV: time, body state, phase, and per leg contact, f_x, f_z, f_r,
        τ_h, leg and hip power."""
        header = ["time", "x", "z", "theta", "xd", "zd", "thd", "phase"]
        for leg in LEGS:
            header += [f"{q}_{leg}" for q in ("contact", "fx", "fz", "f_r", "tau", "power_leg", "power_hip")]
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            for k in range(len(self.time)):
                row: list[float | int] = [float(self.time[k]), *map(float, self.body[k]), float(self.phase[k])]
                for i in range(len(LEGS)):
                    row += [
                        int(self.contacts[k, i]),
                        float(self.force[k, i, 0]),
                        float(self.force[k, i, 1]),
                        float(self.f_r[k, i]),
                        float(self.tau[k, i]),
                        float(self.power_leg[k, i]),
                        float(self.power_hip[k, i]),
                    ]
                w.writerow(row)


def _real(name: str, v: Any) -> float:
    """A real-number argument as a float: bools, numpy bools, strings and complex numbers raise
    TypeError (``float()`` would take ``True`` as 1.0 and ``"2"`` as 2.0)."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name} must be a real number, not {type(v).__name__}")
    return float(v)


def _reals(name: str, vs: Any) -> list[float]:
    if isinstance(vs, (str, bytes)) or not isinstance(vs, (Sequence, np.ndarray)):
        raise TypeError(f"{name} must be a sequence of real numbers, not {type(vs).__name__}")
    return [_real(f"{name}[{k}]", v) for k, v in enumerate(vs)]


class Simulator:
    """One hexapod in the engine. ``terrain`` is None (flat), ``("steps", edges, heights)`` or
    ``("profile", xs, zs)``; ``h`` is the RK4 step; the bounds say when the body has fallen;
    ``event_location`` is ``"rk4_map"`` (events refined on the RK4 map) or ``"dense_output"``
    (on the step's dense output, as the RL envs do)."""

    def __init__(
        self,
        params: ModelParams | Mapping[str, Any] | None = None,
        *,
        h: float = 0.025,
        terrain: tuple[str, Sequence[float], Sequence[float]] | None = None,
        min_height: float = 0.2,
        max_height: float = 10.0,
        max_pitch: float = 1.2,
        event_location: str = "rk4_map",
    ) -> None:
        from hexrun_gym.params import as_params

        self.params = as_params(params)
        if terrain is not None and not (isinstance(terrain, (tuple, list)) and len(terrain) == 3):
            raise TypeError(f"terrain must be None or a tuple (kind, xs, zs), not {type(terrain).__name__}")
        kind, xs, zs = ("flat", None, None) if terrain is None else terrain
        self._sim = _hexrun.Simulator(
            self.params,
            h=_real("h", h),
            min_height=_real("min_height", min_height),
            max_height=_real("max_height", max_height),
            max_pitch=_real("max_pitch", max_pitch),
            terrain=kind,
            terrain_x=None if xs is None else _reals("terrain xs", xs),
            terrain_z=None if zs is None else _reals("terrain zs", zs),
            event_location=event_location,
        )

    def reset(
        self,
        *,
        z: float = 1.05,
        theta: float = 0.0,
        xd: float = 0.9,
        zd: float = 0.0,
        thd: float = 0.0,
        phase: float = 0.0,
        x: float = 0.0,
    ) -> None:
        """Sets the body state and phase at t = 0 (legs whose rest foot is below ground start in
        stance) and clears the work integrals."""
        r = _real
        body = (r("x", x), r("z", z), r("theta", theta), r("xd", xd), r("zd", zd), r("thd", thd))
        self._sim.reset(body, r("phase", phase))

    def set_state(self, state: SimState | FixedPoint) -> None:
        """Restores a full state (e.g. ``find_fixed_point(...).state``)."""
        self._sim.set_state(state.state if isinstance(state, FixedPoint) else state)

    def get_state(self) -> SimState:
        """The engine's evolving state now (body, phase, contacts, feet, work integrals, the
        feedforward pattern). The terrain and the scheduled impulses are settings of the
        simulator, not part of it: see :attr:`terrain` and :attr:`impulses`."""
        return self._sim.get_state()

    @property
    def terrain(self) -> tuple[str, list[float], list[float]]:
        """The terrain as ``(kind, xs, zs)`` (as the constructor's ``terrain`` takes it)."""
        return self._sim.terrain()

    @property
    def impulses(self) -> list[tuple[float, float, float, float]]:
        """The scheduled impulses: (magnitude, direction, start, duration)."""
        return self._sim.impulses()

    def step(self, dt: float) -> str | None:
        """Advances by dt >= 0; returns the failure reason if the body fell. One call takes at
        most 1e7 RK4 steps (ValueError beyond; use :meth:`run` for long runs)."""
        return self._sim.step(_real("dt", dt))

    def run(self, t: float | None = None, *, half_strides: int | None = None, dt: float = 0.01) -> Record:
        """Runs for time ``t`` or ``half_strides`` apex-to-apex half strides (whichever ends first
        if both are given), sampling every ``dt``; stops early on a fall.

        ``dt`` is the sampling interval only: the run integrates in RK4 steps of ``h`` as one
        :meth:`step` call to the end would (with half strides, as from apex to apex), and the
        samples between steps come from the steps' dense output (as the renderer's frames do); the
        last sample and the apexes are the engine's own states. Successive :meth:`step` calls
        differ: each call starts the step grid anew (the envs' control intervals)."""
        if t is None and half_strides is None:
            raise ValueError("give a duration t or a number of half_strides")
        dt = _real("dt", dt)
        if t is not None:
            t = _real("t", t)
        if half_strides is not None:
            if isinstance(half_strides, bool) or not isinstance(half_strides, (int, np.integer)):
                raise TypeError(f"half_strides must be an int, not {type(half_strides).__name__}")
            if half_strides < 1:
                raise ValueError(f"half_strides = {half_strides}: allowed >= 1")
        if t is not None and not (math.isfinite(float(t)) and float(t) >= 0):
            raise ValueError(f"t = {t}: allowed [0, inf)")
        t_end = None if t is None else self._sim.time + float(t)
        d = self._sim.record(float(dt), t_end, half_strides)
        return Record(**d)

    def set_feedforward(
        self,
        frequency: float,
        phi0: float,
        delta_l0: Sequence[float],
        delta_theta0: Sequence[float],
    ) -> None:
        """Changes the feedforward pattern; the phase stays continuous."""
        dl = tuple(_reals("delta_l0", delta_l0))
        dt = tuple(_reals("delta_theta0", delta_theta0))
        if len(dl) != 3 or len(dt) != 3:
            raise ValueError("delta_l0 and delta_theta0 take three values (front, middle, hind)")
        self._sim.set_feedforward(_real("frequency", frequency), _real("phi0", phi0), dl, dt)  # type: ignore[arg-type]

    def add_impulse(self, magnitude: float, direction: float, start: float, duration: float) -> None:
        """Schedules a force impulse on the COM (magnitude in m g, direction in rad from +x
        towards +z, absolute start time)."""
        self._sim.add_impulse(
            _real("magnitude", magnitude),
            _real("direction", direction),
            _real("start", start),
            _real("duration", duration),
        )

    def clear_impulses(self) -> None:
        self._sim.clear_impulses()

    @property
    def time(self) -> float:
        return float(self._sim.time)

    @property
    def body(self) -> tuple[float, float, float, float, float, float]:
        """(x, z, θ_b, ẋ, ż, θ̇_b)."""
        return self._sim.body

    @property
    def phase(self) -> float:
        return float(self._sim.phase)

    @property
    def failure(self) -> str | None:
        return self._sim.failure

    def energy(self) -> dict[str, float]:
        """The energy account (SPEC §7): body, spring, work terms, losses and their conserved total."""
        return dict(self._sim.energy())


@dataclass(frozen=True)
class FixedPoint:
    """A periodic orbit: its apex state (SPEC §9: ẋ, ż = 0, θ̇_b, z, θ_b, φ), Floquet multipliers of
    the half-stride return map, speed and energetics."""

    xd: float
    zd: float
    thd: float
    z: float
    th: float
    phase: float
    #: Floquet multipliers, largest modulus first.
    floquet: NDArray[np.complex128]
    mean_speed: float
    half_period: float
    half_stride_length: float
    #: Cost of transport over a half stride (eq. 9).
    cost_of_transport: float
    body_energy_fluctuation: float
    positive_work_ratio: float
    residual: float
    newton: bool
    state: SimState = field(repr=False)

    @property
    def theta(self) -> float:
        """θ_b at the apex (the name of ``reset`` and ``initial_state``; ``th`` is SPEC §9's)."""
        return self.th

    def initial_state(self) -> dict[str, float]:
        """The apex as ``reset(options={"initial_state": ...})`` and :meth:`Simulator.reset` take it."""
        return {"z": self.z, "theta": self.th, "xd": self.xd, "zd": self.zd, "thd": self.thd, "phase": self.phase}

    @property
    def spectral_radius(self) -> float:
        """Largest |multiplier| (< 1: stable)."""
        return float(np.max(np.abs(self.floquet))) if len(self.floquet) else float("nan")

    def to_json_dict(self) -> dict[str, Any]:
        """The apex, the multipliers as [re, im] pairs and the mean speed."""
        return {
            "xd": self.xd,
            "zd": self.zd,
            "thd": self.thd,
            "z": self.z,
            "th": self.th,
            "phase": self.phase,
            "floquet": [[float(c.real), float(c.imag)] for c in self.floquet],
            "mean_speed": self.mean_speed,
        }


def find_fixed_point(
    params: ModelParams | Mapping[str, Any] | None = None,
    *,
    h: float = 0.025,
    guess: tuple[float, float, float, float, float] | None = None,
    event_location: str = "rk4_map",
) -> FixedPoint:
    """The periodic orbit of ``params`` (None: the paper's gait) as the fixed point of the apex
    return map, with its Floquet multipliers. ``guess`` = (ẋ, θ̇_b, z, θ_b, φ) of a start apex;
    ``h`` and ``event_location`` as for :class:`Simulator`. Raises ValueError if the gait falls or
    does not settle."""
    from hexrun_gym.params import as_params

    h = _real("h", h)
    if guess is not None:
        guess = tuple(_reals("guess", guess))  # type: ignore[assignment]
    d = _hexrun.find_fixed_point(as_params(params), h=h, guess=guess, event_location=event_location)
    floquet = np.array([complex(re, im) for re, im in d["floquet"]], dtype=np.complex128)
    return FixedPoint(
        xd=d["xd"],
        zd=d["zd"],
        thd=d["thd"],
        z=d["z"],
        th=d["th"],
        phase=d["phase"],
        floquet=floquet,
        mean_speed=d["mean_speed"],
        half_period=d["half_period"],
        half_stride_length=d["half_stride_length"],
        cost_of_transport=d["cost_of_transport"],
        body_energy_fluctuation=d["body_energy_fluctuation"],
        positive_work_ratio=d["positive_work_ratio"],
        residual=d["residual"],
        newton=d["newton"],
        state=d["state"],
    )


def floquet_multipliers(
    params: ModelParams | Mapping[str, Any] | None = None, *, h: float = 0.025
) -> NDArray[np.complex128]:
    """The Floquet multipliers of the gait's half-stride return map, largest modulus first."""
    return find_fixed_point(params, h=h).floquet


def cost_of_transport(params: ModelParams | Mapping[str, Any] | None = None, *, h: float = 0.025) -> float:
    """The cost of transport of the gait's periodic orbit (eq. 9)."""
    return find_fixed_point(params, h=h).cost_of_transport
