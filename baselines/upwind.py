"""Upwind: pure anemotaxis, blind to odour: the wind-only null model (cf. the "upwind surge" of Kennedy &
Marsh 1974 without its odour trigger).

Every step heads straight into the local wind (alpha = beta = 1 in Eqs. 11-13) at full step (mu at its
lower bound). Whatever a controller gains over it comes from the readings, not from the wind.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import LEVY_BOUNDS, levy_action


class Upwind:
    action_model = "levy"

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        ones = np.ones(sensed.reading.shape)
        return levy_action(LEVY_BOUNDS[0][0] * ones, ones, ones)  # the shortest tail: full steps
