"""Chemotaxis on dC: run and tumble (Berg & Brown 1972, E. coli), no wind information.

While the reading rises the robot runs straight (alpha = 0.95); otherwise it tumbles (alpha = 0, a
uniform new heading). Steps as in a Levy walk with mu = 2.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import levy_action


class Chemotaxis:
    action_model = "levy"

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        rising = sensed.change > 0
        shape = sensed.reading.shape
        return levy_action(np.full(shape, 2.0), np.where(rising, 0.95, 0.0), np.zeros(shape))
