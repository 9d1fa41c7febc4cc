"""``hexrun render``: episodes to a GIF, MP4 or PNG, one env or a task's gaits side by side."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from hexrun_gym.cli import Runner, command, env_id, output_file, pixels, positive_float, positive_int, seed_int
from hexrun_gym.eval.tasks import TASKS
from hexrun_gym.optional import require


def frame_size(text: str) -> tuple[int, int]:
    """WxH in pixels, each side a :func:`pixels`."""
    w, sep, h = text.lower().partition("x")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WxH, e.g. 480x240")
    return pixels(w), pixels(h)


@command(
    "render",
    help="render episodes to a GIF or MP4: one env, or the paper gait, the best open-loop gait and a trained policy "
    "side by side (--compare TASK); --bench: frames/s",
)
def _render(p: argparse.ArgumentParser) -> Runner:
    p.add_argument(
        "--out",
        type=output_file(".gif", ".mp4", ".png"),
        help="output .gif or .mp4 (or .png: --frames frames side by side)",
    )
    p.add_argument(
        "--frames", type=positive_int, default=5, help="with a .png: frames equally spaced in time (default 5)"
    )
    p.add_argument(
        "--compare",
        choices=list(TASKS),
        help="the paper gait, the best open-loop gait and the trained policy of the task on the same seed, stacked "
        "(those that exist)",
    )
    p.add_argument(
        "--env", type=env_id, default="HexRunTerrain-v2", help="env id without --compare (default HexRunTerrain-v2)"
    )
    p.add_argument(
        "--decision",
        choices=["fixed", "half_stride", "touchdown"],
        default="half_stride",
        help="without --compare (default half_stride)",
    )
    p.add_argument("--open-loop", metavar="JSON", help="an open-loop result (a constant action) to run instead")
    p.add_argument("--seed", type=seed_int, default=0)
    p.add_argument("--time", type=positive_float, default=12.0, help="simulated time to show (default 12)")
    p.add_argument("--fps", type=positive_float, help="frames per simulated time unit = video frames/s (default 25)")
    p.add_argument("--size", type=frame_size, help="WxH of each panel (default 480x480, 480x240 with --compare)")
    p.add_argument("--bench", action="store_true", help="print frames/s of the Rust rasterizer and matplotlib")
    p.add_argument("--no-matplotlib", action="store_true", help="--bench without the matplotlib reference")

    def run(args: argparse.Namespace) -> int:
        return render_command(args)

    return run


def check_render_size(args: Any, rows: int, width: int, height: int) -> None:
    """ValueError before any frame is drawn if the video (``--time`` × ``--fps`` frames of
    ``rows`` panels) or the .png strip (``--frames`` frames side by side) would take more than
    the renderer's limit of one call (``_hexrun.MAX_FRAMES_BYTES``)."""
    from hexrun_gym import _hexrun

    limit = _hexrun.MAX_FRAMES_BYTES
    frame = rows * width * height * 3
    n_video = math.floor(args.time * args.fps + 1e-9) + 1
    if n_video * frame > limit:
        raise ValueError(
            f"--time {args.time:g} x --fps {args.fps:g} is {n_video} frames of {rows} x {width}x{height} pixels "
            f"({n_video * frame / 1e9:.3g} GB): at most {limit / 1e9:.3g} GB ({limit // frame} frames at this size)"
        )
    if str(args.out).lower().endswith(".png") and args.frames * frame > limit:
        raise ValueError(
            f"--frames {args.frames}: {args.frames} frames of {rows} x {width}x{height} pixels side by side are "
            f"{args.frames * frame / 1e9:.3g} GB: at most {limit // frame} frames at this size"
        )


def render_command(args: Any) -> int:
    """``hexrun render`` (its flags are in ``hexrun_gym.cli``; ``args.size`` is (W, H) or None,
    ``args.fps`` None is the envs' default, 25)."""
    from hexrun_gym.envs.rendering import DEFAULT_RENDER_FPS, bench, side_by_side, write_video
    from hexrun_gym.envs.rendering import Runner as Row
    from hexrun_gym.eval.videos import open_loop_runner, standard_runners

    if args.fps is None:
        args.fps = DEFAULT_RENDER_FPS
    if args.bench:
        w, h = args.size or (480, 480)
        res = bench(width=w, height=h, matplotlib=not args.no_matplotlib)
        for k, v in res.items():
            print(f"{k:>22}: {v:8.0f} frames/s at {w}x{h} (median of 5, one thread)")
        return 0
    if not args.out:
        raise ValueError("--out is needed (a .gif, .mp4 or .png), or --bench")
    w, h = args.size or (480, 240 if args.compare else 480)
    notes: list[str] = []
    if args.compare:
        runners = standard_runners(args.compare, args.open_loop, notes=notes)
    else:
        # The paper gait from its exact periodic orbit (no reset noise).
        env_kwargs: dict[str, Any] = {"decision": args.decision, "reset_noise_scale": 0.0}
        runners = [open_loop_runner(args.open_loop) if args.open_loop else Row("paper gait", args.env, env_kwargs)]
    check_render_size(args, len(runners), w, h)
    frames = side_by_side(runners, args.seed, args.time, args.fps, w, h)
    if str(args.out).lower().endswith(".png"):
        iio = require("imageio.v3", "hexrun render --out FILE.png")

        picks = np.linspace(0, len(frames) - 1, max(1, args.frames)).round().astype(int)
        path = Path(args.out)
        path.parent.mkdir(parents=True, exist_ok=True)
        iio.imwrite(path, np.concatenate([frames[k] for k in picks], axis=1))
        print(
            f"wrote {len(picks)} frames at t = {', '.join(f'{k / args.fps:g}' for k in picks)} side by side to {path}"
        )
        return 0
    path = write_video(frames, args.out, args.fps)
    for n in notes:
        print("note:", n)
    rows = ", ".join(r.label for r in runners)
    print(
        f"wrote {len(frames)} frames ({rows}; {len(frames) / args.fps:.2f} s at {args.fps:g} frames/s) "
        f"to {path} ({path.stat().st_size / 1e6:.2f} MB)"
    )
    return 0
