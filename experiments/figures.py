"""The paper's result figures: Figure 3 (behaviour-cloning loss), Figure 4 (training rewards), Figure 5
(many policies side by side), Figure 6 (one trial's trajectory, as a PNG or a video), and an actor's
membership functions. Styling comes from ``odor_marl.plotting``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from mcofis.model import MCOTSK
from mcofis.rules import rule_table
from odor_marl.envs.rendering import draw_robots, save_video
from odor_marl.evaluation.monte_carlo import Trials
from odor_marl.plotting import MODEL_COLOURS, new_figure, save_figure, to_image
from odor_marl.plume.protocol import PlumeModel
from odor_marl.plume.render import draw_plume
from odor_marl.world.actions import LEVY_BOUNDS, LEVY_NAMES
from odor_marl.world.config import SearchConfig
from odor_marl.world.sources import source_offsets


def plot_losses(history: dict[str, list[float]], path: str | Path) -> Path:
    """Figure 3: training and validation MSE per epoch (log scale)."""
    fig, ax = new_figure()
    ax.semilogy(history["train"], label="training")
    ax.semilogy(history["validation"], label="validation")
    best = int(np.argmin(history["validation"]))
    ax.axvline(best, color="grey", linestyle=":", label=f"best epoch {best}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE")
    ax.legend()
    return save_figure(fig, path)


def plot_rewards(rewards: np.ndarray, path: str | Path, window: int = 20) -> Path:
    """Figure 4: the reward of every training episode and the mean of each block of ``window``."""
    r = np.asarray(rewards)
    fig, ax = new_figure()
    ax.plot(np.arange(1, len(r) + 1), r, alpha=0.3, label="episode")
    blocks = len(r) // window
    if blocks:
        ax.plot((np.arange(blocks) + 1) * window, r[: blocks * window].reshape(blocks, window).mean(1), "o-",
                label=f"mean of each {window} episodes")  # fmt: skip
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    ax.legend()
    return save_figure(fig, path)


def plot_comparison(results: dict[str, dict], raw: dict[str, Trials], path: str | Path) -> Path:
    """Figure 5: (A) success rate (every source found) with Wilson 95 % intervals, (B) steps to the last
    source and (C) distance overhead of the successful trials as box plots, one column per policy."""
    names = list(results)
    fig, axes = new_figure(3, 1, figsize=(max(6, 0.6 * len(names) + 2), 8), dpi=110, sharex=True)
    x = np.arange(len(names))
    rate = np.array([results[n]["success_rate"] for n in names])
    ci = np.array([results[n]["success_ci"] for n in names])
    axes[0].bar(x, 100 * rate, color="tab:blue", alpha=0.7)
    axes[0].errorbar(x, 100 * rate, yerr=100 * np.abs(ci.T - rate), fmt="none", ecolor="black", capsize=3)
    axes[0].set_ylabel("success rate (%)")
    axes[0].set_ylim(0, 100)
    for ax, key, label in ((axes[1], "finish_steps", "search steps"), (axes[2], "overhead", "distance overhead")):
        data = []
        for n in names:
            values = getattr(raw[n], key)[raw[n].success]
            data.append(values if values.size else [np.nan])
        ax.boxplot(data, positions=x, widths=0.6, showfliers=True)
        ax.set_ylabel(label)
    axes[2].set_xticks(x, names, rotation=45, ha="right")
    fig.tight_layout()
    return save_figure(fig, path, bbox_inches=None)


def _trial_frame(plume: PlumeModel, trials: Trials, config: SearchConfig, trial: int, step: int, title: str):
    fig, ax = new_figure(figsize=(9, 5), dpi=90)
    plume.reset(seed=trials.seeds + config.seed_offset)
    if step:
        plume.advance(step * config.step_duration)
    offset = source_offsets(config, trials.seeds[trial : trial + 1])[0]  # the drawn source's (source_region)
    draw_plume(ax, plume, trial, config=config.plume, resolution=0.1, success_radius=config.success_radius,
               offset=tuple(offset))  # fmt: skip
    running = step < trials.steps[trial]
    draw_robots(ax, trials.trajectory[: step + 1, trial], active=running)
    ax.set_title(f"{title}: trial {trial} (seed {trials.seeds[trial]}), step {step}")
    return fig


def plot_trajectory(plume: PlumeModel, trials: Trials, config: SearchConfig, trial: int, path: str | Path,
                    title: str = "") -> Path:  # fmt: skip
    """Figure 6: one trial's trajectories over the plume at its last step (trials run with record=True);
    ``title`` names the model."""
    if trials.trajectory is None:
        raise ValueError("plot_trajectory needs trials run with record=True")
    return save_figure(_trial_frame(plume, trials, config, trial, int(trials.steps[trial].max()), title), path)


def trial_video(plume: PlumeModel, trials: Trials, config: SearchConfig, trial: int, path: str | Path,
                title: str = "") -> Path:  # fmt: skip
    """The same trial step by step, as a GIF or MP4."""
    steps = range(int(trials.steps[trial].max()) + 1)
    frames = [to_image(_trial_frame(plume, trials, config, trial, step, title))
              for step in tqdm(steps, desc="video frames", disable=None, leave=False)]  # fmt: skip
    return save_video(frames, path)


def plot_memberships(actor: MCOTSK, path: str | Path, ranges: tuple[tuple[float, float], ...] | None = None) -> Path:
    """One panel per input with every rule's Gaussian membership function in raw units."""
    cfg = actor.config
    table = rule_table(actor)
    fig, axes = new_figure(1, cfg.n_inputs, figsize=(5 * cfg.n_inputs, 3.5), squeeze=False)
    for m, name in enumerate(cfg.input_names):
        c = np.array([r["centre"][name] for r in table])
        w = np.array([r["width"][name] for r in table])
        lo, hi = ranges[m] if ranges else (float((c - 3 * w).min()), float((c + 3 * w).max()))
        x = np.linspace(lo, hi, 400)
        ax = axes[0, m]
        for n in range(cfg.n_rules):
            ax.plot(x, np.exp(-((x - c[n]) ** 2) / (2 * w[n] ** 2)), label=f"R{n}")
        ax.set_xlabel(name)
        ax.set_ylabel("membership")
    axes[0, -1].legend(fontsize=7, ncol=2)
    return save_figure(fig, path)


