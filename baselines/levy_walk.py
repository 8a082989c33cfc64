"""Levy walk without odour: the null model (Viswanathan et al. 1999, "Optimizing the success of random searches").

Heavy-tailed steps (mu = 2, the optimum for sparse targets) and uniform turns (alpha = 0), no upwind
bias (beta = 0); it ignores every reading.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import levy_action


class LevyWalk:
    action_model = "levy"

    def __init__(self, mu: float = 2.0, alpha: float = 0.0) -> None:
        self.mu, self.alpha = mu, alpha

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        shape = sensed.reading.shape
        return levy_action(np.full(shape, self.mu), np.full(shape, self.alpha), np.zeros(shape))
