"""Black-box search over controllers: a cross-entropy method and a success-rate score on fixed trials.

``Scorer`` records the plumes of its trials once and scores a controller by its success rate on them;
``generation`` is one step of the cross-entropy method (draw a population from a diagonal Gaussian,
keep the best, refit). ``teacher_from_vector`` maps a search vector to a rule base of the teacher's form.
Used by the teacher's calibration, the sensor-tail experiment and the ceiling of memoryless control.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from baselines.fuzzy_levy_taxis import CHANGE_SETS, READING_SET_NAMES, FuzzyLevyTaxis
from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.monte_carlo import record_batches, run_trials
from odor_marl.world.actions import LEVY_BOUNDS
from odor_marl.world.config import SearchConfig


class Scorer:
    """Success rate of a controller on trials first_seed, ..., first_seed + trials - 1 (plumes recorded once)."""

    def __init__(self, config: SearchConfig, trials: int, first_seed: int) -> None:
        self.config = config
        self.parts = list(record_batches(config, trials, first_seed))

    def __call__(self, controller: Controller, config: SearchConfig | None = None) -> float:
        """``config``: another config with the same plume (e.g. another sensor threshold); default the recorded one."""
        config = self.config if config is None else config
        wins = [run_trials(controller, config, p.batch_size, s, plume=p).success.sum() for s, p in self.parts]
        return float(np.sum(wins) / sum(p.batch_size for _, p in self.parts))


def generation(mean: np.ndarray, std: np.ndarray, score: Callable[[np.ndarray], float], population: int, elite: int,
               unit_from: int, seed: int, iteration: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """One cross-entropy generation: draw ``population`` vectors from N(mean, std^2) (coordinates from
    ``unit_from`` on clipped to [0, 1]), score them, refit mean and std (+ 0.01) to the best ``elite``.
    Its random numbers depend only on (seed, iteration), so a resumed search draws the same vectors.
    Returns the new mean, the new std and the scores."""
    rng = np.random.default_rng([seed, iteration])
    pop = mean + std * rng.standard_normal((population, mean.size))
    pop[:, unit_from:] = np.clip(pop[:, unit_from:], 0.0, 1.0)
    scores = np.array([score(v) for v in pop])
    best = pop[np.argsort(scores)[-elite:]]
    return best.mean(axis=0), best.std(axis=0) + 0.01, scores


def teacher_from_vector(v: np.ndarray, reading_sets: int) -> FuzzyLevyTaxis:
    """Teacher from a search vector: log10 of (t_weak, t_strong, relative width, dC threshold, relative
    width), then the consequents in [0, 1] (alpha, beta and mu rescaled to mu's bounds), 3 per rule. With
    2 reading sets ("none", "present") t_strong is unused."""
    mu = LEVY_BOUNDS[0]
    t1, t2, rel_c, e, rel_d = 10.0 ** v[:5]
    t1, t2 = min(t1, t2), max(t1, t2)
    names = READING_SET_NAMES[reading_sets - 1]
    unit = np.clip(v[5:], 0.0, 1.0).reshape(len(names), 3, 3)
    rules = {
        (c, d): (unit[i, j, 0], unit[i, j, 1], mu[0] + (mu[1] - mu[0]) * unit[i, j, 2])
        for i, c in enumerate(names)
        for j, d in enumerate(CHANGE_SETS)
    }
    reading = ((t1, rel_c * t1), (t2, rel_c * t2)) if reading_sets == 3 else ((t1, rel_c * t1),)
    return FuzzyLevyTaxis(reading, ((-e, rel_d * e), (e, rel_d * e)), rules)


def teacher_start(reading_sets: int) -> tuple[np.ndarray, np.ndarray]:
    """The search's initial mean and std over the teacher's form."""
    n = 9 * reading_sets
    return (np.r_[np.log10([0.05, 1.0, 0.1, 0.02, 0.15]), np.full(n, 0.5)],
            np.r_[np.full(5, 0.4), np.full(n, 0.3)])  # fmt: skip