def plot_sensitivity(rows: list[dict], policies: list[str], path: str | Path) -> Path:
    """Success against the wind-direction std of the noise-gain cells: one line per controller and start box
    (solid: the rectangle, dashed: the wide box)."""
    fig, ax = new_figure(figsize=(7, 4.2))
    colours = {"teacher": "tab:orange", "upwind": "tab:grey", "straight": "black", "surge_cast": "tab:green",
               "clone": "tab:blue"}  # fmt: skip
    for box, style in (("rectangle", "-"), ("wide box", "--")):
        sweep = [r for r in rows if r["cell"].startswith(f"{box}, gain") and r["cell"].count(",") == 1]
        sweep.sort(key=lambda r: r["wind_dir_std_deg"])
        x = [r["wind_dir_std_deg"] for r in sweep]
        for p in policies:
            ax.plot(x, [100 * r[p] for r in sweep], style, marker="o", color=colours.get(p), label=f"{p}, {box}")
    ax.axhline(85, color="black", linewidth=0.8, linestyle=":", label="the paper's teacher (~85 %)")
    ax.set_xlabel("wind-direction std (deg)")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, ncol=2)
    return save_figure(fig, path)


def plot_learning_curve(curve: dict, path: str | Path, world: str = "") -> Path:
    """Success of the supervised + RL snapshots over the training episodes: the mean over seeds with its 95 %
    t-band and each seed thin; the teacher, Upwind, Straight and RL only (final) as horizontal lines."""
    fig, ax = new_figure(figsize=(7, 4))
    eps = np.array(curve["episodes"])
    mean = 100 * np.array(curve["mean"])
    for seed_curve in curve["per_seed"]:
        ax.plot(eps, 100 * np.array(seed_curve), color=MODEL_COLOURS["supervised"], alpha=0.25, linewidth=0.8)
    ax.plot(eps, mean, "o-", color=MODEL_COLOURS["supervised"], label="supervised + RL (mean over seeds)")
    if curve["ci_half"][0] is not None:
        half = 100 * np.array(curve["ci_half"])
        ax.fill_between(eps, mean - half, mean + half, color=MODEL_COLOURS["supervised"], alpha=0.2, label="95 % band")
    lines = (("teacher", MODEL_COLOURS["teacher"], "--"), ("Upwind", MODEL_COLOURS["null"], "--"),
             ("Straight", MODEL_COLOURS["null"], ":"), ("RL only", MODEL_COLOURS["rl_only"], "--"))  # fmt: skip
    for name, colour, style in lines:
        ax.axhline(100 * curve["references"][name], color=colour, linestyle=style, label=name)
    ax.set_xlabel("RL episodes")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title(f"Learning curve{f' ({world})' if world else ''}")
    ax.legend(fontsize=7, loc="lower right")
    return save_figure(fig, path)


