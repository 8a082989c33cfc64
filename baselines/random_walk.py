"""Correlated random walk (Kareiva & Shigesada 1983): finite-variance steps, mildly persistent turns.

Run on the Levy action model with mu = 3 (step tail index 2: no long flights) and alpha = 0.5; no odour.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import levy_action


class RandomWalk:
    action_model = "levy"

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        shape = sensed.reading.shape
        return levy_action(np.full(shape, 3.0), np.full(shape, 0.5), np.zeros(shape))
