"""Candidate worlds for the ``search_*_v1`` tasks, where the source is drawn per episode (``source_region``) and
the robots know their position: each scored on the benchmark's 200 calibration trials only (trial indices from
``BENCHMARK_FIRST`` of the test preset, which no table uses) against the v0 selection rules, blind ceiling
<= 35 % and best odour-using baseline >= 65 %, with the position-aware blind policies in the ceiling.

    python scripts/choose_v1.py                           # every candidate below (~2 minutes each on 2 cores)
    python scripts/choose_v1.py --candidates far_100 --trials 50

Chosen (docs/benchmark.md, "v1"): ``far_100_r1`` -> ``search_far_v1``, ``meander_100_r1`` -> ``search_meander_v1``,
``team_50_r1`` -> ``search_team_v1`` (each candidate equals its task's test preset, tested by the benchmark's
calibration giving the same figures).

Per candidate: the best constant blind action of each action model (``search_blind``), the best lawnmower and
billiard (``search_positioned``), the tuned surge-and-cast, infotaxis and space-aware infotaxis (their detection
thresholds chosen on the same trials) and every one of those masked (space-aware infotaxis masked is a
position-aware blind search of its own). Writes results/choose_v1.json (with the resolved configs) and prints a
table.
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import sys
import time

from experiments.judging import BLIND, POSITIONED, masked, positioned_policies, search_positioned, with_masked_twins
from experiments.studies.benchmark import BenchmarkConfig, calibrate, policies_from
from odor_marl import numerics
from odor_marl.evaluation.monte_carlo import evaluate, record_batches
from odor_marl.io import write_json
from odor_marl.seeds import BENCHMARK_FIRST, TEST_OFFSET
from odor_marl.world.config import make_config
from odor_marl.world.detection import THRESHOLDS, estimate_detection_map, stored_detection_map

#: What a v1 robot observes: the v0 single-robot features and its position in the arena.
OBSERVATIONS = ("concentration", "concentration_change", "wind", "heading", "position")
_LARGE = {"x_max": 60.0, "y_min": -15.0, "y_max": 15.0, "wind_grid": (31, 16), "max_puffs": 2500}

#: Candidates: overrides of the calibrated paper world (noise gain 1.8), the plume's own source at (5, 0).
CANDIDATES: dict[str, dict] = {
    "far_100": {"plume": {**_LARGE, "noise_gain": 1.8}, "source_region": (5.0, 30.0, -10.0, 10.0),
                "start_x": (40.0, 55.0), "start_y": (-13.0, 13.0), "max_steps": 100},
    "far_150": {"plume": {**_LARGE, "noise_gain": 1.8}, "source_region": (5.0, 30.0, -10.0, 10.0),
                "start_x": (40.0, 55.0), "start_y": (-13.0, 13.0), "max_steps": 150},
    "wide_120": {"plume": {**_LARGE, "noise_gain": 1.8}, "source_region": (5.0, 35.0, -12.0, 12.0),
                 "start_x": (45.0, 57.0), "start_y": (-13.0, 13.0), "max_steps": 120},
    "small_80": {"plume": {"noise_gain": 1.8}, "source_region": (3.0, 20.0, -7.0, 7.0),
                 "start_x": (28.0, 38.0), "start_y": (-9.0, 9.0), "max_steps": 80},
}  # fmt: skip
_FAR = {"source_region": (5.0, 30.0, -10.0, 10.0), "start_x": (40.0, 55.0), "start_y": (-13.0, 13.0),
        "success_radius": 1.0}
_TEAM = {"n_robots": 2, "n_neighbours": 1, "observations": (*OBSERVATIONS[:4], "neighbours", "position")}
CANDIDATES |= {
    "sparse_100_r1": {"plume": {**_LARGE, "noise_gain": 1.8, "release_rate": 2.0}, **_FAR, "max_steps": 100},
    "meander_100_r1": {"plume": {**_LARGE, "noise_gain": 5.0}, **_FAR, "max_steps": 100},
    "team_50_r1": {"plume": {**_LARGE, "noise_gain": 1.8}, **_FAR, "max_steps": 50, **_TEAM},
    "team_60_r1": {"plume": {**_LARGE, "noise_gain": 1.8}, **_FAR, "max_steps": 60, **_TEAM},
    "team_80_r1": {"plume": {**_LARGE, "noise_gain": 1.8}, **_FAR, "max_steps": 80, **_TEAM},
    "team_100_r1": {"plume": {**_LARGE, "noise_gain": 1.8}, **_FAR, "max_steps": 100, **_TEAM},
}  # fmt: skip
#: The same worlds with a 1 m success radius: a blind sweep covers half the area per step (its lanes 2 m apart).
CANDIDATES |= {f"{name}_r1": {**fields, "success_radius": 1.0} for name, fields in CANDIDATES.items()
               if not name.endswith("_r1")}


def candidate(name: str):
    """The candidate's test preset: the world, robots facing anywhere, every seed + TEST_OFFSET."""
    return make_config("paper", **{"observations": OBSERVATIONS, "start_heading": None, "seed_offset": TEST_OFFSET,
                                   **CANDIDATES[name]})  # fmt: skip


