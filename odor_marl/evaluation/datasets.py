"""Teacher data for behaviour cloning: the state-action pairs {C_t, dC_t, alpha, beta, mu} of a controller.

``collect_pairs`` runs a controller (the teacher by default) for ``trials`` episodes on the batched core
and keeps one pair per running robot per step, as the paper's 50 trials gave its 1,816 pairs. The state
is the robot's observation, the actor's input (the paper's [C_t, dC_t] with the paper's observations);
the action is in the controller's own action model (the paper's Levy model, or e.g. the ``wind`` model of
the memory actors).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.rollout import rollout
from odor_marl.io import atomic_path
from odor_marl.world.actions import levy_parameters, rescale
from odor_marl.world.config import SearchConfig
from odor_marl.world.core import SearchCore


def collect_pairs(
    controller: Controller, config: SearchConfig, trials: int = 50, seed: int = 0
) -> dict[str, np.ndarray]:
    """Arrays of one row per (trial, robot, step) while running: ``state`` (n, D) the observation
    ([C_t, dC_t] for the paper's), ``action`` (n, A) = the controller's output in [-1, 1], ``params``
    (n, 3) = [alpha, beta, mu] for a Levy controller (its physical actions otherwise), ``episode`` /
    ``robot`` / ``step`` (n,) ints, and ``seeds`` (trials,) the world seeds."""
    config = replace(config, action_model=controller.action_model)
    core = SearchCore(config, batch_size=trials)
    controller.reset(trials, config.n_robots)
    rows: dict[str, list] = {k: [] for k in ("state", "action", "params", "episode", "robot", "step")}
    for step in rollout(core, controller.act, seed + np.arange(trials)):
        b, n = np.nonzero(step.running)
        rows["state"].append(step.obs[b, n])
        rows["action"].append(step.action[b, n])
        rows["params"].append(physical(step.action[b, n], config))
        rows["episode"].append(b)
        rows["robot"].append(n)
        rows["step"].append(np.full(b.size, step.t))
    out = {k: np.concatenate(v) for k, v in rows.items()}
    out["seeds"] = seed + np.arange(trials) + config.seed_offset
    return out


def physical(actions: np.ndarray, config: SearchConfig) -> np.ndarray:
    """Actions (n, A) in physical units: [alpha, beta, mu] (Levy), or [turn or offset (rad), step (m)]."""
    if config.action_model == "levy":
        mu, alpha, beta = levy_parameters(actions, config)
        return np.stack([alpha, beta, mu], -1)
    return np.stack([actions[:, 0] * config.max_turn, rescale(actions[:, 1], (0.0, config.max_step))], -1)


def save_pairs(path: str | Path, pairs: dict[str, np.ndarray], config: SearchConfig) -> Path:
    """One ``.npz`` with the arrays and the resolved config (as JSON text under ``config``), atomically."""
    with atomic_path(Path(path).with_suffix(".npz")) as tmp:
        with tmp.open("wb") as f:
            np.savez_compressed(f, config=np.array(json.dumps(config.to_dict())), **pairs)
    return Path(path).with_suffix(".npz")
