"""Native Gymnasium vector environments: N hexapods stepped in Rust, in parallel over the cores,
in one call per batch, into preallocated arrays.

``gymnasium.make_vec("HexRun-v2", num_envs=N)`` builds one. Member i of a batch reset with
``seed=s`` runs exactly (bit for bit) the episodes of a single env reset with ``seed=s + i`` and
then reset without a seed after each episode, i.e. what ``SyncVectorEnv`` over N single envs
gives, in each of Gymnasium's autoreset modes (``autoreset_mode=``, as a keyword argument of
``gymnasium.make_vec``):

- ``AutoresetMode.NEXT_STEP`` (the default, Gymnasium's): the step after an episode ends resets
  that member, ignores its action and returns reward 0, not terminated, not truncated.
- ``AutoresetMode.SAME_STEP``: a member whose episode ends is reset in the same step; the
  returned observation and info are the new episode's, the last ones are in
  ``info["final_obs"]`` and ``info["final_info"]`` (masked by ``info["_final_obs"]``).
- ``AutoresetMode.DISABLED``: finished members stay finished until
  ``reset(options={"reset_mask": mask})``; stepping one raises.
"""

from __future__ import annotations

import threading
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from hexrun_gym import _hexrun
from hexrun_gym.envs import HexRunEnv, HexRunSpeedEnv, HexRunTerrainEnv
from hexrun_gym.envs.base import (
    OBS_SLICES,
    SEED_LIMIT,
    HexRunBaseEnv,
    RandomSnapshot,
    batch_actions,
    check_options,
    check_seed,
    info_events_flag,
    pixels_arg,
    render_fps,
    serialized,
)

#: The scalar row the Rust batch writes per member and step (hexrun-env's ``SCALAR_FIELDS``
#: columns): reward, terminated, truncated, the INFO_FIELDS, the episode step, first-of-episode.
COL_REWARD, COL_TERMINATED, COL_TRUNCATED = 0, 1, 2
#: The column of each of the INFO_FIELDS (in their order, after truncated).
COL_INFO: dict[str, int] = {name: COL_TRUNCATED + 1 + k for k, name in enumerate(_hexrun.INFO_FIELDS)}
#: The episode's step count (after the INFO_FIELDS).
COL_EPISODE_STEP = COL_TRUNCATED + 1 + len(_hexrun.INFO_FIELDS)
#: 1 in the first row of an episode (a reset happened in this step); the row's last column.
COL_FIRST_STEP = COL_EPISODE_STEP + 1
_FAILURES: dict[int, str] = dict(_hexrun.FAILURE_REASONS)
_CONTACTS = OBS_SLICES["contacts"]
#: Columns that are not info keys themselves (the failure code becomes termination_reason).
_SKIPPED_INFO = ("failure_code",)


#: The Rust batch's name of each autoreset mode.
_RUST_AUTORESET = {
    AutoresetMode.NEXT_STEP: "next_step",
    # The Gymnasium convention needs the reset's info as well as the last step's: the batch runs
    # without autoreset and the Python side resets the finished members in the same call.
    AutoresetMode.SAME_STEP: "disabled",
    AutoresetMode.DISABLED: "disabled",
}


def autoreset_mode_arg(mode: Any) -> AutoresetMode:
    """The ``autoreset_mode`` argument: an ``AutoresetMode`` or its value ("NextStep",
    "SameStep", "Disabled")."""
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, str):
        try:
            return AutoresetMode(mode)
        except ValueError:
            pass
    allowed = ", ".join(f"AutoresetMode.{m.name} ({m.value!r})" for m in AutoresetMode)
    raise ValueError(f"autoreset_mode = {mode!r}: allowed {allowed}")


