"""Score a learning study's actors, one per task, on the benchmark's test trials and write their leaderboard row.

    python scripts/leaderboard_actor.py --study results/learning_a --study results/learning_b --arm dagger \
        --seed 0 --name "memory MCOTSK, DAgger clone (seed 0)" --out docs/leaderboard/memory_dagger_seed0.json
    python scripts/leaderboard.py

``odor-marl study learning`` trains an actor per task and seed; each arm's ``arms/ARM/stage.json`` holds the
robot's settings it was trained and judged with (``test_env``: its observations, the ``wind`` action model, the
memory threshold), which ``configure`` gives back to ``odor_marl.benchmark.score``. Every task of the suite must be
found in one of the ``--study`` folders; the row then meets the same 500 test trials as every other row, and its
outcomes on each task must be the study's own for that seed and arm (the same actor, config and trials: checked
against the unit's ``outcomes`` when the study ran 500 test trials; the script stops if they differ).
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import sys
from pathlib import Path

from experiments.training import method_file
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from odor_marl.benchmark import SUITE, result_table, score, write_result
from odor_marl.io import read_json
from odor_marl.world.config import SearchConfig, make_config


def study_actor(studies: list[Path], name: str, arm: str, seed: int) -> tuple[ActorController, SearchConfig, list]:
    """Task ``name``'s actor of ``arm`` and ``seed`` from the first study folder whose unit finished with it, its
    test env, and the unit's test outcomes of it."""
    for study in studies:
        unit_dir = study / name / f"seed_{seed}"
        sub, unit = unit_dir / "arms" / method_file(arm), read_json(unit_dir / "unit.json")
        stage = read_json(sub / "stage.json")
        finished = isinstance(unit, dict) and arm in unit.get("outcomes", {}) and (sub / "result.json").is_file()
        if finished and isinstance(stage, dict) and "test_env" in stage and (sub / "actor.pt").is_file():
            actor = ActorController(MCOTSK.load(sub / "actor.pt"))
            return actor, make_config(stage["test_env"]), unit["outcomes"][arm]
    raise SystemExit(f"error: no study folder of {[str(s) for s in studies]} holds a finished {name}/seed_{seed} "
                     f"with arms/{method_file(arm)} (actor.pt, result.json and stage.json)")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, action="append", required=True, help="a learning study's folder")
    parser.add_argument("--arm", required=True, help="the arm, e.g. dagger or 'dagger + ppo'")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--name", required=True, help="the row's name on the leaderboard")
    parser.add_argument("--out", type=Path, required=True, help="the result file (docs/leaderboard/NAME.json)")
    args = parser.parse_args(argv)
    found = {t: study_actor(args.study, t, args.arm, args.seed) for t in SUITE}
    result = score({t: a for t, (a, _, _) in found.items()}, SUITE, name=args.name,
                   configure={t: (lambda c, e=env: e) for t, (_, env, _) in found.items()})  # fmt: skip
    for t, (_, _, outcomes) in found.items():
        ours = [int(c) for c in result["tasks"][t]["outcomes"]]
        if len(outcomes) == len(ours) and outcomes != ours:
            raise SystemExit(f"error: {t}: the scored outcomes differ from the study's ({sum(ours)} against "
                             f"{sum(outcomes)} successes); the actor or its settings are not the study's")  # fmt: skip
    write_result(args.out, result)
    print(result_table(result) + f"\n-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
