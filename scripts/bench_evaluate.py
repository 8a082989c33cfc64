"""Monte Carlo evaluator speed: 200 ``paper_test`` trials of the teacher, plume simulation included, and
the cost of each further policy on the same trials once their plume is recorded.

    python scripts/bench_evaluate.py        # ~1.5 minutes on a 2-core machine

The goals (issue 4): under 10 s for the first, under 1 s per further policy. The further policies are 20
MCOTSK actors (seeded random initialisations), the kind and number the reproduction evaluates. Medians
over ``--repeats``. Writes results/bench_evaluate.json.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import torch

from baselines import FuzzyLevyTaxis
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from odor_marl import make_config
from odor_marl.evaluation.monte_carlo import evaluate, record_plume
from odor_marl.io import write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--policies", type=int, default=20)
    parser.add_argument("--out", default="results/bench_evaluate.json")
    args = parser.parse_args()
    config = make_config("paper_test")

    first, record = [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        plume = record_plume(config, args.trials, seed=0)
        record.append(time.perf_counter() - start)
        evaluate({"teacher": FuzzyLevyTaxis()}, config, args.trials, seed=0, progress=False, plume=plume)
        first.append(time.perf_counter() - start)

    torch.manual_seed(0)
    actors = [ActorController(MCOTSK()) for _ in range(args.policies)]
    each = []
    for actor in actors:
        start = time.perf_counter()
        evaluate({"actor": actor}, config, args.trials, seed=0, progress=False, plume=plume)
        each.append(time.perf_counter() - start)

    result = {
        "trials": args.trials,
        "teacher_with_plume_s": statistics.median(first),
        "plume_recording_s": statistics.median(record),
        "further_policy_s": statistics.median(each),
        "further_policy_max_s": max(each),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version()},
    }
    print(f"{args.trials} paper_test trials of the teacher, plume included: {result['teacher_with_plume_s']:.2f} s "
          f"(median of {args.repeats}; recording the plume {result['plume_recording_s']:.2f} s)")  # fmt: skip
    print(f"each of {args.policies} further MCOTSK policies on the recorded plume: "
          f"{result['further_policy_s']:.2f} s median, {result['further_policy_max_s']:.2f} s max")  # fmt: skip
    write_json(args.out, result)


if __name__ == "__main__":
    main()
