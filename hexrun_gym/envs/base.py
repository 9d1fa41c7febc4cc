"""The shared machinery of the hexrun environments: argument handling, spaces, reset/step.

Everything physical and everything about the task (action mapping, observation, reward,
termination, terrain and pushes) runs in Rust (``hexrun_gym._hexrun.Env``); this class only makes
it a Gymnasium ``Env``. One step is one call into Rust.
"""

from __future__ import annotations

import difflib
import functools
import inspect
import numbers
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, ClassVar, SupportsFloat, TypeVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from hexrun_gym import _hexrun
from hexrun_gym.params import as_params

if TYPE_CHECKING:
    from hexrun_gym.envs.rendering import EnvRenderer

F = TypeVar("F", bound=Callable[..., Any])

#: The frame sides the renderer takes (pixels, closed): the Rust renderer's own range.
PIXEL_RANGE: tuple[int, int] = tuple(_hexrun.RENDER_SIZE_RANGE)  # type: ignore[assignment]
_PIXELS = f"[{PIXEL_RANGE[0]}, {PIXEL_RANGE[1]}]"

#: Keyword arguments that configure rendering rather than the simulation: (name, type, default,
#: description). The simulation's settings come from the Rust settings table (``settings``).
RENDER_ARGS: tuple[tuple[str, str, Any, str], ...] = (
    ("render_mode", "str | None", None, '"rgb_array", "rgb_array_list" or "human" (hexrun_gym.envs.rendering)'),
    ("width", "int", 480, f"frame width (pixels, {_PIXELS})"),
    ("height", "int", 480, f"frame height (pixels, {_PIXELS})"),
    ("render_fps", "float | None", None, "frames per simulated time unit in rgb_array_list and human (None: 25)"),
)
#: Keyword arguments that shape ``info`` (same layout as :data:`RENDER_ARGS`).
INFO_ARGS: tuple[tuple[str, str, Any, str], ...] = (
    (
        "info_events",
        "bool",
        False,
        'add the step\'s engine events to info["events"] as tuples (t, kind, leg); off, every info value has a '
        'fixed shape (info["num_events"] counts them, env.unwrapped.events() lists them)',
    ),
)
#: The keyword arguments of the Python layer, not settings of the Rust env.
PYTHON_ARGS = RENDER_ARGS + INFO_ARGS
_PYTHON_KWARGS = tuple(r[0] for r in PYTHON_ARGS)
#: The render modes (``hexrun_gym.envs.rendering``).
RENDER_MODES = ["human", "rgb_array", "rgb_array_list"]

#: Order of the exact initial state accepted by ``reset(options={"initial_state": ...})``.
INITIAL_STATE_KEYS = ("x", "z", "theta", "xd", "zd", "thd", "phase")

#: Seeds are unsigned 64-bit integers.
SEED_LIMIT = 2**64

#: The observation components every task shares (hexrun-env's names, in order), then the task's own.
_BASE_OBS_NAMES: list[str] = _hexrun.default_observation_names("flat")
#: Each shared observation component's index by name ("height", "pitch", "x_velocity", …).
OBS_INDEX: dict[str, int] = {name: k for k, name in enumerate(_BASE_OBS_NAMES)}


def _obs_span(prefix: str) -> slice:
    idx = [k for k, name in enumerate(_BASE_OBS_NAMES) if name.startswith(prefix)]
    return slice(idx[0], idx[-1] + 1)


#: Named parts of the observation vector, the same in every task: the body state and gait phase
#: (height … cos_phase), the legs' contact flags, the normalised feedforward pattern the action set,
#: then the task's own components (from ``BASE_OBS`` on; none on flat ground).
OBS_SLICES: dict[str, slice] = {
    "body": slice(0, _obs_span("contact_").start),
    "contacts": _obs_span("contact_"),
    "feedforward": _obs_span("ff_"),
    "task": slice(_hexrun.BASE_OBS, None),
}
#: Actions of an env with the default settings: one per feedforward component.
NUM_ACTIONS: int = len(_hexrun.FEEDFORWARD_NAMES)


