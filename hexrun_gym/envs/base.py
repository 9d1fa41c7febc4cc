"""The shared machinery of the hexrun environments: argument handling, spaces, reset/step.

Everything physical and everything about the task (action mapping, observation, reward,
termination, terrain and pushes) runs in Rust (``hexrun_gym._hexrun.Env``); this class only makes
it a Gymnasium ``Env``. One step is one call into Rust.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from hexrun_gym import _hexrun

if TYPE_CHECKING:
    from hexrun_gym.rendering import EnvRenderer

#: Keyword arguments that configure rendering rather than the simulation (``render_fps``: frames
#: per simulated time unit in rgb_array_list and human modes; None is
#: ``hexrun_gym.rendering.DEFAULT_RENDER_FPS``).
_RENDER_KWARGS = ("render_mode", "width", "height", "render_fps")
#: The render modes (``hexrun_gym.rendering``).
RENDER_MODES = ["human", "rgb_array", "rgb_array_list"]

#: Order of the exact initial state accepted by ``reset(options={"initial_state": ...})``.
INITIAL_STATE_KEYS = ("x", "z", "theta", "xd", "zd", "thd", "phase")


def as_params(params: _hexrun.ModelParams | Mapping[str, Any] | None) -> _hexrun.ModelParams:
    """The model parameters: None is the paper's gait (Table II, f = 0.5, φ0 = 0.175π, d_l = 0);
    a mapping overrides some of the paper gait's parameters."""
    if params is None:
        return _hexrun.ModelParams.paper()
    if isinstance(params, _hexrun.ModelParams):
        return params
    if isinstance(params, Mapping):
        return _hexrun.ModelParams.paper().replace(**dict(params))
    raise TypeError(f"params must be a hexrun_gym.ModelParams, a dict of overrides or None, not {type(params)}")


def initial_state_tuple(state: Any) -> tuple[float, float, float, float, float, float, float]:
    """Reads an exact initial state: a mapping with keys z, theta, xd, zd, thd, phase (and
    optionally x, default 0)."""
    if not isinstance(state, Mapping):
        raise ValueError(f"initial_state must be a dict with keys {INITIAL_STATE_KEYS}, got {type(state)}")
    unknown = set(state) - set(INITIAL_STATE_KEYS)
    missing = set(INITIAL_STATE_KEYS[1:]) - set(state)
    if unknown or missing:
        raise ValueError(f"initial_state keys: unknown {sorted(unknown)}, missing {sorted(missing)}")
    x, z, th, xd, zd, thd, phase = (float(state.get(k, 0.0)) for k in INITIAL_STATE_KEYS)
    return (x, z, th, xd, zd, thd, phase)


