"""MCOTSK actors as a controller (``odor_marl.evaluation.controller.Controller``) for the evaluator and the env."""

from __future__ import annotations

import numpy as np
import torch

from mcofis.model import MCOTSK
from odor_marl.evaluation.controller import Sensed


class ActorController:
    """Feeds each robot's observation (the paper's [C_t, dC_t] by default) to its actor, exactly as the
    trainer does: one actor shared by every robot, or a list with one per robot (robot i uses actor i);
    the action model is the actors' (``MCOTSKConfig.action_model``, the paper's "levy" by default)."""

    def __init__(self, actor: MCOTSK | list[MCOTSK]) -> None:
        self.actors = [a.eval() for a in (actor if isinstance(actor, list) else [actor])]
        self.actor = self.actors[0]
        self.action_model = self.actor.config.action_model

    def reset(self, batch_size: int, n_robots: int) -> None:
        if len(self.actors) not in (1, n_robots):
            raise ValueError(f"{len(self.actors)} actors for {n_robots} robots: give one, or one per robot")

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        x = torch.from_numpy(np.asarray(obs, np.float32))
        with torch.no_grad():
            if len(self.actors) == 1:
                return self.actors[0](x).numpy().astype(np.float64)
            return torch.stack([a(x[:, i]) for i, a in enumerate(self.actors)], dim=1).numpy().astype(np.float64)
