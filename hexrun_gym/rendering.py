"""Side-view drawing of the hexapod with matplotlib: body, six legs coloured by tripod (springs
drawn as zigzags, stance legs solid, swing legs dashed), ground and terrain, with the camera
following the body. Headless by default (Agg canvas → uint8 H×W×3); ``human=True`` shows a window
when a display exists and draws off-screen otherwise.

Imported only when an env renders, so the envs work without matplotlib.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Colours of the left tripod (LF, RM, LH) and the right tripod (RF, LM, RH).
TRIPOD_COLOURS = ("#1f77b4", "#ff7f0e")
#: Half width of the view around the body (h0).
VIEW_HALF_WIDTH = 1.7

RenderData = Callable[..., dict[str, Any]]


def _has_display() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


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


class Renderer:
    """Draws frames of one hexapod. ``draw(render_data)`` takes a function
    ``(x_min, x_max, samples) -> dict`` (the compiled env's ``render_data``)."""

    def __init__(self, width: int = 480, height: int = 480, *, human: bool = False) -> None:
        self.width = int(width)
        self.height = int(height)
        self._window = human and _has_display()
        dpi = 100
        if self._window:
            import matplotlib.pyplot as plt

            self._plt: Any = plt
            self.fig = plt.figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
            plt.ion()
            plt.show(block=False)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi)
            FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))

    def draw(self, render_data: RenderData, fps: float = 20.0) -> NDArray[np.uint8]:
        """Draws the current state and returns the frame (height, width, 3) uint8."""
        aspect = self.height / self.width
        # The camera follows the body horizontally; the ground level under it sets the height.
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
        ax.set_facecolor("white")
        ax.fill_between(tx, tz, z_lo - 1.0, step=None, color="#8c7b6b", zorder=1)
        ax.plot(tx, tz, color="#4d4036", lw=1.5, zorder=2)
        for x in np.arange(np.floor(lo), np.ceil(hi) + 1.0):
            ax.plot([x, x], [z_lo, z_lo + 0.05], color="#999999", lw=0.8, zorder=2)
        # Legs: right tripod first (behind), then the left.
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
        # Body: the segment between the outermost hips, drawn thick.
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
        if self._window:
            self.fig.canvas.flush_events()
            self._plt.pause(max(1e-3, 1.0 / fps))
        rgba = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        frame = np.ascontiguousarray(rgba[: self.height, : self.width, :3], dtype=np.uint8)
        if frame.shape != (self.height, self.width, 3):
            out = np.full((self.height, self.width, 3), 255, np.uint8)
            out[: frame.shape[0], : frame.shape[1]] = frame
            frame = out
        return frame

    def close(self) -> None:
        if self._window:
            self._plt.close(self.fig)
