"""How a learning study's actors end their episodes: per task, arm and seed, the share of robots that found a
source, stopped because every source was found (by a teammate), left the area, or ran to the step limit, and the
mean steps, on calibration trials (the trials the study's
curves use; never its test trials). A learner whose training return rises while its success falls has learned
something the reward pays for; with Eq. 14 as the tasks set it (-1 a step, -10 for leaving the area), leaving
early is that thing.

    python scripts/learning_exits.py results/learning_team --arms dagger "dagger + ppo" --trials 200

Prints one line per task, seed and arm.
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import sys
from pathlib import Path

from experiments.training import method_file
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from odor_marl.evaluation.monte_carlo import run_trials
from odor_marl.io import read_json
from odor_marl.seeds import BENCHMARK_FIRST
from odor_marl.world.config import make_config
from odor_marl.world.core import ALL_FOUND, FOUND, LEFT, TRUNCATED


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path, nargs="+", help="learning study folders")
    parser.add_argument("--arms", nargs="+", default=["dagger", "dagger + ppo"])
    parser.add_argument("--trials", type=int, default=200, help="calibration trials per actor")
    args = parser.parse_args(argv)
    print("| study | task | seed | arm | success | robots that found a source | stopped, all found | left the area | "
          "at the step limit | mean steps |\n" + "|---" * 10 + "|")  # fmt: skip
    for study in args.study:
        for unit in sorted(study.glob("*/seed_*/unit.json")):
            for arm in args.arms:
                sub = unit.parent / "arms" / method_file(arm)
                stage = read_json(sub / "stage.json")
                if not (isinstance(stage, dict) and "test_env" in stage and (sub / "actor.pt").is_file()):
                    continue
                config = make_config(stage["test_env"])
                got = run_trials(ActorController(MCOTSK.load(sub / "actor.pt")), config, args.trials, BENCHMARK_FIRST)
                shares = [(got.status == s).mean() for s in (FOUND, ALL_FOUND, LEFT, TRUNCATED)]
                print(f"| {study.name} | `{unit.parent.parent.name}` | {unit.parent.name[5:]} | {arm} | "
                      f"{got.success.mean():.1%} | " + " | ".join(f"{x:.1%}" for x in shares)
                      + f" | {got.steps.mean():.1f} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
