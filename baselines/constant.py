"""Constant actions: the odour-blind policies a benchmark's blind ceiling searches over.

A ``ConstantAction`` sends the same action every step, whatever the robot senses: in the Levy model a
fixed (mu, alpha, beta), i.e. a Levy walk with a fixed upwind bias; in the direct model a fixed turn and
step, i.e. a straight line (turn 0) or a circle. ``Straight`` and ``Upwind`` are two such Levy actions.
Each world may have its own action (``actions`` of shape (B, A)), so a search scores all its candidates
in one batch (``odor_marl.evaluation.monte_carlo.run_trials(..., copies=C)``).
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed


class ConstantAction:
    """``actions``: (A,) for every robot, or (B, A) one per world; values in [-1, 1]."""

    def __init__(self, action_model: str, actions: np.ndarray) -> None:
        self.action_model = action_model
        self.actions = np.asarray(actions, dtype=float)
        if self.actions.ndim not in (1, 2) or np.abs(self.actions).max(initial=0.0) > 1.0:
            raise ValueError(f"actions must be (A,) or (B, A) in [-1, 1], got shape {self.actions.shape}")

    def reset(self, batch_size: int, n_robots: int) -> None:
        if self.actions.ndim == 2 and len(self.actions) != batch_size:
            raise ValueError(f"{len(self.actions)} per-world actions for {batch_size} worlds")

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        per_world = self.actions if self.actions.ndim == 2 else self.actions[None]
        return np.broadcast_to(per_world[:, None, :], (*sensed.reading.shape, self.actions.shape[-1])).copy()
