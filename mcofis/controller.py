"""An MCOTSK actor as a controller (``odor_marl.controllers.Controller``) for the evaluator and the env."""

from __future__ import annotations

import numpy as np
import torch

from mcofis.model import MCOTSK
from odor_marl.controllers import Sensed


class ActorController:
    """Feeds each robot's [C_t, dC_t] (the paper's state) to the actor; ``levy`` action model."""

    action_model = "levy"

    def __init__(self, actor: MCOTSK) -> None:
        self.actor = actor.eval()

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        state = np.stack([sensed.reading, sensed.change], axis=-1).astype(np.float32)
        with torch.no_grad():
            return self.actor(torch.from_numpy(state)).numpy().astype(np.float64)
