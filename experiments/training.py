"""The files of training runs.

``save_supervised_run``: a behaviour-cloning run (``odor-marl bc``, the reproduction's supervised stage).
``run_training`` (``odor-marl train``): a reinforced run with its resolved config, a checkpoint after
every batch of episodes (so Ctrl-C loses at most the batch in progress and ``--resume`` continues
exactly), actor snapshots (written before the checkpoint that counts them), the reward curve and
learning diagnostics as CSV and a Figure-4-like PNG, optional TensorBoard scalars. ``run_trainings``:
several such runs, differing in seed and initial actor, trained in one process (``Trainer``)."""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from experiments.figures import plot_losses, plot_rewards
from mcofis.config import DDPGConfig, MCOTSKConfig, TrainConfig
from mcofis.model import MCOTSK, save_actor
from mcofis.trainer import Trainer
from odor_marl import numerics
from odor_marl.io import atomic_path, load_tensors, save_tensors, write_json
from odor_marl.world.config import SearchConfig


def save_supervised_run(folder: str | Path, actor: MCOTSK, history: dict, resolved: dict | None = None) -> Path:
    """``actor.pt``, ``loss.csv`` (per epoch), ``fig3_loss.png``, ``history.json`` and, given, ``config.json``."""
    folder = Path(folder)
    actor.save(folder / "actor.pt")
    with atomic_path(folder / "loss.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "train_mse", "validation_mse"])
        for e, (a, b) in enumerate(zip(history["train"], history["validation"], strict=True)):
            w.writerow([e, f"{a:.6g}", f"{b:.6g}"])
    plot_losses(history, folder / "fig3_loss.png")
    write_json(folder / "history.json", history)
    if resolved is not None:
        write_json(folder / "config.json", resolved)
    return folder


def initial_actor(path: str | Path | None, config: MCOTSKConfig | None = None) -> MCOTSK:
    """A saved (behaviour-cloned) actor, or for the RL-only arm the authors' grid initialisation."""
    if path:
        return MCOTSK.load(path)
    actor = MCOTSK(config or MCOTSKConfig())
    actor.init_grid()
    return actor


def method_file(method: str) -> str:
    """A method's name as a file name: ``"bc + ddpg (warm-up)"`` -> ``"bc___ddpg__warm_up"``."""
    return "".join(c if c.isalnum() else "_" for c in method).strip("_")


def snapshot_name(episode: int, robot: int, n_actors: int) -> str:
    """``actor_ep0020.pt`` for a shared actor, ``actor_ep0020_robot1.pt`` for one of several."""
    return f"actor_ep{episode:04d}.pt" if n_actors == 1 else f"actor_ep{episode:04d}_robot{robot}.pt"


CHECKPOINT_FILE, CHECKPOINT_VERSION = "odor-marl training checkpoint", 1


@dataclass(frozen=True)
class Run:
    """One reinforced run of ``run_trainings``: its folder, initial actor (a file, or None for the grid
    initialisation), loop settings (its seed) and the config tree written to its ``config.json``."""

    out: Path
    actor: str | Path | None
    train: TrainConfig
    resolved: dict | None = None


def run_training(out: str | Path, search: SearchConfig, actor_path: str | Path | None, ddpg: DDPGConfig,
                 train: TrainConfig, resume: bool = False, tensorboard: bool = False,
                 resolved: dict | None = None, overwrite: bool = False) -> Trainer:  # fmt: skip
    """Train into ``out``; ``resolved`` is the config tree written to ``config.json`` and checked on resume
    (where only ``train.episodes`` may grow: the run is extended). A folder that already holds a run is
    refused unless ``resume`` or ``overwrite`` (which deletes the old run's files first). One run of
    ``run_trainings``."""
    return run_trainings([Run(Path(out), actor_path, train, resolved)], search, ddpg, resume, tensorboard, overwrite)


def run_trainings(runs: list[Run], search: SearchConfig, ddpg: DDPGConfig, resume: bool = False,
                  tensorboard: bool = False, overwrite: bool = False,
                  vectorised: bool | None = None) -> Trainer:  # fmt: skip
    """Train runs that differ in their seed and initial actor in one process (``Trainer``; ``vectorised``
    as there), each into its folder as ``run_training`` does; they resume together."""
    resolveds = []
    for run in runs:
        resolved = run.resolved or {"search": search.to_dict(), "actor": str(run.actor)}
        resolveds.append(json.loads(json.dumps({**resolved, "numerics": numerics.record()})))
    actors = []
    for run in runs:
        torch.manual_seed(run.train.seed)  # the initial actor of an RL-only run
        actors.append(initial_actor(run.actor))
    trainer = Trainer(actors, search, ddpg, [run.train for run in runs], vectorised)
    if resume:
        states = [_checkpoint(run.out, resolved, run.train) for run, resolved in zip(runs, resolveds, strict=True)]
        trainer.load_run_state_dicts(states)
    else:
        for run in runs:
            _clear(run.out, overwrite)
    for run, resolved in zip(runs, resolveds, strict=True):
        write_json(run.out / "config.json", resolved)
    writers = [_tensorboard(run.out) if tensorboard else None for run in runs]
    episodes = runs[0].train.episodes
    bar = tqdm(total=episodes * len(runs), initial=trainer.episode * len(runs), desc="episodes", disable=None)
    for k, run in enumerate(runs):
        _save_snapshots(trainer, k, run.out, 0)
    while trainer.episode < episodes:
        rewards = trainer.run_episodes()
        for k, (run, resolved, writer) in enumerate(zip(runs, resolveds, writers, strict=True)):
            if trainer.episode in trainer.snapshots[k]:  # snapshots first: a checkpoint never counts a lost one
                _save_snapshots(trainer, k, run.out, trainer.episode)
            save_tensors(run.out / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION,
                         {"trainer": trainer.run_state_dict(k), "config": resolved})  # fmt: skip
            write_rewards(run.out, trainer.histories[k], figure=trainer.episode in trainer.snapshots[k],
                          stats=trainer.learner.EPISODE_STATS)  # fmt: skip
            if writer is not None:
                writer.add_scalar("episode_reward", float(rewards[k].mean()), trainer.episode)
        bar.update(rewards.size)
        bar.set_postfix(reward=f"{rewards.mean():.1f}")
    bar.close()
    for k, run in enumerate(runs):
        write_rewards(run.out, trainer.histories[k], stats=trainer.learner.EPISODE_STATS)
        final = trainer.snapshots[k][trainer.episode]
        for i, state in enumerate(final):  # the trained actor(s) under a name that needs no episode number
            save_actor(run.out / ("actor.pt" if len(final) == 1 else f"actor_robot{i}.pt"), actors[0].config, state)
    return trainer


def _clear(out: Path, overwrite: bool) -> None:
    """Refuse a folder holding a run unless ``overwrite``, which deletes that run's files."""
    if (out / "checkpoint.pt").exists() or (out / "snapshots").exists():
        if not overwrite:
            raise ValueError(f"{out} already holds a training run: add --resume to go on, or --overwrite")
        for old in (out / "checkpoint.pt", out / "rewards.csv", out / "learning.csv", out / "fig4_rewards.png"):
            old.unlink(missing_ok=True)
        shutil.rmtree(out / "snapshots", ignore_errors=True)


def _checkpoint(out: Path, resolved: dict, train: TrainConfig) -> dict:
    """The trainer state in the checkpoint of the run in ``out`` if it was made with the same settings."""
    checkpoint = out / "checkpoint.pt"
    if not checkpoint.exists():
        raise ValueError(f"--resume: no checkpoint in {out}")
    saved = _newer_defaults(json.loads((out / "config.json").read_text()))
    changed = differences(saved, resolved, ignore={"train.episodes"})
    if changed:
        raise ValueError(f"--resume: {out} was trained with other settings ({'; '.join(changed[:5])}); use another "
                         "--out, or --overwrite to start afresh")  # fmt: skip
    payload = load_tensors(checkpoint, CHECKPOINT_FILE, CHECKPOINT_VERSION)
    changed = differences(_newer_defaults(payload.get("config", resolved)), resolved, ignore={"train.episodes"})
    if changed:  # a checkpoint copied from another run
        raise ValueError(f"--resume: {checkpoint} belongs to a run with other settings ({'; '.join(changed[:5])})")
    state = payload["trainer"]
    bad = non_finite(state)
    if bad:
        raise ValueError(f"--resume: {checkpoint} holds non-finite numbers ({', '.join(bad[:3])}); start afresh "
                         "with --overwrite")  # fmt: skip
    if state["episode"] > train.episodes:
        raise ValueError(f"--resume: {out} has already run {state['episode']} episodes, more than "
                         f"episodes = {train.episodes}")  # fmt: skip
    return state


def _newer_defaults(saved: dict) -> dict:
    """A saved config tree with the loop settings added since it was written at their defaults, which are the old
    behaviour (``train.algorithm``: runs before the registry were all DDPG)."""
    if "train" not in saved:
        return saved
    return {**saved, "train": {**asdict(TrainConfig()), **saved["train"]}}


def non_finite(tree, prefix: str = "") -> list[str]:
    """The paths of the tensors, arrays and floats in a nested state that hold NaN or infinity."""
    if isinstance(tree, dict):
        return [p for k, v in tree.items() for p in non_finite(v, f"{prefix}{k}.")]
    if isinstance(tree, list | tuple):
        return [p for i, v in enumerate(tree) for p in non_finite(v, f"{prefix}{i}.")]
    if isinstance(tree, torch.Tensor) and tree.is_floating_point():
        return [] if bool(torch.isfinite(tree).all()) else [prefix.rstrip(".")]
    if isinstance(tree, np.ndarray) and tree.dtype.kind == "f" or isinstance(tree, float):
        return [] if np.isfinite(tree).all() else [prefix.rstrip(".")]
    return []


def checkpoint_episode(out: str | Path) -> int | None:
    """The episodes run by the checkpoint in ``out``, or None without a readable one."""
    try:
        return load_tensors(Path(out) / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION)["trainer"]["episode"]
    except (OSError, ValueError, KeyError):
        return None


def load_history(out: str | Path) -> dict | None:
    """The training history (``Trainer.histories[run]``) in the checkpoint of the run in ``out``, or None if there
    is no readable checkpoint of this format."""
    try:
        return load_tensors(Path(out) / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION)["trainer"]["history"]
    except (OSError, ValueError, KeyError):
        return None


def differences(saved: dict, now: dict, ignore: set[str] = frozenset(), prefix: str = "") -> list[str]:
    """``"key: saved -> now"`` for every setting that differs between two nested config dicts."""
    out = []
    for key in sorted(set(saved) | set(now)):
        name = f"{prefix}{key}"
        a, b = saved.get(key), now.get(key)
        if name in ignore:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            out += differences(a, b, ignore, f"{name}.")
        elif a != b:
            out.append(f"{name}: {a!r} -> {b!r}")
    return out


def _save_snapshots(trainer: Trainer, run: int, out: Path, episode: int) -> None:
    """Run ``run``'s actors of ``episode`` (files drawn without random numbers, so resumed runs stay exact)."""
    states = trainer.snapshots[run][episode]
    for i, state in enumerate(states):
        save_actor(out / "snapshots" / snapshot_name(episode, i, len(states)), trainer.actors(run)[0].config, state)


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise ValueError("--tensorboard needs the tensorboard package: pip install tensorboard") from None
    return SummaryWriter(str(out / "tensorboard"))


def write_rewards(out: Path, history: dict, window: int = 20, figure: bool = True,
                  stats: tuple[str, ...] = ("noise_std",)) -> None:  # fmt: skip
    """``rewards.csv`` (episode, reward, mean of the last ``window``), ``learning.csv`` (per batch of
    episodes: mean noise-free action and the learner's ``stats``, ``Learner.EPISODE_STATS``: DDPG's exploration
    std) and, with ``figure``, ``fig4_rewards.png``."""
    r = np.asarray(history["episode_reward"])
    running = np.array([r[max(0, k - window + 1) : k + 1].mean() for k in range(len(r))])
    with atomic_path(out / "rewards.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["episode", "reward", f"mean_last_{window}"])
        w.writerows([k + 1, f"{a:.4f}", f"{b:.4f}"] for k, (a, b) in enumerate(zip(r, running, strict=True)))
    with atomic_path(out / "learning.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        width = len(history["action_mean"][0]) if history["action_mean"] else 0
        w.writerow(["batch", *(f"action_mean_{j}" for j in range(width)), *stats])
        for k, row in enumerate(zip(history["action_mean"], *(history[s] for s in stats), strict=True)):
            w.writerow([k, *(f"{x:.4f}" for x in row[0]), *(f"{s:.4f}" for s in row[1:])])
    if figure:
        plot_rewards(r, out / "fig4_rewards.png", window)
