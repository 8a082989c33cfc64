"""Straight ahead: keep the start heading with full steps, blind to odour and to wind: the geometric null model.

alpha = 1 (no turn noise) and beta = 0 (no upwind bias) in Eqs. 11-13, mu at its lower bound (full 1 m
steps). In the paper's start rectangle (y in [-2, 2], facing the source along -x) the straight line
from every start passes within 2 m of the source at (5, 0), so this controller succeeds without sensing
anything; whatever a controller gains over it there does not come from odour or wind.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import LEVY_BOUNDS, levy_action


class Straight:
    action_model = "levy"

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        ones = np.ones(sensed.reading.shape)
        return levy_action(LEVY_BOUNDS[0][0] * ones, ones, 0.0 * ones)
