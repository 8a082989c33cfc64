"""Frames of a search episode (plume, wind, sources, robots with headings and trajectories) and video files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from odor_marl.io import atomic_path
from odor_marl.plotting import ROBOT_COLOURS, new_figure, to_image
from odor_marl.plume.render import draw_plume
from odor_marl.world.core import SearchCore


def render_frame(core: SearchCore, trajectory: np.ndarray | None = None, world: int = 0, dpi: int = 80) -> np.ndarray:
    """One H x W x 3 uint8 frame of world ``world``; ``trajectory`` (T, N, 2) are the positions so far."""
    cfg = core.config
    fig, ax = new_figure(figsize=(8, 4.6), dpi=dpi)
    draw_plume(ax, core.plume, world, config=cfg.plume, resolution=0.2, success_radius=cfg.success_radius,
               offset=tuple(core.offset[world]))  # fmt: skip
    if trajectory is None:
        trajectory = core.pos[world][None]
    draw_robots(ax, trajectory, core.heading[world], core.active[world])
    found = int((core.found_by[world] >= 0).sum())
    ax.set_title(f"step {core.t[world]}/{cfg.max_steps}   sources found {found}/{len(core.sources)}")
    return to_image(fig)


def draw_robots(
    ax, trajectory: np.ndarray, heading: np.ndarray | None = None, active: np.ndarray | None = None
) -> None:
    """Trajectories (T, N, 2) with the current position (last row): a dot while running, a cross when
    finished, and an arrow along ``heading`` (N,) when given."""
    for n in range(trajectory.shape[1]):
        colour = ROBOT_COLOURS[n % len(ROBOT_COLOURS)]
        if len(trajectory) > 1:
            ax.plot(trajectory[:, n, 0], trajectory[:, n, 1], color=colour, linewidth=1.2)
        x, y = trajectory[-1, n]
        ax.plot(x, y, marker="o" if active is None or active[n] else "x", color=colour, markersize=6, zorder=4)
        if heading is not None:
            h = heading[n]
            ax.arrow(x, y, 1.2 * np.cos(h), 1.2 * np.sin(h), color=colour, width=0.12, zorder=4,
                     length_includes_head=True)  # fmt: skip


def show_frame(frame: np.ndarray, figure=None):
    """Show a frame in a window (``render_mode="human"``); returns the figure to reuse."""
    import matplotlib.pyplot as plt

    if figure is None:
        figure = plt.figure(figsize=(frame.shape[1] / 80, frame.shape[0] / 80), dpi=80)
        figure.add_axes((0, 0, 1, 1)).set_axis_off()
    ax = figure.axes[0]
    ax.clear()
    ax.set_axis_off()
    ax.imshow(frame)
    plt.pause(0.001)
    return figure


def save_video(frames: list[np.ndarray], path: str | Path, fps: float = 4.0) -> Path:
    """Write frames to a GIF (Pillow) or, for ``.mp4``, an MP4 (needs the ``video`` extra: imageio-ffmpeg).

    Written to a temporary file first, then renamed.
    """
    path = Path(path)
    if not frames:
        raise ValueError("no frames to write")
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"video path must end in .gif or .mp4, got {path.name}")
    with atomic_path(path) as tmp:
        if suffix == ".gif":
            from PIL import Image

            images = [Image.fromarray(f) for f in frames]
            images[0].save(tmp, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
        else:
            try:
                import imageio.v3 as iio
            except ImportError:
                raise ValueError("writing .mp4 needs the video extra: pip install 'odor-marl[video]'") from None
            iio.imwrite(tmp, np.stack(frames), fps=fps, codec="libx264", macro_block_size=8)
    return path
