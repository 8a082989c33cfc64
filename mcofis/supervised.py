"""Supervised (behaviour-cloning) training of an MCOTSK on teacher data (the paper's Section 2.2, Eq. 6).

MSE on mini-batches of 32, lr 0.01 (AdamW, no weight decay on the membership centres and widths), a
held-out validation split, early stopping once the best validation MSE has not improved for 40 epochs,
and the best weights kept. Targets are the teacher's actions in the env's [-1, 1] action space (the
Tanh output of the model), so the three outputs weigh alike. One seed drives the split, the
initialisation, the batches and DropRule. ``SupervisedConfig.circular`` (ours) wraps the error of a whole-circle
turn output into [-1, 1): a teacher's U-turn is +pi or -pi by a rounding, and a plain MSE fits their mean, no
turn at all.
"""

from __future__ import annotations

import copy
from dataclasses import asdict

import numpy as np
import torch

from mcofis.config import MCOTSKConfig, SupervisedConfig
from mcofis.model import MCOTSK


def error(output: torch.Tensor, target: torch.Tensor, circular: tuple[int, ...] = ()) -> torch.Tensor:
    """output - target (n, P), the columns ``circular`` wrapped into [-1, 1) (period 2: a whole turn)."""
    diff = output - target
    if not circular:
        return diff
    wrap = torch.zeros(diff.shape[-1], dtype=torch.bool)
    wrap[list(circular)] = True
    return torch.where(wrap, torch.remainder(diff + 1, 2) - 1, diff)


def train_supervised(
    inputs: np.ndarray, targets: np.ndarray, model_config: MCOTSKConfig | None = None,
    config: SupervisedConfig | None = None, model: MCOTSK | None = None,
) -> tuple[MCOTSK, dict[str, list[float]]]:  # fmt: skip
    """Fit an MCOTSK (k-means initialised unless ``model`` is given) to inputs (n, M) -> targets (n, P) in
    [-1, 1]. Returns the best model (in eval mode) and the per-epoch ``train`` / ``validation`` MSE."""
    config = config or SupervisedConfig()
    inputs = np.asarray(inputs, np.float32)
    targets = np.asarray(targets, np.float32)
    if inputs.ndim != 2 or targets.ndim != 2 or len(inputs) != len(targets) or len(inputs) < 2:
        raise ValueError(f"inputs (n, M) and targets (n, P) must match, n >= 2; got {inputs.shape}, {targets.shape}")
    if not (np.isfinite(inputs).all() and np.isfinite(targets).all()):
        raise ValueError("inputs and targets must be finite")
    shape = model.config if model is not None else model_config
    if shape is not None and (shape.n_inputs, shape.n_outputs) != (inputs.shape[1], targets.shape[1]):
        raise ValueError(f"the model takes n_inputs = {shape.n_inputs} and gives n_outputs = {shape.n_outputs}, "
                         f"but the data has {inputs.shape[1]} inputs and {targets.shape[1]} targets")  # fmt: skip
    if any(k >= targets.shape[1] for k in config.circular):
        raise ValueError(f"circular names outputs {config.circular}, but there are {targets.shape[1]} targets")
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
            loss = torch.mean(error(model(x_tr[idx]), y_tr[idx], config.circular) ** 2)  # Eq. 6 (mean, not sum)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        model.eval()
        with torch.no_grad():
            val_mse = torch.mean(error(model(x_va), y_va, config.circular) ** 2).item()
        history["train"].append(total / len(x_tr))
        history["validation"].append(val_mse)
        if val_mse < best:
            best, best_state, since = val_mse, copy.deepcopy(model.state_dict()), 0
        else:
            since += 1
            if since >= config.patience:
                break
    if best_state is None:
        raise FloatingPointError(f"behaviour cloning diverged: the validation MSE was never finite (lr = {config.lr}, "
                                 f"weight_decay = {config.weight_decay}); try a smaller lr")  # fmt: skip
    model.load_state_dict(best_state)
    model.eval()
    history["config"] = asdict(config)
    return model, history
