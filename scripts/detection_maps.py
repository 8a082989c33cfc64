"""Measure every benchmark task's detection likelihood for infotaxis and store it with the task.

    python scripts/detection_maps.py [--tasks NAME ...] [--realisations 200]

For each task (``odor_marl.world.tasks.TASKS``): P(reading > threshold | offset from the source) for each of
``THRESHOLDS`` on a 1 m grid, from ``--realisations`` plume worlds of the task's training preset (seeds
``odor_marl.seeds.MODEL_OFFSET`` onwards, which no trial uses) read at every robot step of an episode;
written to ``odor_marl/data/detection/`` under a hash of what the map depends on
(``odor_marl.world.detection.stored_path``; tasks in one world share a file). ~20 s per world on this
2-core machine.
"""

from __future__ import annotations

import argparse
import time

from odor_marl.world.config import make_config
from odor_marl.world.detection import DATA, THRESHOLDS, estimate_detection_map, stored_path
from odor_marl.world.tasks import TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--realisations", type=int, default=200)
    args = parser.parse_args()
    DATA.mkdir(parents=True, exist_ok=True)
    done = set()
    for name in args.tasks:
        t0 = time.perf_counter()
        config = make_config(name)
        if stored_path(config) in done:
            print(f"{name}: the same world as an earlier task -> {stored_path(config)}")
            continue
        done.add(stored_path(config))
        detection = estimate_detection_map(config, THRESHOLDS, args.realisations, progress=True)
        path = detection.save(stored_path(config))
        print(f"{name}: {detection.p_hit.shape[1:]} bins, {detection.samples} readings per bin, max P(hit) "
              f"{detection.p_hit.max(axis=(1, 2)).round(3).tolist()} -> {path} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
