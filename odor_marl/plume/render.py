"""Pictures of a plume world: a Figure-2-like snapshot and an animated GIF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm
from matplotlib.patches import Circle
from tqdm.auto import tqdm

from odor_marl.io import atomic_path
from odor_marl.plotting import new_figure, save_figure
from odor_marl.plume.config import PlumeConfig
from odor_marl.plume.filament import FilamentPlume
from odor_marl.plume.protocol import PlumeModel

#: Readings below this are drawn blank (the sensor-scale field spans many decades).
_FLOOR = 1e-2


def draw_plume(
    ax: Axes,
    plume: PlumeModel,
    world: int = 0,
    config: PlumeConfig | None = None,
    resolution: float = 0.1,
    success_radius: float = 2.0,
    offset: tuple[float, float] = (0.0, 0.0),
) -> dict:
    """Draw one world on ``ax``: readings (log colour), wind arrows, sources with their success circle.

    ``config`` gives the area (default: ``plume.config``); ``offset`` d (m) moves the plume, a point r of the area
    showing the plume at r - d (a search world's drawn source, ``SearchConfig.source_region``). Returns the
    artists (``image``, ``quiver``) and the grid (``xs``, ``ys``, of the area) so an animation can update them.
    """
    dx, dy = offset
    cfg = config if config is not None else plume.config
    xs = np.arange(cfg.x_min, cfg.x_max + 1e-9, resolution)
    ys = np.arange(cfg.y_min, cfg.y_max + 1e-9, resolution)
    image = ax.imshow(
        reading_field(plume, xs - dx, ys - dy, world),
        origin="lower",
        extent=(cfg.x_min, cfg.x_max, cfg.y_min, cfg.y_max),
        cmap="Reds",
        norm=LogNorm(vmin=_FLOOR, vmax=30.0),
        interpolation="nearest",
    )
    gx = np.linspace(cfg.x_min, cfg.x_max, cfg.wind_grid[0])
    gy = np.linspace(cfg.y_min, cfg.y_max, cfg.wind_grid[1])
    mx, my = np.meshgrid(gx, gy, indexing="ij")
    vel = wind_field(plume, mx - dx, my - dy, world)
    quiver = ax.quiver(mx, my, vel[..., 0], vel[..., 1], angles="xy", scale_units="xy", scale=1.0, width=0.002)
    for k, (sx, sy) in enumerate(plume.source_positions + np.asarray(offset)):
        ax.add_patch(Circle((sx, sy), success_radius, facecolor="gold", alpha=0.25, zorder=2))
        ax.add_patch(Circle((sx, sy), success_radius, fill=False, edgecolor="goldenrod", zorder=2))
        ax.plot(sx, sy, marker="*", color="black", markersize=12, zorder=3, label="source" if k == 0 else None)
    ax.set_xlim(cfg.x_min, cfg.x_max)
    ax.set_ylim(cfg.y_min, cfg.y_max)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return {"image": image, "quiver": quiver, "xs": xs, "ys": ys, "wind_xy": (mx, my)}


def reading_field(plume: PlumeModel, xs: np.ndarray, ys: np.ndarray, world: int = 0) -> np.ndarray:
    """Sensor readings of one world on the grid ys x xs (floored at the colour scale's minimum)."""
    if hasattr(plume, "concentration_grid"):  # FilamentPlume: fast separable evaluation
        field = plume.concentration_grid(xs, ys, world)
    else:
        gx, gy = np.meshgrid(xs, ys)
        points = np.zeros((plume.batch_size, gx.size, 2))
        points[world] = np.stack([gx.ravel(), gy.ravel()], -1)
        field = plume.concentration_at(points)[world].reshape(gx.shape)
    return np.maximum(field * plume.sensor_scale, _FLOOR)


def wind_field(plume: PlumeModel, mx: np.ndarray, my: np.ndarray, world: int = 0) -> np.ndarray:
    """Wind (..., 2) of one world at the points mx, my."""
    points = np.zeros((plume.batch_size, mx.size, 2))
    points[world] = np.stack([mx.ravel(), my.ravel()], -1)
    return plume.wind_at(points)[world].reshape(*mx.shape, 2)


def save_snapshot(plume: FilamentPlume, path: str | Path, world: int = 0) -> Path:
    """Write a Figure-2-like PNG of the current state of one world."""
    fig, ax = new_figure(figsize=(10, 5.4), dpi=110)
    artists = draw_plume(ax, plume, world)
    fig.colorbar(artists["image"], ax=ax, label="sensor reading", shrink=0.8)
    ax.set_title(f"Filament plume at t = {_time(plume, world):.1f} s ({plume.n_live[world]} puffs)")
    return save_figure(fig, path)


def save_animation(
    plume: FilamentPlume, path: str | Path, seconds: float, frame_dt: float = 0.4, world: int = 0
) -> Path:
    """Advance ``plume`` for ``seconds`` and write an animated GIF with one frame every ``frame_dt`` s
    (a multiple of the plume's ``puff_dt``), played at 4x real time."""
    fig, ax = new_figure(figsize=(8, 4.4), dpi=80)
    artists = draw_plume(ax, plume, world)
    title = ax.set_title("")

    def frame(_: int) -> list:
        plume.advance(frame_dt)
        artists["image"].set_data(reading_field(plume, artists["xs"], artists["ys"], world))
        vel = wind_field(plume, *artists["wind_xy"], world)
        artists["quiver"].set_UVC(vel[..., 0].ravel(), vel[..., 1].ravel())
        title.set_text(f"t = {_time(plume, world):.1f} s")
        return [artists["image"], artists["quiver"], title]

    n_frames = round(seconds / frame_dt)
    anim = FuncAnimation(fig, frame, frames=n_frames, blit=False)
    with atomic_path(path) as tmp, tqdm(total=n_frames, desc="GIF frames", disable=None, leave=False) as bar:
        anim.save(tmp, writer=PillowWriter(fps=4 / frame_dt), progress_callback=lambda i, n: bar.update())
    return Path(path)


def _time(plume: PlumeModel, world: int) -> float:
    """Seconds since world ``world``'s reset (plumes keep one clock or one per world)."""
    return float(np.broadcast_to(plume.time, (plume.batch_size,))[world])