class HexRunBaseEnv(gym.Env[NDArray[np.float64], NDArray[np.float32]]):
    """Base class; see :class:`hexrun_gym.envs.HexRunEnv` for the documentation."""

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 20}  # noqa: RUF012
    #: The Rust task: "flat", "terrain" or "speed".
    task: ClassVar[str] = "flat"

    @classmethod
    def split_kwargs(cls, **kwargs: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        """Binds keyword arguments to this class's signature (its defaults filled in) and splits
        them into the Rust env configuration and the rendering arguments. Unknown names raise
        TypeError, as a call of the constructor would."""
        sig = inspect.signature(cls.__init__)
        bound = sig.bind(None, **kwargs)
        bound.apply_defaults()
        args = dict(bound.arguments)
        args.pop("self")
        render = {k: args.pop(k) for k in _RENDER_KWARGS if k in args}
        args["params"] = as_params(args.get("params"))
        if args.get("actions") is not None:
            args["actions"] = list(args["actions"])
        if args.get("action_half_ranges") is not None:
            args["action_half_ranges"] = dict(args["action_half_ranges"])
        for key in ("healthy_z_range", "step_gap", "impulse_interval", "target_speed_range"):
            if args.get(key) is not None:
                args[key] = tuple(float(v) for v in args[key])
        if args.get("terrain_scan") is not None:
            args["terrain_scan"] = [float(v) for v in args["terrain_scan"]]
        args["task"] = cls.task
        return args, render

    def _setup(self, kwargs: dict[str, Any]) -> None:
        self._kwargs = kwargs
        config, render = self.split_kwargs(**kwargs)
        self._core = _hexrun.Env(config)
        core = self._core
        self.action_space = spaces.Box(-1.0, 1.0, (core.act_dim,), np.float32)
        self.observation_space = spaces.Box(core.obs_low, core.obs_high, dtype=np.float64)
        render_mode = render.get("render_mode")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode {render_mode!r}: allowed {RENDER_MODES}")
        self.render_mode = render_mode
        self._renderer: EnvRenderer | None = None
        # rgb_array gives one frame per decision; the other modes frames at render_fps.
        fps: float = max(1, int(round(1.0 / core.dt)))
        if render_mode is not None:
            from hexrun_gym.rendering import DEFAULT_RENDER_FPS, EnvRenderer

            fps_arg = render.get("render_fps")
            render_fps = DEFAULT_RENDER_FPS if fps_arg is None else float(fps_arg)
            self._renderer = EnvRenderer(core, render_mode, int(render.get("width", 480)),
                                         int(render.get("height", 480)), render_fps)
            if render_mode != "rgb_array":
                fps = render_fps
        self.metadata = {**type(self).metadata, "render_fps": fps}
        self._seeded = False

    # ---- Gymnasium API --------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Starts an episode. ``options={"initial_state": {"z": …, "theta": …, "xd": …, "zd": …,
        "thd": …, "phase": …}}`` starts from that exact state (no noise)."""
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            # No seed ever given: take one from Gymnasium's entropy-seeded generator.
            seed = int(self.np_random.integers(2**63))
        self._seeded = True
        init = None
        if options and options.get("initial_state") is not None:
            init = initial_state_tuple(options["initial_state"])
        obs, info = self._core.reset(seed, init)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], SupportsFloat, bool, bool, dict[str, Any]]:
        """Applies ``action`` for one decision interval. Raises ValueError for a wrong shape or
        non-finite values."""
        result = self._core.step(action)
        if self.render_mode == "human":
            self.render()
        return result

    def render(self) -> NDArray[np.uint8] | list[NDArray[np.uint8]] | None:  # type: ignore[override]
        """``rgb_array``: the state now as an H×W×3 uint8 side view; ``rgb_array_list``: the frames
        since the last call or reset, at ``render_fps`` per simulated time unit; ``human``: plays
        them in a window and returns None (see :mod:`hexrun_gym.rendering`)."""
        if self._renderer is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'.")
            return None
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()

    # ---- Extras --------------------------------------------------------------------------------

    @property
    def dt(self) -> float:
        """Simulated time per step (``control_dt``, or the nominal half stride 1/(2f))."""
        return float(self._core.dt)

    @property
    def action_names(self) -> list[str]:
        """Names of the action components."""
        return list(self._core.action_names)

    @property
    def observation_names(self) -> list[str]:
        """Names of the observation components."""
        return list(self._core.observation_names)

    @property
    def feedforward(self) -> NDArray[np.float64]:
        """The feedforward parameters in force: frequency, φ0, Δl0 ×3, Δθ0 ×3 (front, middle, hind)."""
        return self._core.feedforward()

    @property
    def sim_state(self) -> _hexrun.SimState:
        """The engine's full state now (for :class:`hexrun_gym.Simulator`)."""
        return self._core.sim_state()

    @property
    def start_state(self) -> _hexrun.SimState:
        """The start state before noise: the periodic orbit's apex."""
        return self._core.start_state()

    def get_state(self) -> bytes:
        """Everything that evolves (engine, random stream, episode totals, ground, pushes) as
        bytes; :meth:`set_state` on an env with the same arguments continues bit for bit."""
        return bytes(self._core.get_state())

    def set_state(self, state: bytes) -> None:
        """Restores a state from :meth:`get_state`."""
        self._core.set_state(state)

    def __getstate__(self) -> dict[str, Any]:
        return {
            "kwargs": self._kwargs,
            "core": self.get_state(),
            "np_random": self._np_random,
            "seeded": self._seeded,
            "spec": self.spec,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._setup(state["kwargs"])
        self._core.set_state(state["core"])
        self._np_random = state["np_random"]
        self._seeded = state["seeded"]
        self.spec = state["spec"]
