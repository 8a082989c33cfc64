"""``odor-marl train``: a DDPG run with its files: resolved config, per-episode checkpoint (so Ctrl-C loses at
most the episode in progress and ``--resume`` continues exactly), actor snapshots, the reward curve as
CSV and a Figure-4-like PNG, optional TensorBoard scalars."""

from __future__ import annotations

import csv
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from mcofis.ddpg import DDPGConfig, Trainer
from mcofis.model import MCOTSK, MCOTSKConfig, save_actor
from odor_marl.config import SearchConfig
from odor_marl.io import atomic_path, write_json


def initial_actor(path: str | None) -> MCOTSK:
    """A saved (behaviour-cloned) actor, or for the RL-only arm the authors' grid initialisation."""
    if path:
        return MCOTSK.load(path)
    actor = MCOTSK(MCOTSKConfig())
    actor.init_grid()
    return actor


def run_training(out: str | Path, search: SearchConfig, config: DDPGConfig, actor_path: str | None,
                 sharing: str = "shared", resume: bool = False, tensorboard: bool = False) -> Trainer:  # fmt: skip
    out = Path(out)
    resolved = {"search": search.to_dict(), "ddpg": asdict(config), "actor": actor_path, "sharing": sharing}
    resolved = json.loads(json.dumps(resolved))
    checkpoint = out / "checkpoint.pt"
    torch.manual_seed(config.seed)  # the initial actor of an RL-only run
    trainer = Trainer(initial_actor(actor_path), search, config, sharing)
    if resume:
        if not checkpoint.exists():
            raise ValueError(f"--resume: no checkpoint in {out}")
        saved = json.loads((out / "config.json").read_text())
        if saved != resolved:
            raise ValueError(f"--resume: {out}/config.json differs from this run's config; use another --out")
        trainer.load_state_dict(torch.load(checkpoint, weights_only=False))
    else:
        write_json(out / "config.json", resolved)
    writer = None
    if tensorboard:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            raise ValueError("--tensorboard needs the tensorboard package: pip install tensorboard") from None
        writer = SummaryWriter(str(out / "tensorboard"))
    bar = tqdm(total=config.episodes, initial=trainer.episode, desc="episodes")
    while trainer.episode < config.episodes:
        reward = trainer.run_episode()
        with atomic_path(checkpoint) as tmp:
            torch.save(trainer.state_dict(), tmp)
        if trainer.episode in trainer.snapshots:
            for i, state in enumerate(trainer.snapshots[trainer.episode]):
                _save_snapshot(trainer, state, out / "snapshots" / _snapshot_name(trainer.episode, i, sharing))
        if writer is not None:
            writer.add_scalar("episode_reward", reward, trainer.episode)
        bar.update()
        bar.set_postfix(reward=f"{reward:.1f}")
    bar.close()
    for i, state in enumerate(trainer.snapshots[0]):
        _save_snapshot(trainer, state, out / "snapshots" / _snapshot_name(0, i, sharing))
    write_rewards(out, trainer.history["episode_reward"])
    return trainer


def _snapshot_name(episode: int, robot: int, sharing: str) -> str:
    return f"actor_ep{episode:04d}.pt" if sharing == "shared" else f"actor_ep{episode:04d}_robot{robot}.pt"


def _save_snapshot(trainer: Trainer, state: dict, path: Path) -> None:
    save_actor(path, trainer.actors[0].config, state)  # draws no random number: resumed runs stay exact


def write_rewards(out: Path, rewards: list[float], window: int = 20) -> None:
    """``rewards.csv`` (episode, reward, mean of the last ``window``) and ``fig4_rewards.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = np.asarray(rewards)
    running = np.array([r[max(0, k - window + 1) : k + 1].mean() for k in range(len(r))])
    with atomic_path(out / "rewards.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["episode", "reward", f"mean_last_{window}"])
        w.writerows([k + 1, f"{a:.4f}", f"{b:.4f}"] for k, (a, b) in enumerate(zip(r, running, strict=True)))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(np.arange(1, len(r) + 1), r, alpha=0.3, label="episode")
    blocks = len(r) // window
    if blocks:
        ax.plot((np.arange(blocks) + 1) * window, r[: blocks * window].reshape(blocks, window).mean(1), "o-",
                label=f"mean of each {window} episodes")  # fmt: skip
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    ax.legend()
    fig.tight_layout()
    with atomic_path(out / "fig4_rewards.png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
