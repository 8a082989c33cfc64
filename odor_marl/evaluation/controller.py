"""The controller interface: a batch of what the robots sense in, a batch of actions out.

A controller sees only what a real robot could: its observation (the env's, e.g. the paper's
[C_t, dC_t]) and what it senses directly, its own reading and its change, the wind at its position, its
heading, its position in the arena (odometry) and whether it is still running (``Sensed``). It runs on
B worlds x N robots at once and drives the ParallelEnv through ``env_actions``.
``odor_marl.world.actions.levy_action`` / ``direct_action`` turn physical parameters into actions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from odor_marl.world.actions import upwind_direction

if TYPE_CHECKING:
    from odor_marl.world.core import SearchCore


@dataclass(frozen=True)
class Sensed:
    """What each robot senses now; arrays of shape (B, N) (wind: (B, N, 2), world frame, m/s; position:
    (B, N, 2), m; running: (B, N) bool, False once the robot has finished). ``position`` and ``running``
    are None where a caller does not supply them; controllers that need them say so. ``blind_obs()``
    gives the observations a robot that never smelled anything would have (its memory features too),
    for ``OdourBlind``."""

    reading: np.ndarray
    change: np.ndarray
    wind: np.ndarray
    heading: np.ndarray
    position: np.ndarray | None = None
    running: np.ndarray | None = None
    blind_obs: Callable[[], np.ndarray] | None = None

    @classmethod
    def from_core(cls, core: SearchCore) -> Sensed:
        return cls(core.reading, core.reading - core.prev_reading, core.wind, core.heading, core.pos, core.active,
                   core.blind_observation)  # fmt: skip

    @property
    def upwind(self) -> np.ndarray:
        """(B, N) direction the wind comes from (rad)."""
        return upwind_direction(self.wind)


class Controller(Protocol):
    """``action_model`` names the env action model the actions are for ("levy" or "direct")."""

    action_model: str

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Forget any memory; called at the start of every batch of episodes."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        """Actions (B, N, A) in [-1, 1] from observations (B, N, D) and ``sensed``."""


class OdourBlind:
    """``controller`` with every odour reading it sees replaced by 0 (its own reading and change, and the
    neighbours' readings in its observation) and its memory features as they would be had it never smelled
    anything (``Sensed.blind_obs``): what it does without odour. A controller whose success does not drop
    under this mask does not use odour."""

    def __init__(self, controller: Controller, odour_columns: list[int]) -> None:
        self.controller, self.columns = controller, odour_columns
        self.action_model = controller.action_model

    def reset(self, batch_size: int, n_robots: int) -> None:
        self.controller.reset(batch_size, n_robots)

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        if sensed.blind_obs is not None:
            obs = sensed.blind_obs()
        else:
            obs = obs.copy()
            obs[..., self.columns] = 0.0
        zero = np.zeros_like(sensed.reading)
        return self.controller.act(obs, replace(sensed, reading=zero, change=zero))


def env_actions(env, controller: Controller) -> dict[str, np.ndarray]:
    """Actions for the running agents of an ``OdorSearchEnv`` (B = 1) from ``controller``."""
    actions = controller.act(env.core.obs, Sensed.from_core(env.core))[0]
    return {a: actions[env.possible_agents.index(a)] for a in env.agents}


__all__ = ["Controller", "OdourBlind", "Sensed", "env_actions"]