class HexRunVectorEnv(VectorEnv[NDArray[np.float64], NDArray[np.float32], NDArray[np.float64]]):
    """A batch of :class:`hexrun_gym.envs.HexRunEnv` stepped natively; takes the single env's
    keyword arguments, plus ``num_envs``, ``max_episode_steps``, ``autoreset_mode``
    (``gymnasium.vector.AutoresetMode``, default NEXT_STEP) and ``copy`` (return copies of the
    observation buffer; with False the returned array is overwritten by the next step).

    ``info`` holds arrays of shape (num_envs,) with Gymnasium's ``_key`` masks: reward_forward,
    reward_ctrl, reward_healthy (and reward_tracking, target_speed for the speed task),
    x_position, x_velocity, actuator_power, cost_of_transport, duration, time, slip, num_events,
    episode_step, contacts (num_envs, 6) (the keys of the single env's info, every step) and
    termination_reason (str, masked to the members that fell in the step, as the single env's).
    In SAME_STEP mode ``final_obs`` and ``final_info`` carry the last observation and info of
    the episodes that ended. Per-member engine events are available from :meth:`events`
    (and as ``info["events"]``, an object array of tuples, with ``info_events=True``).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    env_class: ClassVar[type[HexRunBaseEnv]] = HexRunEnv

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        **kwargs: Any,
    ) -> None:
        config, render = self.env_class.split_kwargs(**kwargs)
        self._kwargs = dict(kwargs)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, not {type(num_envs).__name__}")
        self.num_envs = int(num_envs)
        self.autoreset_mode = autoreset_mode_arg(autoreset_mode)
        self.copy = copy
        self._max_episode_steps = max_episode_steps
        self._info_events = info_events_flag(render.get("info_events", False))
        self._core = _hexrun.VecEnv(config, self.num_envs, _RUST_AUTORESET[self.autoreset_mode], max_episode_steps)
        template = _hexrun.Env(config)
        self.single_action_space = spaces.Box(-1.0, 1.0, (template.act_dim,), np.float32)
        self.single_observation_space = spaces.Box(template.obs_low, template.obs_high, dtype=np.float64)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.metadata = {
            **type(self).metadata,
            "render_fps": render_fps(template.dt),
            "autoreset_mode": self.autoreset_mode,
        }
        self.render_mode = render.get("render_mode")
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {self.render_mode!r}: the vector env renders 'rgb_array' only")
        self._size = (pixels_arg("width", render.get("width", 480)), pixels_arg("height", render.get("height", 480)))
        self._renderers: list[Any] = []
        self._obs = np.zeros((self.num_envs, template.obs_dim), np.float64)
        self._scalars = np.zeros((self.num_envs, _hexrun.SCALAR_FIELDS), np.float64)
        self._all = np.ones(self.num_envs, dtype=bool)
        self._task: str = config["task"]
        shown = set(_hexrun.TASK_INFO_FIELDS[self._task])
        #: The info fields of this task in the order of the table: (key, its mask key, column, kind).
        self._info_columns = [
            (name, f"_{name}", COL_INFO[name], kind)
            for name, (kind, optional) in _hexrun.INFO_FIELD_KINDS.items()
            if name not in _SKIPPED_INFO and not (optional and name not in shown)
        ]
        self._seeded = False
        self._lock = threading.Lock()

    # ---- Gymnasium VectorEnv API ------------------------------------------------------------------

    @serialized
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """Resets all members (or those of ``options["reset_mask"]``, a bool array of shape
        (num_envs,); info then masks the others out). An int seed s seeds member i with s + i;
        a list gives one seed (or None) per member. Terrain task: ``options["terrain"]``, a list
        with per member None or a pair ``(max_step_height, max_level)``, gives the members those
        settings from this reset on, autoresets included (a member then runs as the single env
        made with them; its ``max_level`` at most the batch's, whose observation space it keeps)."""
        options = check_options(
            options,
            ("reset_mask", "terrain"),
            {
                "initial_state": "is a single env's option: the vector env resets members from seeds "
                "(set_state(i, state) puts member i in an exact state, e.g. a single env's get_state())"
            },
        )
        seeds: list[int | None] | None
        # Everything is checked before anything changes: a rejected reset changes nothing (not the
        # generator, not whether the batch was seeded, no member).
        saved = RandomSnapshot(self)
        new_rng = None
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            first = check_seed(seed)
            assert first is not None
            if first + self.num_envs > SEED_LIMIT:
                raise ValueError(
                    f"seed = {seed}: member seeds seed + i must stay below 2**64 (num_envs = {self.num_envs})"
                )
            new_rng = _seeding(first)
            seeds = [first + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = None
        elif isinstance(seed, (list, tuple)):
            seeds = [check_seed(s, "seed[i]") for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list has {len(seeds)} entries, expected {self.num_envs}")
        else:
            raise TypeError(f"seed must be an int, a list of ints or None, not {type(seed).__name__}")
        mask = self._all
        if options and options.get("reset_mask") is not None:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},)")
        try:
            if new_rng is not None:
                self._np_random, self._np_random_seed = new_rng
            elif seed is None and not self._seeded:
                seeds = [int(s) for s in self.np_random.integers(2**63, size=self.num_envs)]
            terrain = options.get("terrain") if options else None
            self._core.reset(
                self._obs,
                self._scalars,
                seeds,
                None if mask is self._all else mask.tolist(),
                None if terrain is None else list(terrain),
            )
        except BaseException:
            saved.restore(self)
            raise
        self._seeded = True
        obs = self._obs.copy() if self.copy else self._obs
        return obs, self._info(obs, self._scalars, mask.copy())

    @serialized
    def step(self, actions: NDArray[np.float32]) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Steps every member (one call into Rust, the GIL released)."""
        a = batch_actions(actions, (self.num_envs, self.single_action_space.shape[0]))  # type: ignore[index]
        s = self._scalars
        self._core.step(a, self._obs, s)
        rewards = s[:, COL_REWARD].copy()
        terminated, truncated = s[:, COL_TERMINATED] != 0.0, s[:, COL_TRUNCATED] != 0.0
        if self.autoreset_mode != AutoresetMode.SAME_STEP:
            obs = self._obs.copy() if self.copy else self._obs
            return obs, rewards, terminated, truncated, self._info(obs, s, self._all)
        done = terminated | truncated
        if not done.any():
            obs = self._obs.copy() if self.copy else self._obs
            return obs, rewards, terminated, truncated, self._info(obs, s, self._all)
        # Same-step autoreset: keep the last step's rows, reset the finished members (no seed: their
        # random streams continue, as a single env's reset() does).
        final_obs_rows, final_scalars = self._obs[done].copy(), s.copy()
        final_info = self._info(self._obs, final_scalars, done)
        self._core.reset(self._obs, s, None, done.tolist())
        obs = self._obs.copy() if self.copy else self._obs
        info = self._info(obs, s, self._all)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for row, i in zip(final_obs_rows, np.flatnonzero(done)):
            final_obs[i] = row
        info["final_obs"], info["_final_obs"] = final_obs, done
        info["final_info"], info["_final_info"] = final_info, done
        return obs, rewards, terminated, truncated, info

    def _info(self, obs: NDArray[np.float64], s: NDArray[np.float64], m: NDArray[np.bool_]) -> dict[str, Any]:
        """The info of scalar rows ``s``; ``m`` masks the members it describes."""
        cols = s.T.copy()
        info: dict[str, Any] = {}
        for name, mask_name, k, kind in self._info_columns:
            col = cols[k]
            info[name] = col != 0.0 if kind == "bool" else col.astype(np.int64) if kind == "int" else col
            info[mask_name] = m
        info["episode_step"] = cols[COL_EPISODE_STEP].astype(np.int64)
        info["_episode_step"] = m
        info["contacts"] = obs[:, _CONTACTS] > 0.5
        info["_contacts"] = m
        # A fall's reason, as the single env's info has it (masked to the members that fell).
        codes = cols[COL_INFO["failure_code"]]
        failed = (codes != 0.0) & m
        if failed.any():
            reasons = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(failed):
                reasons[i] = _FAILURES[int(codes[i])]
            info["termination_reason"] = reasons
            info["_termination_reason"] = failed
        if self._info_events:
            events = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(m):
                events[i] = self._core.events(int(i))
            info["events"] = events
            info["_events"] = m
        return info

    # The ignore: gymnasium 1.2 types VectorEnv.render with an unbound TypeVar (1.4: a union).
    @serialized
    def render(self) -> tuple[NDArray[np.uint8], ...] | None:  # type: ignore[override]
        """One rgb_array frame per member (render_mode="rgb_array")."""
        if self.render_mode is None:
            return None
        if not self._renderers:
            self._renderers.append(_hexrun.Renderer(*self._size))
        return tuple(self._renderers[0].draw_member(self._core, i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._renderers = []

    # ---- Extras ------------------------------------------------------------------------------------

    @serialized
    def events(self, i: int) -> tuple[tuple[float, str, str | None], ...]:
        """The engine events of member i's last step: (t, kind, leg)."""
        return self._core.events(i)

    @serialized
    def get_state(self, i: int) -> bytes:
        """Member i's state (as :meth:`hexrun_gym.envs.HexRunEnv.get_state`)."""
        return bytes(self._core.get_state(i))

    @serialized
    def set_state(self, i: int, state: bytes) -> None:
        """Restores member i from a single env's or a member's :meth:`get_state`."""
        self._core.set_state(i, state)


def _seeding(seed: int) -> tuple[np.random.Generator, int]:
    from gymnasium.utils import seeding

    return seeding.np_random(seed)


# Each class names Gymnasium's VectorEnv among its direct bases: clients that tell the kind of an
# env from its class's direct bases (skrl's ``wrap_env(env)``, wrapper "auto") recognise every one.
class HexRunTerrainVectorEnv(HexRunVectorEnv, VectorEnv):
    """A native batch of :class:`hexrun_gym.envs.HexRunTerrainEnv`."""

    env_class = HexRunTerrainEnv


class HexRunSpeedVectorEnv(HexRunVectorEnv, VectorEnv):
    """A native batch of :class:`hexrun_gym.envs.HexRunSpeedEnv`."""

    env_class = HexRunSpeedEnv
