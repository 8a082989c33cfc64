"""The paper's result figures: Figure 5 (many policies side by side) and Figure 6 (one trial's trajectory)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from odor_marl.config import SearchConfig  # noqa: E402
from odor_marl.evaluation import Trials  # noqa: E402
from odor_marl.io import atomic_path  # noqa: E402
from odor_marl.plume.recorded import RecordedPlume  # noqa: E402
from odor_marl.plume.render import draw_plume  # noqa: E402
from odor_marl.rendering import draw_robots, save_video  # noqa: E402


def plot_comparison(results: dict[str, dict], raw: dict[str, Trials], path: str | Path) -> Path:
    """Figure 5: (A) success rate with Wilson 95 % intervals, (B) steps and (C) distance overhead of the
    successful trials as box plots, one column per policy."""
    names = list(results)
    fig, axes = plt.subplots(3, 1, figsize=(max(6, 0.6 * len(names) + 2), 8), sharex=True)
    x = np.arange(len(names))
    rate = np.array([results[n]["success_rate"] for n in names])
    ci = np.array([results[n]["success_ci"] for n in names])
    axes[0].bar(x, 100 * rate, color="tab:blue", alpha=0.7)
    axes[0].errorbar(x, 100 * rate, yerr=100 * np.abs(ci.T - rate), fmt="none", ecolor="black", capsize=3)
    axes[0].set_ylabel("success rate (%)")
    axes[0].set_ylim(0, 100)
    for ax, key, label in ((axes[1], "steps", "search steps"), (axes[2], "overhead", "distance overhead")):
        data = []
        for n in names:
            t = raw[n]
            ok = t.success
            values = t.steps[ok, 0] if key == "steps" else t.path[ok, 0] / t.straight[ok, 0]
            data.append(values if values.size else [np.nan])
        ax.boxplot(data, positions=x, widths=0.6, showfliers=True)
        ax.set_ylabel(label)
    axes[2].set_xticks(x, names, rotation=45, ha="right")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return Path(path)


def _trial_figure(plume: RecordedPlume, trials: Trials, config: SearchConfig, trial: int, step: int) -> Figure:
    fig = Figure(figsize=(9, 5), dpi=90)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    plume.reset(seed=plume.seeds)
    if step:
        plume.advance(step * config.step_duration)
    draw_plume(ax, plume, trial, config=config.plume, resolution=0.1, success_radius=config.success_radius)
    running = np.full(trials.status.shape[1], step < trials.steps[trial].max())
    draw_robots(ax, trials.trajectory[: step + 1, trial], active=running)
    ax.set_title(f"trial {trial} (seed {trials.seeds[trial]}), step {step}")
    return fig


def plot_trajectory(plume: RecordedPlume, trials: Trials, config: SearchConfig, trial: int, path: str | Path) -> Path:
    """Figure 6: one trial's trajectory over the plume at its last step (needs trials run with record=True)."""
    if trials.trajectory is None:
        raise ValueError("plot_trajectory needs trials run with record=True")
    fig = _trial_figure(plume, trials, config, trial, int(trials.steps[trial].max()))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, bbox_inches="tight")
    return Path(path)


def trial_video(plume: RecordedPlume, trials: Trials, config: SearchConfig, trial: int, path: str | Path) -> Path:
    """The same trial step by step, as a GIF or MP4."""
    frames = []
    for step in range(int(trials.steps[trial].max()) + 1):
        fig = _trial_figure(plume, trials, config, trial, step)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    return save_video(frames, path)