def score(name: str, trials: int) -> dict:
    """Every family's best on ``trials`` calibration trials, their masked twins, and the rules."""
    config = candidate(name)
    try:
        detection = stored_detection_map(config)
    except ValueError:  # a world no task has yet: measured here as scripts/detection_maps.py would (~20 s)
        detection = estimate_detection_map(make_config(config, seed_offset=0), THRESHOLDS, 200)
    cfg = BenchmarkConfig(calibration_trials=trials)
    began = time.perf_counter()
    tuned = calibrate(config, cfg, detection)
    policies = policies_from(config, tuned, detection)
    chosen = search_positioned(config, trials, list(record_batches(config, trials, BENCHMARK_FIRST)))
    policies |= positioned_policies(config, chosen)
    _, runs = evaluate(with_masked_twins(policies, config), config, trials, BENCHMARK_FIRST, progress=False)
    rates = {k: float(v.success.mean()) for k, v in runs.items()}
    odour = ("surge_cast (tuned)", "infotaxis", "space-aware infotaxis")
    blind = [*BLIND, *POSITIONED, *(masked(k) for k in policies)]
    ceiling = max(blind, key=rates.get)
    best = max(odour, key=rates.get)
    return {"config": config.to_dict(), "rates": rates, "ceiling": [ceiling, rates[ceiling]],
            "best": [best, rates[best]], "positioned": chosen, "tuned": tuned, "seconds": time.perf_counter() - began,
            "rules": {"ceiling": rates[ceiling] <= 0.35, "odour": rates[best] >= 0.65}}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", nargs="+", default=list(CANDIDATES), choices=list(CANDIDATES))
    parser.add_argument("--trials", type=int, default=200, help="calibration trials per candidate")
    parser.add_argument("--out", default="results/choose_v1.json")
    args = parser.parse_args(argv)
    rows = {}
    print("| candidate | blind ceiling (calibration) | best odour-using | lawnmower | billiard | masked space-aware "
          "infotaxis | rules | seconds |\n" + "|---" * 8 + "|")  # fmt: skip
    for name in args.candidates:
        row = rows[name] = score(name, args.trials)
        r = row["rates"]
        print(f"| `{name}` | {row['ceiling'][1]:.1%} ({row['ceiling'][0]}) | {row['best'][1]:.1%} ({row['best'][0]}) "
              f"| {r['lawnmower']:.1%} | {r['billiard']:.1%} | {r[masked('space-aware infotaxis')]:.1%} | "
              f"{'met' if all(row['rules'].values()) else 'missed'} | {row['seconds']:.0f} |", flush=True)  # fmt: skip
        write_json(args.out, {"settings": vars(args), "numerics": numerics.record(), "candidates": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
