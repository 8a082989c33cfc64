"""The controller interface: a batch of what the robots sense in, a batch of actions out.

A controller sees only what a real robot could: its own reading and its change (the observation of the
paper), the wind at its position and its own heading (``Sensed``). It runs on B worlds x N robots at
once and drives the ParallelEnv through ``env_actions``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from odor_marl.core import SearchCore


@dataclass(frozen=True)
class Sensed:
    """What each robot senses now; arrays of shape (B, N) (wind: (B, N, 2), world frame, m/s)."""

    reading: np.ndarray
    change: np.ndarray
    wind: np.ndarray
    heading: np.ndarray

    @classmethod
    def from_core(cls, core: SearchCore) -> Sensed:
        return cls(core.reading, core.reading - core.prev_reading, core.wind, core.heading)

    @property
    def upwind(self) -> np.ndarray:
        """(B, N) direction the wind comes from (rad)."""
        return np.arctan2(-self.wind[..., 1], -self.wind[..., 0])


class Controller(Protocol):
    """``action_model`` names the env action model the actions are for ("levy" or "direct")."""

    action_model: str

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Forget any memory; called at the start of every batch of episodes."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        """Actions (B, N, A) in [-1, 1] from observations (B, N, D) and ``sensed``."""


def levy_action(mu: np.ndarray, alpha: np.ndarray, beta: np.ndarray, bounds=((1.02, 3.0), (0.0, 1.0), (0.0, 1.0))):
    """(B, N, 3) Levy actions in [-1, 1] for the given parameters: the inverse of the env's rescale."""
    out = [
        2 * (np.asarray(v, float) - lo) / (hi - lo) - 1 for v, (lo, hi) in zip((mu, alpha, beta), bounds, strict=True)
    ]
    return np.clip(np.stack(np.broadcast_arrays(*out), axis=-1), -1.0, 1.0)


def direct_action(turn: np.ndarray, step: np.ndarray, max_turn: float = np.pi, max_step: float = 1.0) -> np.ndarray:
    """(B, N, 2) direct actions for a turn (rad) and a step (m)."""
    a = np.stack(np.broadcast_arrays(np.asarray(turn) / max_turn, 2 * np.asarray(step) / max_step - 1), axis=-1)
    return np.clip(a, -1.0, 1.0)


def env_actions(env, controller: Controller) -> dict[str, np.ndarray]:
    """Actions for the running agents of an ``OdorSearchEnv`` (B = 1) from ``controller``."""
    actions = controller.act(env.core.obs, Sensed.from_core(env.core))[0]
    return {a: actions[env.possible_agents.index(a)] for a in env.agents}


__all__ = ["Controller", "Sensed", "direct_action", "env_actions", "levy_action"]
