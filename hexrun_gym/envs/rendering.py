"""Watching the runner: the envs' render modes, videos with the right frame durations, and
episodes side by side (:func:`side_by_side`; the task comparisons of ``hexrun render --compare``,
with the shipped gaits and policies, are :mod:`hexrun_gym.eval.videos`).

Frames are drawn in Rust (``hexrun_gym._hexrun.Renderer``, the ``hexrun-render`` crate): body,
springs (stance solid, swing dashed, slipping feet ringed), ground with steps and distance marks,
terrain scan points, pushes as arrows, and an overlay (t, ẋ, the feedforward pattern in force). The
camera follows the body. Between decisions, the env records the engine's states at
``render_fps`` frames per simulated time unit from its own integration steps (never by splitting
one), so a rendered episode is bit for bit an unrendered one, and a half-stride episode plays
smoothly: one simulated time unit is one second of video.

Render modes (``render_mode=``):

- ``"rgb_array"``: ``render()`` returns the current state as an (H, W, 3) uint8 array; the
  metadata's ``render_fps`` is one frame per decision (1/dt), for per-step recorders.
- ``"rgb_array_list"``: ``render()`` returns the frames since the last call (or reset), at
  ``render_fps`` of simulated time whatever the decision interval.
- ``"human"``: plays the frames in a matplotlib window at ``render_fps``, opened at the first
  ``render()``. Where no window can open (no display, or a matplotlib backend without windows)
  the env warns once (:class:`NoWindowWarning`) and runs without showing anything.

Gymnasium 1.4's ``RecordVideo`` keeps one frame per step (the last of a list);
:class:`RecordVideo` here keeps all of them, so a half-stride episode plays at real speed.

``MatplotlibRenderer`` is the earlier matplotlib drawing, kept as the benchmark's reference
(``hexrun render --bench``). Imported only when an env renders, so the envs work without it.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import RecordVideo as _GymRecordVideo
from numpy.typing import NDArray

from hexrun_gym import _hexrun
from hexrun_gym.optional import require

#: The render modes of the hexrun envs.
RENDER_MODES = ("human", "rgb_array", "rgb_array_list")
#: Frames per simulated time unit in ``rgb_array_list`` and ``human`` modes (the default of the
#: envs' ``render_fps``). 25 keeps GIF frame durations exact (GIF counts in 1/100 s).
DEFAULT_RENDER_FPS = 25.0
#: Colours of what the frames show, name → (r, g, b) (from the Rust renderer).
COLOURS: Mapping[str, tuple[int, int, int]] = _hexrun.RENDER_COLOURS

Frame = NDArray[np.uint8]


class NoWindowWarning(UserWarning):
    """``render_mode="human"`` where no window can open (no display, or a matplotlib backend that
    draws no windows): the env runs as it would, ``render()`` returns None and shows nothing."""


def _display() -> str | None:
    """Why no window can open here, or None if one can."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display: neither DISPLAY nor WAYLAND_DISPLAY is set (a headless machine or an ssh session without X forwarding)"
    return None


def _no_window(why: str) -> None:
    warnings.warn(
        f"render_mode='human' shows nothing here: {why}. The env runs as it would and render() returns "
        "None. To see the runner, use render_mode='rgb_array_list' and write a video "
        "(hexrun_gym.envs.rendering.RecordVideo or write_video).",
        NoWindowWarning,
        stacklevel=4,
    )


def _open_window(width: int, height: int) -> tuple[Any, Any, Any] | str:
    """A matplotlib window for frames, or why none can open."""
    why = _display()
    if why is not None:
        return why
    matplotlib = require("matplotlib", 'render_mode="human"')
    backend = matplotlib.get_backend().lower()
    if backend in {"agg", "pdf", "ps", "svg", "cairo", "template", "pgf"}:
        return (
            f"matplotlib's backend is {backend!r}, which cannot open windows (set MPLBACKEND to an "
            "interactive one such as TkAgg or QtAgg, with its toolkit installed)"
        )
    import matplotlib.pyplot as plt

    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.axis("off")
    image = ax.imshow(np.zeros((height, width, 3), np.uint8))
    plt.show(block=False)
    return plt, fig, image