def plot_diagnostics(histories: dict[int, dict], path: str | Path, title: str = "", window: int = 200) -> Path:
    """Why a DDPG run drifts, per seed: the critic's TD loss and its Q estimate per learning step (running
    means over ``window`` steps) and the actor's mean noise-free (mu, alpha, beta) per episode, all against
    the training episode. ``histories``: seed -> a ``Trainer.history``."""
    fig, axes = new_figure(2, 3, figsize=(13, 6.5))
    colours = [f"C{k}" for k in range(10)]
    for k, (seed, h) in enumerate(sorted(histories.items())):
        colour = colours[k % len(colours)]
        episodes = np.arange(1, len(h["action_mean"]) + 1) * len(h["episode_reward"]) / max(len(h["action_mean"]), 1)
        for ax, key in zip(axes[0, :2], ("critic_loss", "q"), strict=True):
            y = np.asarray(h[key], dtype=float)
            if len(y) >= window:
                y = np.convolve(y, np.ones(window) / window, mode="valid")
            ax.plot(np.linspace(0, episodes[-1], len(y)), y, color=colour, linewidth=0.9, label=f"seed {seed}")
        r = np.asarray(h["episode_reward"], dtype=float)
        running = np.convolve(r, np.ones(20) / 20, mode="valid") if len(r) >= 20 else r
        axes[0, 2].plot(np.arange(len(r) - len(running) + 1, len(r) + 1), running, color=colour, linewidth=0.9)
        actions = np.asarray(h["action_mean"], dtype=float)
        for j, ax in enumerate(axes[1]):
            lo, hi = LEVY_BOUNDS[j]
            ax.plot(episodes, lo + (actions[:, j] + 1) / 2 * (hi - lo), color=colour, linewidth=0.9)
    labels = ("critic TD loss (running mean)", "Q estimate (running mean)", "episode reward (mean of 20)")
    for ax, label in zip(axes[0], labels, strict=True):
        ax.set_ylabel(label)
    axes[0, 0].set_yscale("log")
    axes[0, 0].legend(fontsize=7)
    for j, ax in enumerate(axes[1]):
        ax.set_ylabel(f"mean {LEVY_NAMES[j]} of the actor")
        ax.set_ylim(*LEVY_BOUNDS[j])
    for ax in axes.ravel():
        ax.set_xlabel("RL episodes")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def plot_ablations(curves: dict[str, dict], path: str | Path) -> Path:
    """The supervised + RL learning curve (mean over seeds) of every variant, with the null models' levels."""
    fig, ax = new_figure(figsize=(8, 4.5))
    for name, curve in curves.items():
        ax.plot(curve["episodes"], 100 * np.array(curve["mean"]), marker=".", label=name)
    for null, style in (("Upwind", "--"), ("Straight", ":")):
        level = np.mean([c["references"][null] for c in curves.values()])
        ax.axhline(100 * float(level), color=MODEL_COLOURS["null"], linestyle=style, label=null)
    ax.set_xlabel("RL episodes")
    ax.set_ylabel("success rate (%), mean over seeds")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, ncol=2, loc="lower right")
    return save_figure(fig, path)


def plot_multi(summary: dict, figure: str, label: str, path: str | Path) -> Path:
    """One panel per number of sources K: ``figure`` (mean over seeds, 95 % t-interval bars) against the
    number of robots N, one line per method."""
    ks, ns = summary["sources"], summary["robots"]
    fig, axes = new_figure(1, len(ks), figsize=(4.2 * len(ks), 3.8), squeeze=False, sharey=True)
    pct = "%" in label
    for ax, k in zip(axes[0], ks, strict=True):
        for method in summary["cells"][f"N{ns[0]}_K{k}"]:
            cells = [summary["cells"][f"N{n}_K{k}"][method][figure] for n in ns]
            mean = np.array([c["mean"] for c in cells]) * (100 if pct else 1)
            half = np.array([c["ci_half"] if c["ci_half"] is not None else 0.0 for c in cells]) * (100 if pct else 1)
            ax.errorbar(ns, mean, yerr=half, marker="o", capsize=3, label=method)
        ax.set_xscale("log", base=2)
        ax.set_xticks(ns, [str(n) for n in ns])
        ax.set_xlabel("robots N")
        ax.set_title(f"K = {k} source{'s' if k > 1 else ''}")
    axes[0, 0].set_ylabel(label)
    axes[0, -1].legend(fontsize=7)
    return save_figure(fig, path)