def settings(task: str) -> list[dict[str, Any]]:
    """The env settings of a task from the Rust table (hexrun-env's ``settings``): dicts with
    ``name``, ``type``, ``default``, ``range``, ``doc`` and ``task_only``."""
    return [dict(s) for s in _hexrun.env_settings(task)]


def python_default(s: Mapping[str, Any]) -> Any:
    """A setting's default as the Python constructor shows it (the paper's params as None)."""
    if s["name"] == "params":
        return None
    return s["default"]


def check_seed(seed: Any, what: str = "seed") -> int | None:
    """A seed: None or an int in [0, 2**64) (not a bool or a float)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{what} must be an int in [0, 2**64) or None, not {type(seed).__name__}")
    if not 0 <= int(seed) < SEED_LIMIT:
        raise ValueError(f"{what} = {seed}: allowed [0, 2**64)")
    return int(seed)


def _span(lo: int, hi: int) -> str:
    return str(lo) if hi == lo else f"{lo}–{hi}"


def docstring_dims(task: str) -> dict[str, str]:
    """The sizes a docstring quotes, from the Rust tables (the default settings' observation)."""
    names = _hexrun.default_observation_names(task)
    base = _hexrun.BASE_OBS
    ff = len(_hexrun.FEEDFORWARD_NAMES)
    return {
        "num_actions": str(ff),
        "obs_dim": str(len(names)),
        "base_dim": str(base),
        "base_obs": _span(0, base - 1),
        "ff_obs": _span(base - ff, base - 1),
        "task_obs": _span(base, len(names) - 1),
    }


def type_cell(t: str) -> str:
    """A type annotation as a Markdown table cell (``|`` separates cells: written ``or``)."""
    return t.replace(" | ", " or ")


def arguments_table(task: str, *, task_only: bool) -> str:
    """The docstring's Arguments table, generated from the settings table (and the rendering
    arguments when ``task_only`` is false)."""
    rows = [("Parameter", "Type", "Default", "Allowed", "Description")]
    base = {s["name"]: s["default"] for s in settings("flat")}
    for s in settings(task):
        if task_only and not s["task_only"] and base.get(s["name"]) == s["default"]:
            continue
        d = python_default(s)
        rows.append((f"`{s['name']}`", type_cell(s["type"]), repr(d), s["range"], s["doc"]))
    if not task_only:
        rows += [(f"`{n}`", type_cell(t), repr(d), "", doc) for n, t, d, doc in PYTHON_ARGS]
    widths = [max(len(r[k]) for r in rows) for k in range(5)]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |"  # noqa: E731
    out = [line(rows[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(r) for r in rows[1:]]
    return "\n    ".join(out)


def env_config_kwargs(sig: inspect.Signature, env_config: Any, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of a constructor called with one positional mapping, as RLlib calls
    env classes (``cls(env_config)``, an ``EnvContext``): its entries join ``kwargs``. A key that
    is not a keyword argument, or one given both ways, raises ValueError naming it."""
    if env_config is None:
        return kwargs
    if not isinstance(env_config, Mapping):
        raise TypeError(f"env_config must be a mapping of keyword arguments, not {type(env_config).__name__}")
    names = [n for n, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
    unknown = [k for k in env_config if k not in names]
    if unknown:
        raise ValueError(f"env_config: unknown keys {unknown}; allowed: {names}")
    both = [k for k in env_config if k in kwargs]
    if both:
        raise ValueError(f"env_config: {both} also given as keyword arguments")
    return {**dict(env_config), **kwargs}


def _signature(task: str) -> inspect.Signature:
    params = [
        inspect.Parameter("self", inspect.Parameter.POSITIONAL_ONLY),
        inspect.Parameter("env_config", inspect.Parameter.POSITIONAL_ONLY, default=None, annotation="Mapping | None"),
    ]
    for s in settings(task):
        params.append(
            inspect.Parameter(
                s["name"], inspect.Parameter.KEYWORD_ONLY, default=python_default(s), annotation=s["type"]
            )
        )
    for n, t, d, _ in PYTHON_ARGS:
        params.append(inspect.Parameter(n, inspect.Parameter.KEYWORD_ONLY, default=d, annotation=t))
    return inspect.Signature(params, return_annotation=None)


def bind_kwargs(sig: inspect.Signature, kwargs: Mapping[str, Any]) -> inspect.BoundArguments:
    """Binds keyword arguments to a constructor's signature. An unknown name raises TypeError
    naming it, the closest valid name and all valid names (as ``gymnasium.make`` passes them on)."""
    names = [n for n, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
    unknown = [k for k in kwargs if k not in names]
    if unknown:
        close = difflib.get_close_matches(unknown[0], names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        # Python's own wording first: clients match it (torchrl probes gymnasium.make(id, frameskip=...)).
        raise TypeError(f"got an unexpected keyword argument {unknown[0]!r}{hint}; allowed: {', '.join(names)}")
    return sig.bind(None, **kwargs)


def plain_bools(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """``kwargs`` with numpy bools as Python bools, so that a setting that takes a number refuses
    them as it refuses ``True`` (numpy's bool converts to a float silently)."""

    def plain(v: Any) -> Any:
        if isinstance(v, np.bool_):
            return bool(v)
        if isinstance(v, (tuple, list)):
            return type(v)(plain(x) for x in v)
        return v

    return {k: plain(v) for k, v in kwargs.items()}


def check_options(options: Any, allowed: tuple[str, ...], elsewhere: Mapping[str, str] | None = None) -> dict[str, Any]:
    """A ``reset(options=...)`` mapping whose keys are all in ``allowed`` (ValueError naming an
    unknown key, e.g. a typo, and the allowed ones; ``elsewhere`` says where a key another env
    takes belongs)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, not {type(options).__name__}")
    for k in options:
        if k not in allowed:
            if elsewhere and k in elsewhere:
                raise ValueError(f"reset options: {k!r} {elsewhere[k]}")
            close = difflib.get_close_matches(str(k), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"reset options: unknown key {k!r}{hint}; allowed: {', '.join(allowed)}")
    return dict(options)


def batch_actions(actions: Any, shape: tuple[int, int]) -> NDArray[Any]:
    """A batch of actions as the native batch takes it (float32 or float64, C-contiguous): real
    numbers only, as the single env's ``step`` takes them. Bool, complex, string and bytes arrays,
    and anything but real numbers in a sequence or object array (bools included), raise TypeError
    instead of being converted."""
    if isinstance(actions, (str, bytes)):
        raise TypeError(f"actions must be real numbers (an array of shape {shape}), not {type(actions).__name__}")
    a = np.asarray(actions)
    if a.dtype.kind == "O" or (not isinstance(actions, np.ndarray) and a.dtype.kind in "iuf"):
        # Python objects (ints beyond 64 bits, mixed sequences): each must be a real number.
        for v in np.asarray(actions, dtype=object).flat:
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
                raise TypeError(f"action components must be real numbers, not {type(v).__name__}")
        if a.dtype.kind == "O":
            a = np.asarray(actions, dtype=np.float64)
    if a.dtype.kind not in "iuf":
        raise TypeError(f"actions must be real numbers (an array of shape {shape}), not dtype {a.dtype}")
    if a.dtype != np.float32 and a.dtype != np.float64:
        a = a.astype(np.float32)
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    return a


def initial_state_tuple(state: Any) -> tuple[float, float, float, float, float, float, float]:
    """Reads an exact initial state: a mapping with keys z, theta, xd, zd, thd, phase (and
    optionally x, default 0); a :class:`hexrun_gym.FixedPoint`'s apex works too."""
    if callable(getattr(state, "initial_state", None)):
        state = state.initial_state()
    if not isinstance(state, Mapping):
        raise TypeError(f"initial_state must be a dict with keys {INITIAL_STATE_KEYS}, got {type(state)}")
    unknown = set(state) - set(INITIAL_STATE_KEYS)
    missing = set(INITIAL_STATE_KEYS[1:]) - set(state)
    if unknown or missing:
        raise ValueError(f"initial_state keys: unknown {sorted(unknown)}, missing {sorted(missing)}")
    vals = []
    for k in INITIAL_STATE_KEYS:
        v = state.get(k, 0.0)
        if isinstance(v, (bool, str, bytes, complex)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise TypeError(f"initial_state[{k!r}] must be a real number, not {type(v).__name__}")
        vals.append(float(v))
    x, z, th, xd, zd, thd, phase = vals
    return (x, z, th, xd, zd, thd, phase)


def render_fps(dt: float) -> int:
    """Frames per second of one frame per step: 1/dt, rounded, in [1, 10**6]."""
    return max(1, round(min(1.0 / dt, 1e6)))


def info_events_flag(v: Any) -> bool:
    """The ``info_events`` argument: a bool."""
    if not isinstance(v, (bool, np.bool_)):
        raise TypeError(f"info_events must be a bool, not {type(v).__name__}")
    return bool(v)


def pixels_arg(name: str, v: Any) -> int:
    """A frame side: an int in :data:`PIXEL_RANGE`."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{name} must be an int, not {type(v).__name__}")
    if not PIXEL_RANGE[0] <= int(v) <= PIXEL_RANGE[1]:
        raise ValueError(f"{name} = {v}: allowed {_PIXELS}")
    return int(v)


def serialized(method: F) -> F:
    """Runs ``method`` holding the object's ``_lock``: a native batch releases the GIL while it
    steps, and a second thread's call on the same batch (a ``get_state`` during a ``step``, two
    threads stepping it) then waits for the first instead of failing."""

    @functools.wraps(method)
    def locked(self: Any, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            return method(self, *args, **kwargs)

    return locked  # type: ignore[return-value]


class RandomSnapshot:
    """The random state of an env (``np_random``, its seed, whether it was seeded) before a call
    that may be rejected; :meth:`restore` puts it back, the generator's position included."""

    def __init__(self, env: Any) -> None:
        self.rng: np.random.Generator | None = env._np_random
        self.seed = env._np_random_seed
        self.seeded: bool = env._seeded
        self.position: dict[str, Any] = {} if self.rng is None else self.rng.bit_generator.state

    def restore(self, env: Any) -> None:
        if self.rng is not None:
            self.rng.bit_generator.state = self.position
        env._np_random, env._np_random_seed, env._seeded = self.rng, self.seed, self.seeded


class HexRunBaseEnv(gym.Env[NDArray[np.float64], NDArray[np.float32]]):
    """Base class; see :class:`hexrun_gym.envs.HexRunEnv` for the documentation. A subclass sets
    ``task``; its constructor's keyword arguments, their defaults and the docstring's Arguments
    table (``{arguments}`` in the class docstring) come from the Rust settings table. A subclass
    also names ``gymnasium.Env`` among its direct bases: clients that tell the kind of an env from
    its class's direct bases (skrl's ``wrap_env(env)``, wrapper "auto") then recognise it."""

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 20}  # noqa: RUF012
    #: The Rust task: one of ``_hexrun.TASKS``.
    task: ClassVar[str] = "flat"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        sig = _signature(cls.task)

        def __init__(self: HexRunBaseEnv, env_config: Mapping[str, Any] | None = None, /, **kw: Any) -> None:
            kw = env_config_kwargs(sig, env_config, kw)
            bind_kwargs(sig, kw)  # TypeError for unknown names, naming the valid ones
            self._setup(kw)

        __init__.__signature__ = sig  # type: ignore[attr-defined]
        __init__.__doc__ = (
            f"Keyword arguments: see the {cls.__name__} docstring (Arguments). ``env_config``: the same "
            "as one mapping (RLlib's ``cls(env_config)``); its keys must be keyword arguments (ValueError)."
        )
        cls.__init__ = __init__  # type: ignore[method-assign]
        if cls.__doc__:
            doc = cls.__doc__.replace("{arguments}", arguments_table(cls.task, task_only=cls.task != "flat"))
            for key, value in docstring_dims(cls.task).items():
                doc = doc.replace("{" + key + "}", value)
            cls.__doc__ = doc

    def __init__(self, env_config: Mapping[str, Any] | None = None, /, **kwargs: Any) -> None:
        sig = _signature(self.task)
        kwargs = env_config_kwargs(sig, env_config, kwargs)
        bind_kwargs(sig, kwargs)
        self._setup(kwargs)

    @classmethod
    def split_kwargs(cls, **kwargs: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        """Binds keyword arguments to this class's signature (its defaults filled in) and splits
        them into the Rust env configuration and the Python layer's arguments (rendering,
        ``info_events``). Unknown names raise TypeError, as a call of the constructor would."""
        sig = _signature(cls.task)
        bound = bind_kwargs(sig, plain_bools(kwargs))
        bound.apply_defaults()
        args = dict(bound.arguments)
        args.pop("self")
        args.pop("env_config", None)
        render = {k: args.pop(k) for k in _PYTHON_KWARGS if k in args}
        args["params"] = as_params(args.get("params"))
        args["task"] = cls.task
        return args, render

    def _setup(self, kwargs: dict[str, Any]) -> None:
        self._kwargs = kwargs
        config, render = self.split_kwargs(**kwargs)
        self._core = _hexrun.Env(config)
        core = self._core
        core.info_events = info_events_flag(render.get("info_events", False))
        self.action_space = spaces.Box(-1.0, 1.0, (core.act_dim,), np.float32)
        self.observation_space = spaces.Box(core.obs_low, core.obs_high, dtype=np.float64)
        render_mode = render.get("render_mode")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode {render_mode!r}: allowed {RENDER_MODES}")
        self.render_mode = render_mode
        width = pixels_arg("width", render.get("width", 480))
        height = pixels_arg("height", render.get("height", 480))
        self._renderer: EnvRenderer | None = None
        # rgb_array gives one frame per decision; the other modes frames at render_fps.
        fps: float = render_fps(core.dt)
        if render_mode is not None:
            from hexrun_gym.envs.rendering import DEFAULT_RENDER_FPS, EnvRenderer

            fps_arg = render.get("render_fps")
            frames_per_unit = DEFAULT_RENDER_FPS if fps_arg is None else float(fps_arg)
            self._renderer = EnvRenderer(core, render_mode, width, height, frames_per_unit)
            if render_mode != "rgb_array":
                fps = frames_per_unit
        self.metadata = {**type(self).metadata, "render_fps": fps}
        self._seeded = False
        if render_mode != "human" and type(self).step is HexRunBaseEnv.step:
            # Nothing to do in Python around a step: ``env.step`` is then the Rust call itself (the
            # same arguments, results and errors as :meth:`step`), without a Python frame between.
            self.step = core.step  # type: ignore[method-assign]

    # ---- Gymnasium API --------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Starts an episode. ``options={"initial_state": {"z": …, "theta": …, "xd": …, "zd": …,
        "thd": …, "phase": …}}`` starts from that exact state (no noise)."""
        seed = check_seed(seed)
        options = check_options(
            options, ("initial_state",), {"reset_mask": "is an option of the vector envs (one env has no mask)"}
        )
        init = None
        if options and options.get("initial_state") is not None:
            init = initial_state_tuple(options["initial_state"])
        # A rejected reset changes nothing: not the generator, not whether the env was seeded.
        saved = RandomSnapshot(self)
        try:
            super().reset(seed=seed)
            if seed is None and not self._seeded:
                # No seed ever given: take one from Gymnasium's entropy-seeded generator.
                seed = int(self.np_random.integers(2**63))
            obs, info = self._core.reset(seed, init)
        except BaseException:
            saved.restore(self)
            raise
        self._seeded = True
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
        them in a window and returns None (see :mod:`hexrun_gym.envs.rendering`)."""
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
        """Simulated time per step (``control_dt``, the nominal half stride 1/(2f), or with
        ``decision="touchdown"`` the nominal quarter stride 1/(4f))."""
        return float(self._core.dt)

    def events(self) -> tuple[tuple[float, str, str | None], ...]:
        """The engine events of the last step: (t, kind, leg), kind one of touchdown, liftoff,
        slip_start, slip_stop, slip_reverse, apex (``info["events"]`` with ``info_events=True``)."""
        return self._core.events()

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
        # Unpickling runs code (as any pickle does): never unpickle data you do not trust.
        self._setup(state["kwargs"])
        self._core.set_state(state["core"])
        self._np_random = state["np_random"]
        self._seeded = state["seeded"]
        self.spec = state["spec"]