class EnvRenderer:
    """The drawing side of one env (made by the env when ``render_mode`` is set): ``render()``
    returns what the mode asks for. ``core`` is the env's ``_hexrun.Env``."""

    def __init__(
        self,
        core: Any,
        mode: str,
        width: int = 480,
        height: int = 480,
        fps: float = DEFAULT_RENDER_FPS,
        label: str = "",
    ) -> None:
        if mode not in RENDER_MODES:
            raise ValueError(f"render_mode {mode!r}: allowed {list(RENDER_MODES)}")
        self.core = core
        self.mode = mode
        self.fps = float(fps)
        self.label = label
        self._size = (int(width), int(height))
        self._window: tuple[Any, Any, Any] | None = None
        #: Human mode where no window can open: why (warned once); the frames are then not drawn.
        self._no_window: str | None = None
        self._renderer = _hexrun.Renderer(*self._size)
        if mode == "human":
            # The window opens at the first render(); without a display, human mode shows nothing
            # (one warning) instead of failing the construction (Gymnasium's check_env makes
            # every render mode, headless too).
            self._no_window = _display()
            if self._no_window is not None:
                _no_window(self._no_window)
            else:
                require("matplotlib", 'render_mode="human"')
        if mode == "rgb_array_list" or (mode == "human" and self._no_window is None):
            _hexrun.Renderer.record(core, self.fps)
        self._shown_at = 0.0

    def render(self) -> Frame | list[Frame] | None:
        if self.mode == "rgb_array":
            return self._renderer.draw(self.core, self.label)
        if self._no_window is not None:
            return None
        if self.mode == "human" and self._window is None:
            window = _open_window(*self._size)
            if isinstance(window, str):
                self._no_window = window
                _no_window(window)
                _hexrun.Renderer.record(self.core, None)  # nothing will draw the frames
                return None
            self._window = window
        frames = self._renderer.draw_recorded(self.core, self.label)
        if self.mode == "rgb_array_list":
            return list(frames)
        assert self._window is not None
        plt, fig, image = self._window
        for f in frames:
            image.set_data(f)
            fig.canvas.draw_idle()
            # Real time: each frame stays 1/fps of wall time after the one before.
            wait = self._shown_at + 1.0 / self.fps - time.perf_counter()
            plt.pause(max(1e-3, wait))
            self._shown_at = time.perf_counter()
        return None

    def close(self) -> None:
        if self._window is not None:
            plt, fig, _ = self._window
            plt.close(fig)
            self._window = None


class RecordVideo(_GymRecordVideo):
    """Gymnasium's ``RecordVideo`` that keeps every frame of an ``rgb_array_list`` env (gymnasium
    1.4 keeps only the last of each step's list), so a half-stride episode plays at real speed
    (the env's ``render_fps``). Same arguments as ``gymnasium.wrappers.RecordVideo``, which needs
    moviepy (the ``[render]`` extra)."""

    def __new__(cls, *args: Any, **kwargs: Any) -> RecordVideo:
        require("moviepy", "RecordVideo")  # before the object exists (its __del__ needs __init__'s fields)
        return super().__new__(cls)

    def _capture_frame(self) -> None:
        assert self.recording, "Cannot capture a frame, recording wasn't started."
        # Any: gymnasium 1.2's RenderFrame is a TypeVar, 1.4's a union.
        frames: Any = self.env.render()
        if isinstance(frames, list):
            self.recorded_frames += frames
        elif isinstance(frames, np.ndarray):
            self.recorded_frames.append(frames)
        else:
            self.stop_recording()
            gym.logger.warn(f"Recording stopped: render() returned {type(frames)}, not frames.")


def write_video(frames: Sequence[Frame] | NDArray[np.uint8], path: str | os.PathLike[str], fps: float) -> Path:
    """Writes frames as a GIF (frame durations 1000/fps ms, looping) or an MP4 (by the suffix).
    MP4 needs imageio's ffmpeg plugin (``imageio-ffmpeg``); both come with the ``[render]`` extra."""
    iio = require("imageio.v3", "writing a video")

    path = Path(path)
    if len(frames) == 0:
        raise ValueError(f"{path}: no frames to write")
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: the video format comes from the suffix: .gif or .mp4")
    path.parent.mkdir(parents=True, exist_ok=True)
    stack = np.stack(list(frames)) if not isinstance(frames, np.ndarray) else frames
    if suffix == ".gif":
        # imageio's pillow plugin takes the duration in milliseconds.
        iio.imwrite(path, stack, duration=1000.0 / fps, loop=0)
        return path
    require("imageio_ffmpeg", f"{path}: MP4 (or write a .gif)")
    # H.264 in yuv420p wants even sides: repeat the last row or column where one is odd.
    pad = ((0, 0), (0, stack.shape[1] % 2), (0, stack.shape[2] % 2), (0, 0))
    if any(p[1] for p in pad):
        stack = np.pad(stack, pad, mode="edge")
    iio.imwrite(path, stack, plugin="FFMPEG", fps=fps, codec="libx264", pixelformat="yuv420p", macro_block_size=2)
    return path


