"""Fuzzy Levy Taxis, the teacher: a fuzzy system mapping (C_t, dC_t) to the Levy parameters (alpha, beta, mu).

After Chen & Huang (2020b), whose rule base is not public: this one is OUR RECONSTRUCTION. Its form
follows their idea: the reading is "none" or "present" and its change "falling", "steady" or "rising";
each of the 6 rules sets the Levy parameters of Eqs. 11-13 (alpha: turn concentration, beta: upwind
bias, mu: step-length exponent). Inference is zero-order TSK: product firing, weighted average. The sets
are fuzzy partitions made of logistic shoulders, so "falling" means any clear drop, however large (a
Gaussian set centred on one dC value cannot say that).

The numbers are CALIBRATED, not hand-set: ``scripts/calibrate_teacher.py`` runs a cross-entropy search
over the thresholds, the widths and the 18 consequents, scoring each candidate by its success rate on
800 ``paper_test`` calibration trials (trial seeds 5000-5799, disjoint from every test seed), and prints
these tables: 64.8 % on the calibration trials, 65.8 % on 400 held-out ones, 58.5 % on the test trials
(``odor-marl evaluate``, seeds 0-199). The paper's teacher reaches ~85 %; no memoryless (C_t, dC_t)
controller we searched exceeds ~67 % in this plume (README, "Calibrating the teacher"). What the search
found: out of the plume go straight upwind; in it, keep the heading while the reading rises and turn at
random when it does not. Our earlier hand-set table, which Levy-walked with little upwind bias once the
plume was lost (as the paper describes its teacher), scored 46.5 % on the same test trials.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import levy_action

#: Fuzzy partitions of the reading C_t and its change dC_t (reading units): ``(threshold, width)`` of
#: the logistic shoulder between neighbouring sets, in order. A set's membership is
#: S(x; lower boundary) * (1 - S(x; upper boundary)) with S(x; t, w) = 1 / (1 + exp(-(x - t) / w)).
#: One reading boundary gives the sets ("none", "present"), two give ("none", "weak", "strong").
READING_SET_NAMES = {1: ("none", "present"), 2: ("none", "weak", "strong")}
READING_BOUNDARIES = ((0.11, 0.0065),)
CHANGE_SETS = ("falling", "steady", "rising")
CHANGE_BOUNDARIES = ((-0.0063, 0.00068), (0.0063, 0.00068))

#: Rules: (reading set, change set) -> (alpha, beta, mu), as ``scripts/calibrate_teacher.py`` printed them.
RULES = {
    ("none", "falling"): (0.97, 0.89, 2.47),  # out of the plume: straight upwind
    ("none", "steady"): (1.00, 0.95, 2.74),
    ("none", "rising"): (0.67, 0.66, 1.45),
    ("present", "falling"): (0.86, 0.37, 1.79),  # in it and losing it: turn, partly upwind
    ("present", "steady"): (0.45, 0.41, 2.21),  # in it, no progress: a wide random turn
    ("present", "rising"): (0.99, 0.24, 1.84),  # in it and gaining: keep this heading
}


def partition(x: np.ndarray, boundaries: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Memberships (len(boundaries) + 1, *x.shape) of x in the sets between the given shoulders."""
    x = np.asarray(x, dtype=float)
    above = [np.ones(x.shape)]
    above += [0.5 * (1.0 + np.tanh(0.5 * (x - t) / w)) for t, w in boundaries]  # logistic, overflow-free
    above.append(np.zeros(x.shape))
    return np.stack([above[k] * (1.0 - above[k + 1]) for k in range(len(boundaries) + 1)])


class FuzzyLevyTaxis:
    """The teacher controller (``levy`` action model); tables default to the calibrated ones above."""

    action_model = "levy"

    def __init__(
        self,
        reading_boundaries: tuple[tuple[float, float], ...] = READING_BOUNDARIES,
        change_boundaries: tuple[tuple[float, float], ...] = CHANGE_BOUNDARIES,
        rules: dict[tuple[str, str], tuple[float, float, float]] | None = None,
    ) -> None:
        rules = RULES if rules is None else rules
        self.reading_boundaries, self.change_boundaries = reading_boundaries, change_boundaries
        if len(reading_boundaries) not in (1, 2) or len(change_boundaries) != 2:
            raise ValueError("need 1 or 2 reading boundaries and 2 change boundaries")
        self.reading_sets = READING_SET_NAMES[len(reading_boundaries)]
        # (reading sets, change sets, 3): the (alpha, beta, mu) of each rule
        self.table = np.array([[rules[(c, d)] for d in CHANGE_SETS] for c in self.reading_sets], dtype=float)

    def to_dict(self) -> dict:
        """The whole rule base as plain data (for run records and caches)."""
        return {"reading_sets": list(self.reading_sets), "reading_boundaries": self.reading_boundaries,
                "change_sets": list(CHANGE_SETS), "change_boundaries": self.change_boundaries,
                "rules": self.table.tolist()}  # fmt: skip

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def parameters(self, reading: np.ndarray, change: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(alpha, beta, mu) for readings C_t and changes dC_t of any common shape."""
        firing = partition(reading, self.reading_boundaries)[:, None] * partition(change, self.change_boundaries)
        # Sums over the rules one by one: tensordot or a 2-axis sum would round differently for
        # different batch shapes, and a batch must equal its worlds run alone.
        rules = [(i, j) for i in range(self.table.shape[0]) for j in range(3)]
        shape = (3,) + (1,) * (firing.ndim - 2)
        out = sum(self.table[i, j].reshape(shape) * firing[i, j] for i, j in rules)
        alpha, beta, mu = out / np.maximum(sum(firing[i, j] for i, j in rules), 1e-300)
        return alpha, beta, mu

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        alpha, beta, mu = self.parameters(sensed.reading, sensed.change)
        return levy_action(mu, alpha, beta)
