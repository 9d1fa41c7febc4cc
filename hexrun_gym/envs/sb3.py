"""A stable-baselines3 ``VecEnv`` over the native Rust batch (SB3 does not take Gymnasium vector
envs). Episodes reset in the same step they end (SB3's convention): the returned observation of a
finished member is the new episode's first, the last one is in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` marks time-outs.
Every step's ``infos[i]`` carries the single env's info terms (of the episode's last step where
one ended) and ``episode_step``; where an episode ended, ``termination_reason`` (the fall's reason,
or "" at the time limit), so ``VecMonitor(info_keywords=...)`` and callbacks can read them.

>>> from stable_baselines3 import PPO
>>> from stable_baselines3.common.vec_env import VecMonitor
>>> venv = VecMonitor(HexRunSB3VecEnv("HexRun-v2", num_envs=8, seed=0), info_keywords=("x_velocity",))
>>> model = PPO("MlpPolicy", venv, device="cpu")  # doctest: +SKIP
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from hexrun_gym.optional import missing

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn
except ModuleNotFoundError as e:  # pragma: no cover - exercised by the light venv's test
    if e.name is None or e.name.partition(".")[0] != "stable_baselines3":
        raise
    raise missing("stable_baselines3", "hexrun_gym.envs.sb3") from e

from hexrun_gym import _hexrun
from hexrun_gym.envs.base import HexRunBaseEnv, batch_actions, pixels_arg, serialized
from hexrun_gym.envs.vector import _CONTACTS, COL_EPISODE_STEP, COL_INFO, COL_REWARD, COL_TERMINATED, COL_TRUNCATED

_FAILURES: dict[int, str] = dict(_hexrun.FAILURE_REASONS)
#: The failure code's column in the scalar rows (hexrun-env's wire table).
_COL_FAILURE = COL_INFO["failure_code"]


def _env_class(env_id: str) -> type[HexRunBaseEnv]:
    import hexrun_gym  # noqa: F401  (registers the ids)

    spec = gym.spec(env_id)
    entry = spec.entry_point
    if not isinstance(entry, str):
        raise ValueError(f"{env_id} is not a hexrun env")
    module, _, name = entry.partition(":")
    import importlib

    cls = getattr(importlib.import_module(module), name)
    if not (isinstance(cls, type) and issubclass(cls, HexRunBaseEnv)):
        raise ValueError(f"{env_id} is not a hexrun env")
    return cls


class HexRunSB3VecEnv(VecEnv):
    """``num_envs`` members of ``env_id`` (a registered hexrun id) stepped in Rust in one call.
    ``max_episode_steps`` defaults to the registration's; ``seed`` seeds member i with seed + i at
    the first reset. Other keyword arguments go to the env (as for ``gymnasium.make``)."""

    def __init__(
        self,
        env_id: str = "HexRun-v2",
        num_envs: int = 8,
        *,
        seed: int | None = None,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        cls = _env_class(env_id)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, not {type(num_envs).__name__}")
        spec = gym.spec(env_id)
        if max_episode_steps is None:
            max_episode_steps = spec.max_episode_steps
        kwargs = {**spec.kwargs, **kwargs}  # the id's settings (as gymnasium.make), then the caller's
        config, render = cls.split_kwargs(**kwargs)
        if render.get("info_events"):
            # The batch resets a finished member in the step it ends, which clears the events of
            # that episode's last step: they would be missing exactly where an episode ends.
            raise ValueError(
                "info_events = True: not available in the SB3 adapter (a finished member's last events are "
                "gone at its same-step reset); use gymnasium.make_vec(..., info_events=True) or the single env"
            )
        self.env_id = env_id
        self.render_mode: str | None = render.get("render_mode")
        self._size = (pixels_arg("width", render.get("width", 480)), pixels_arg("height", render.get("height", 480)))
        self._template = cls(**kwargs)
        self._core = _hexrun.VecEnv(config, int(num_envs), "same_step", max_episode_steps)
        od = self._template.observation_space.shape[0]  # type: ignore[index]
        self._obs = np.zeros((num_envs, od), np.float64)
        self._final = np.zeros((num_envs, od), np.float64)
        self._scalars = np.zeros((num_envs, _hexrun.SCALAR_FIELDS), np.float64)
        self._actions: NDArray[np.float32] | None = None
        self._renderers: list[Any] = []
        self._lock = threading.Lock()
        # The scalar rows' info columns (hexrun-env's wire table) by kind: floats as they are,
        # bools and counts converted; then episode_step.
        shown = set(_hexrun.TASK_INFO_FIELDS[config["task"]])
        cols = [
            (name, kind, COL_INFO[name])
            for name, (kind, optional) in _hexrun.INFO_FIELD_KINDS.items()
            if kind != "failure" and (not optional or name in shown)
        ] + [("episode_step", "int", COL_EPISODE_STEP)]
        by_kind = [[c for c in cols if c[1] == kind] for kind in ("float", "bool", "int")]
        self._info_cols = tuple([c[2] for c in group] for group in by_kind)
        self._info_names = [c[0] for group in by_kind for c in group]
        super().__init__(int(num_envs), self._template.observation_space, self._template.action_space)
        self.metadata = self._template.metadata
        if seed is not None:
            self.seed(seed)

    @serialized
    def reset(self) -> NDArray[np.float64]:
        given = sorted({k for o in self._options for k in (o or {})})
        if given:
            # Refused, not ignored: the members reset from seeds (set_state puts one in a state).
            self._reset_options()
            raise ValueError(f"reset options {given}: HexRunSB3VecEnv takes none (env_method('set_state', ...) does)")
        seeds = [None if s is None else int(s) for s in self._seeds]
        if all(s is None for s in seeds) and not getattr(self, "_seeded", False):
            seeds = [int(s) for s in np.random.SeedSequence().generate_state(self.num_envs, np.uint64) >> 1]
        self._core.reset(self._obs, self._scalars, seeds, None)
        self._seeded = True
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._obs.copy()

    def step_async(self, actions: NDArray[Any]) -> None:
        a = batch_actions(actions, (self.num_envs, self.action_space.shape[0]))  # type: ignore[index]
        self._actions = np.ascontiguousarray(a, dtype=np.float32).reshape(self.num_envs, -1)

    @serialized
    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async() first"
        s = self._scalars
        self._core.step(self._actions, self._obs, s, self._final)
        terminated = s[:, COL_TERMINATED] != 0.0
        truncated = s[:, COL_TRUNCATED] != 0.0
        dones = terminated | truncated
        infos = self._step_infos(s, dones)
        contacts = np.where(dones[:, None], self._final[:, _CONTACTS], self._obs[:, _CONTACTS]) > 0.5
        for info, c in zip(infos, contacts):
            info["contacts"] = c
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self._final[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return self._obs.copy(), s[:, COL_REWARD].astype(np.float32), dones, infos

    def _step_infos(self, s: NDArray[np.float64], dones: NDArray[np.bool_]) -> list[dict[str, Any]]:
        """Each member's info of the step (of the episode's last step where one ended): the
        single env's info terms as Python scalars (``contacts`` is added by the caller),
        ``episode_step`` and, where the episode ended, ``termination_reason`` (the fall's reason,
        or "" at the time limit), as the single env's info has them."""
        f, b, i = self._info_cols
        cols: list[list[Any]] = [
            *s[:, f].T.tolist(),
            *(s[:, b].T != 0.0).tolist(),
            *s[:, i].T.astype(np.int64).tolist(),
        ]
        names = self._info_names
        infos = [dict(zip(names, row)) for row in zip(*cols)]
        codes = s[:, _COL_FAILURE].astype(np.int64)
        for k in np.flatnonzero(dones):
            infos[k]["termination_reason"] = _FAILURES.get(int(codes[k]), "")
        return infos

    def close(self) -> None:
        self._renderers = []

    @serialized
    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        if not self._renderers:
            self._renderers.append(_hexrun.Renderer(*self._size))
        return [self._renderers[0].draw_member(self._core, i) for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attributes of the members (they share one configuration: read from a template env)."""
        if attr_name == "render_mode":
            return [self.render_mode for _ in self._get_indices(indices)]
        value = getattr(self._template, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError("the members are Rust envs sharing one configuration; their attributes are fixed")

    @serialized
    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kw: Any) -> list[Any]:
        """``get_state`` and ``set_state`` act on each member; other methods run on the template."""
        idx: Iterable[int] = self._get_indices(indices)
        if method_name == "get_state":
            return [bytes(self._core.get_state(i)) for i in idx]
        if method_name == "set_state":
            for i in idx:
                self._core.set_state(i, *method_args)
            return [None for _ in self._get_indices(indices)]
        return [getattr(self._template, method_name)(*method_args, **kw) for _ in idx]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