# ---- Side by side ----------------------------------------------------------------------------

#: A policy for the comparison: (observation, info) → action; None is the zero action (the
#: paper's open-loop gait).
Act = Callable[[NDArray[np.float64], Mapping[str, Any]], NDArray[np.float32]]


@dataclass
class Runner:
    """One row of a comparison: ``label`` drawn in the frame, the env, and the policy."""

    label: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    act: Act | None = None


def episode_frames(
    runner: Runner,
    seed: int,
    t_end: float,
    fps: float = DEFAULT_RENDER_FPS,
    width: int = 480,
    height: int = 240,
    max_steps: int = 10_000,
) -> list[Frame]:
    """The frames of one seeded episode at ``fps`` per simulated time unit up to ``t_end`` (fewer if
    it ends sooner)."""
    import hexrun_gym  # noqa: F401  (registers the ids)

    env = gym.make(
        runner.env_id, render_mode="rgb_array_list", width=width, height=height, render_fps=fps, **runner.env_kwargs
    )
    try:
        env.unwrapped._renderer.label = runner.label  # type: ignore[attr-defined]
        obs, info = env.reset(seed=seed)
        frames: list[Frame] = list(env.render())  # type: ignore[arg-type]
        n_max = int(np.floor(t_end * fps + 1e-9)) + 1
        zero = np.zeros(env.action_space.shape or (), np.float32)
        for _ in range(max_steps):
            if len(frames) >= n_max:
                break
            a = zero if runner.act is None else runner.act(obs, info)
            obs, _, term, trunc, info = env.step(a)
            frames += env.render()  # type: ignore[arg-type]
            if term or trunc:
                break
    finally:
        env.close()
    return frames[:n_max]


def side_by_side(
    runners: Sequence[Runner],
    seed: int,
    t_end: float,
    fps: float = DEFAULT_RENDER_FPS,
    width: int = 480,
    height: int = 240,
) -> list[Frame]:
    """The runners' episodes on the same seed (the same terrain and pushes when their tasks agree),
    stacked top to bottom frame by frame; an episode that ends sooner holds its last frame."""
    if not runners:
        raise ValueError("side_by_side needs at least one runner")
    rows = [episode_frames(r, seed, t_end, fps, width, height) for r in runners]
    n = max(len(r) for r in rows)
    return [np.concatenate([r[min(k, len(r) - 1)] for r in rows], axis=0) for k in range(n)]


# ---- Benchmark -------------------------------------------------------------------------------


