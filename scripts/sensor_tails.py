"""Why the task's sensor drops puffs beyond 3 radii: with the exact puff sum, a memoryless controller can
track the plume through concentration tails no sensor could detect.

    python scripts/sensor_tails.py          # ~5 min on 2 cores; writes results/sensor_tails.json

For each sensor (exact sum; 3-radius cut-off) a cross-entropy search tunes a crisp 4-state controller
(reading above a threshold or not, x reading rising / falling / neither; (alpha, beta, mu) per state) on
400 calibration trials of ``paper_wide_test`` (the wide box where the teacher was calibrated; seeds
5000-5399). The winners are then scored on 200 other
trials (seeds 6000-6199) with the same sensor, and with a detection threshold of 1e-12 (readings below it
read 0), which removes only what no real sensor could see.
"""

from __future__ import annotations

import argparse

import numpy as np
from tqdm.auto import tqdm

from experiments.studies.cem import Scorer, generation
from odor_marl import make_config
from odor_marl.evaluation.controller import Sensed
from odor_marl.io import write_json
from odor_marl.world.actions import levy_action


class CrispTable:
    """States: 0 reading > threshold and rising, 1 above and not rising, 2 below and falling, 3 below and
    not falling. ``v``: log10 threshold, then (alpha, beta, mu in [0, 1] -> [1.02, 3]) per state."""

    action_model = "levy"

    def __init__(self, v: np.ndarray) -> None:
        self.threshold = 10.0 ** v[0]
        self.table = np.clip(v[1:], 0.0, 1.0).reshape(4, 3)

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        above = sensed.reading > self.threshold
        state = np.where(above, np.where(sensed.change > 0, 0, 1), np.where(sensed.change < 0, 2, 3))
        alpha, beta, mu = (self.table[state, k] for k in range(3))
        return levy_action(1.02 + 1.98 * mu, alpha, beta)


def search(config, iterations: int, population: int, seed: int) -> np.ndarray:
    score = Scorer(config, 400, 5000)
    mean, std = np.r_[-1.3, np.full(12, 0.5)], np.r_[0.7, np.full(12, 0.35)]
    for it in tqdm(range(iterations), desc=f"search, conc_cutoff={config.plume.conc_cutoff}", disable=None):
        mean, std, _ = generation(mean, std, lambda v: score(CrispTable(v)), population, population // 5, 1, seed, it)
    return mean


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iterations", type=int, default=12)
    ap.add_argument("--population", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="results/sensor_tails.json")
    args = ap.parse_args()
    rows = []
    for cutoff in (None, 3.0):
        config = make_config("paper_wide_test", conc_cutoff=cutoff)
        best = search(config, args.iterations, args.population, args.seed)
        row = {"conc_cutoff": cutoff, "table": best.tolist()}
        held_out = Scorer(config, 200, 6000)  # the plume does not depend on the threshold
        for threshold in (0.0, 1e-12):
            test = make_config(config, detection_threshold=threshold)
            row[f"held_out_threshold_{threshold:g}"] = held_out(CrispTable(best), test)
        rows.append(row)
        print(f"conc_cutoff={cutoff}: held-out success {row['held_out_threshold_0']:.1%}, "
              f"with a 1e-12 detection threshold {row['held_out_threshold_1e-12']:.1%}")  # fmt: skip
    write_json(args.out, {"args": vars(args), "results": rows})


if __name__ == "__main__":
    main()
