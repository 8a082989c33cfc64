"""Supervised (behaviour-cloning) training of an MCOTSK on teacher data (the paper's Section 2.2, Eq. 6).

MSE on mini-batches of 32, lr 0.01 (AdamW, no weight decay on the membership centres and widths), a
held-out validation split, early stopping once the best validation MSE has not improved for 40 epochs,
and the best weights kept. Targets are the teacher's actions in the env's [-1, 1] action space (the
Tanh output of the model), so the three outputs weigh alike. One seed drives the split, the
initialisation, the batches and DropRule.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass

import numpy as np
import torch

from mcofis.model import MCOTSK, MCOTSKConfig
from odor_marl.checks import check_int, check_number


@dataclass(frozen=True)
class SupervisedConfig:
    batch_size: int = 32
    lr: float = 0.01
    weight_decay: float = 0.0
    validation_fraction: float = 0.2
    patience: int = 40
    max_epochs: int = 2000
    seed: int = 0

    def __post_init__(self) -> None:
        check_int("batch_size", self.batch_size, 1, 10**6)
        check_number("lr", self.lr, 0.0, 10.0, low_open=True)
        check_number("weight_decay", self.weight_decay, 0.0)
        check_number("validation_fraction", self.validation_fraction, 0.0, 1.0, low_open=True, high_open=True)
        check_int("patience", self.patience, 1, 10**6)
        check_int("max_epochs", self.max_epochs, 1, 10**7)


def train_supervised(
    inputs: np.ndarray, targets: np.ndarray, model_config: MCOTSKConfig | None = None,
    config: SupervisedConfig | None = None, model: MCOTSK | None = None,
) -> tuple[MCOTSK, dict[str, list[float]]]:  # fmt: skip
    """Fit an MCOTSK (k-means initialised unless ``model`` is given) to inputs (n, M) -> targets (n, P) in
    [-1, 1]. Returns the best model (in eval mode) and the per-epoch ``train`` / ``validation`` MSE."""
    config = config or SupervisedConfig()
    inputs = np.asarray(inputs, np.float32)
    targets = np.asarray(targets, np.float32)
    if inputs.ndim != 2 or targets.ndim != 2 or len(inputs) != len(targets):
        raise ValueError(f"inputs (n, M) and targets (n, P) must match, got {inputs.shape} and {targets.shape}")
    gen = torch.Generator().manual_seed(config.seed)
    torch.manual_seed(config.seed)  # DropRule's masks use the global generator
    order = torch.randperm(len(inputs), generator=gen).numpy()
    n_val = max(1, round(config.validation_fraction * len(inputs)))
    val, train = order[:n_val], order[n_val:]
    if model is None:
        model = MCOTSK(model_config or MCOTSKConfig(n_inputs=inputs.shape[1], n_outputs=targets.shape[1]))
        model.init_kmeans(inputs[train], seed=config.seed)
    x_tr, y_tr = torch.from_numpy(inputs[train]), torch.from_numpy(targets[train])
    x_va, y_va = torch.from_numpy(inputs[val]), torch.from_numpy(targets[val])
    opt = torch.optim.AdamW(model.parameter_groups(config.weight_decay), lr=config.lr)
    history: dict[str, list[float]] = {"train": [], "validation": []}
    best, best_state, since = float("inf"), None, 0
    for _ in range(config.max_epochs):
        model.train()
        perm = torch.randperm(len(x_tr), generator=gen)
        total = 0.0
        for start in range(0, len(perm), config.batch_size):
            idx = perm[start : start + config.batch_size]
            loss = torch.mean((model(x_tr[idx]) - y_tr[idx]) ** 2)  # Eq. 6 (mean instead of sum)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        model.eval()
        with torch.no_grad():
            val_mse = torch.mean((model(x_va) - y_va) ** 2).item()
        history["train"].append(total / len(x_tr))
        history["validation"].append(val_mse)
        if val_mse < best:
            best, best_state, since = val_mse, copy.deepcopy(model.state_dict()), 0
        else:
            since += 1
            if since >= config.patience:
                break
    model.load_state_dict(best_state)
    model.eval()
    history["config"] = asdict(config)
    return model, history


def plot_losses(history: dict[str, list[float]], path) -> None:
    """Figure 3: training and validation MSE per epoch (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from odor_marl.io import atomic_path

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(history["train"], label="training")
    ax.semilogy(history["validation"], label="validation")
    best = int(np.argmin(history["validation"]))
    ax.axvline(best, color="grey", linestyle=":", label=f"best epoch {best}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE")
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)


def save_run(folder, actor: MCOTSK, history: dict) -> None:
    """A supervised run's files: ``actor.pt``, ``loss.csv`` (per epoch), ``fig3_loss.png``, ``history.json``."""
    import csv
    from pathlib import Path

    from odor_marl.io import atomic_path, write_json

    folder = Path(folder)
    actor.save(folder / "actor.pt")
    with atomic_path(folder / "loss.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "train_mse", "validation_mse"])
        for e, (a, b) in enumerate(zip(history["train"], history["validation"], strict=True)):
            w.writerow([e, f"{a:.6g}", f"{b:.6g}"])
    plot_losses(history, folder / "fig3_loss.png")
    write_json(folder / "history.json", history)
