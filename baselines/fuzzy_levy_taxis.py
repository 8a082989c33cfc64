"""Fuzzy Levy Taxis, the teacher: a fuzzy system mapping (C_t, dC_t) to the Levy parameters (alpha, beta, mu).

After Chen & Huang (2020b), whose rule base is not public: this one is OUR RECONSTRUCTION of its idea.
In the plume (high C, rising C) the robot goes upwind (beta high) and straight (alpha high) with long
steps (mu low: heavy-tailed step lengths); just after losing it, it keeps an upwind bias; out of it, it
searches with a Levy walk (beta low, mu near 2). Inference is zero-order TSK: Gaussian memberships,
product firing, weighted average of the rule outputs.

The whole rule base is the tables below. CALIBRATION IS NOT FINISHED: the paper's teacher succeeds in about
85 % of its test trials; this table reaches 49 % on ``paper_test`` (200 trials, seed 0). Hand variants
of the "lost" rules stayed between 32 % and 50 %: about half the failures leave the area upwind of the
source, laterally offset from it, so the missing piece is crosswind search once the plume is lost.
"""

from __future__ import annotations

import numpy as np

from odor_marl.controllers import Sensed, levy_action

#: Membership functions: name -> (centre, width) of a Gaussian, in reading units.
CONCENTRATION_SETS = {"none": (0.0, 0.15), "low": (1.0, 0.8), "high": (8.0, 4.0)}
CHANGE_SETS = {"falling": (-4.0, 2.5), "steady": (0.0, 0.4), "rising": (4.0, 2.5)}

#: Rules: (concentration set, change set) -> (alpha, beta, mu).
RULES = {
    ("none", "falling"): (0.90, 1.00, 1.2),  # just lost the plume: keep surging upwind
    ("none", "steady"): (0.30, 0.50, 1.6),  # lost: upwind-biased Levy search
    ("none", "rising"): (0.60, 0.70, 1.6),
    ("low", "falling"): (0.60, 0.70, 1.6),
    ("low", "steady"): (0.70, 0.80, 1.5),
    ("low", "rising"): (0.85, 0.95, 1.3),
    ("high", "falling"): (0.75, 0.90, 1.4),
    ("high", "steady"): (0.85, 0.95, 1.3),
    ("high", "rising"): (0.95, 1.00, 1.1),
}


def _membership(x: np.ndarray, sets: dict[str, tuple[float, float]]) -> dict[str, np.ndarray]:
    return {name: np.exp(-((x - c) ** 2) / (2 * w**2)) for name, (c, w) in sets.items()}


class FuzzyLevyTaxis:
    """The teacher controller (``levy`` action model)."""

    action_model = "levy"

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def parameters(self, reading: np.ndarray, change: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(alpha, beta, mu) for readings C_t and changes dC_t of any shape."""
        mc, md = _membership(reading, CONCENTRATION_SETS), _membership(change, CHANGE_SETS)
        total = np.zeros(np.shape(reading))
        out = np.zeros((3, *np.shape(reading)))
        for (c_set, d_set), consequent in RULES.items():
            w = mc[c_set] * md[d_set]
            total += w
            out += w * np.reshape(consequent, (3,) + (1,) * total.ndim)
        alpha, beta, mu = out / np.maximum(total, 1e-300)
        return alpha, beta, mu

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        alpha, beta, mu = self.parameters(sensed.reading, sensed.change)
        return levy_action(mu, alpha, beta)