def bench(
    frames: int = 300, width: int = 480, height: int = 480, repeats: int = 5, matplotlib: bool = True
) -> dict[str, float]:
    """Frames per second (median of ``repeats``) at ``width``×``height`` of: the Rust rasterizer
    drawing recorded frames (``rgb_array_list``), the same through ``env.render()`` one state at a
    time (``rgb_array``), and the matplotlib reference. One thread each."""
    import hexrun_gym  # noqa: F401

    out: dict[str, float] = {}
    env = gym.make(
        "HexRunTerrain-v2",
        render_mode="rgb_array_list",
        width=width,
        height=height,
        render_fps=DEFAULT_RENDER_FPS,
        max_episode_steps=1000,
    )
    env.reset(seed=0)
    core = env.unwrapped._core  # type: ignore[attr-defined]
    rates = []
    for _ in range(repeats):
        env.reset(seed=0)
        env.render()
        n = 0
        t_draw = 0.0
        while n < frames:
            _, _, te, tr, _ = env.step(np.zeros(env.action_space.shape or (), np.float32))
            t0 = time.perf_counter()
            n += len(env.render())  # type: ignore[arg-type]
            t_draw += time.perf_counter() - t0
            if te or tr:
                env.reset(seed=0)
                env.render()
        rates.append(n / t_draw)
    out["rust_rgb_array_list"] = float(np.median(rates))
    r = _hexrun.Renderer(width, height)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(frames):
            r.draw(core)
        rates.append(frames / (time.perf_counter() - t0))
    out["rust_rgb_array"] = float(np.median(rates))
    env.close()
    if matplotlib:
        m = MatplotlibRenderer(width, height)
        k = max(10, frames // 10)
        rates = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(k):
                m.draw(core.render_data)
            rates.append(k / (time.perf_counter() - t0))
        out["matplotlib"] = float(np.median(rates))
    return out


# ---- The matplotlib reference ----------------------------------------------------------------

#: Colours of the left tripod (LF, RM, LH) and the right tripod (RF, LM, RH) (matplotlib).
TRIPOD_COLOURS = ("#1f77b4", "#ff7f0e")
#: Half width of the matplotlib view around the body (h0).
VIEW_HALF_WIDTH = 1.7

RenderData = Callable[..., dict[str, Any]]


def _zigzag(p: NDArray[np.float64], q: NDArray[np.float64], teeth: int = 6, width: float = 0.04) -> NDArray[np.float64]:
    """Points of a spring drawn from p to q: straight ends, zigzag in the middle half."""
    d = q - p
    length = float(np.hypot(*d))
    if length < 1e-9:
        return np.stack([p, q])
    u = d / length
    n = np.array([-u[1], u[0]])
    s = np.concatenate([[0.0, 0.25], np.linspace(0.25, 0.75, 2 * teeth + 1)[1:-1], [0.75, 1.0]])
    off = np.zeros_like(s)
    off[2:-2] = width * np.where(np.arange(len(s) - 4) % 2 == 0, 1.0, -1.0)
    return p + np.outer(s * length, u) + np.outer(off, n)


class MatplotlibRenderer:
    """The earlier matplotlib side view (Agg canvas → uint8 H×W×3), kept as the benchmark's
    reference. ``draw(render_data)`` takes the compiled env's ``render_data``."""

    def __init__(self, width: int = 480, height: int = 480) -> None:
        require("matplotlib", "the matplotlib renderer (hexrun render --bench; --no-matplotlib skips it)")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.width = int(width)
        self.height = int(height)
        dpi = 100
        self.fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))

    def draw(self, render_data: RenderData) -> Frame:
        """Draws the current state and returns the frame (height, width, 3) uint8."""
        aspect = self.height / self.width
        probe = render_data(-1.0, 1.0, 2)
        x_c = float(probe["body"][0])
        lo, hi = x_c - VIEW_HALF_WIDTH, x_c + VIEW_HALF_WIDTH
        d = render_data(lo, hi, 200)
        body = d["body"]
        hips, feet, contacts = d["hips"], d["feet"], d["contacts"]
        tx, tz = d["terrain_x"], d["terrain_z"]
        ground = float(np.interp(x_c, tx, tz))
        z_lo = ground - 0.25
        z_hi = z_lo + 2 * VIEW_HALF_WIDTH * aspect
        ax = self.ax
        ax.clear()
        ax.set_xlim(lo, hi)
        ax.set_ylim(z_lo, z_hi)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.fill_between(tx, tz, z_lo - 1.0, color="#8c7b6b", zorder=1)
        ax.plot(tx, tz, color="#4d4036", lw=1.5, zorder=2)
        for i in (3, 4, 5, 0, 1, 2):
            colour = TRIPOD_COLOURS[i // 3]
            stance = contacts[i] != 0
            pts = _zigzag(hips[i], feet[i])
            ax.plot(
                pts[:, 0],
                pts[:, 1],
                color=colour,
                lw=2.2 if stance else 1.4,
                ls="-" if stance else "--",
                alpha=1.0 if stance else 0.6,
                zorder=4 if i < 3 else 3,
            )
            ax.plot(*feet[i], "o", color=colour, ms=5 if stance else 3, mfc=colour if stance else "white", zorder=5)
        front, hind = int(np.argmax(d["r_h"])), int(np.argmin(d["r_h"]))
        ax.plot(
            [hips[front, 0], hips[hind, 0]],
            [hips[front, 1], hips[hind, 1]],
            color="#333333",
            lw=9,
            solid_capstyle="round",
            zorder=6,
        )
        ax.plot(body[0], body[1], "o", color="white", ms=4, mec="#333333", zorder=7)
        ax.text(
            0.02,
            0.97,
            f"t={d['time']:.2f} ẋ={body[3]:.3f}",
            transform=ax.transAxes,
            va="top",
            fontsize=max(6, min(10, self.width // 40)),
            family="monospace",
        )
        self.fig.canvas.draw()
        rgba = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return np.ascontiguousarray(rgba[: self.height, : self.width, :3], dtype=np.uint8)
