"""What knowing one's position gives a blind robot: the position-aware blind policies of each benchmark task
(``baselines.sweep``: a boustrophedon sweep and a wall-reflecting walk), chosen on the task's 200 calibration
trials (``experiments.judging.search_positioned``), judged on its 500 test trials, beside the task's blind ceiling
and space-aware infotaxis (the benchmark's reference rows, same test trials).

    python scripts/position_blind.py                      # every task of the suite (~8 minutes on 2 cores)
    python scripts/position_blind.py --tasks search_lateral_v0 --calibration 50 --test 100
    python scripts/position_blind.py --show results/position_blind.json   # the table of a finished run

The v0 tasks hide the robots' position (their source is fixed), so these are not their blind ceiling; they measure
how much of infotaxis's lead over the reactive actors its knowledge of position and arena alone could explain,
and they are the position-aware nulls a task where position is fair must be chosen against. Writes
results/position_blind.json (with the resolved settings) and prints the table.
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import json
import sys
import time

from experiments.judging import describe_positioned, positioned_grids, positioned_policies, search_positioned
from odor_marl import numerics
from odor_marl.benchmark import SUITE, reference
from odor_marl.evaluation.monte_carlo import run_trials, wilson_interval
from odor_marl.io import write_json
from odor_marl.world.config import make_config
from odor_marl.world.tasks import task

HEADER = ("| task | lawnmower (chosen on calibration) | test (95 % CI) | billiard (chosen on calibration) | "
          "test (95 % CI) | blind ceiling | space-aware infotaxis |\n" + "|---" * 7 + "|")  # fmt: skip


def table_row(name: str, row: dict, ref: dict) -> str:
    """One task's line: each family's choice and test success, the reference's ceiling and infotaxis."""
    entry = ref.get(name, {})
    same = entry.get("test_trials") == len(next(iter(row.values()))["outcomes"])
    ceiling = f"{entry['blind_ceiling']['success']:.1%}" if same else "-"
    info = entry.get("policies", {}).get("space-aware infotaxis", {}).get("success") if same else None
    cells = [f"{describe_positioned(p, r['params'])} | {r['test_success']:.1%} "
             f"({r['test_ci'][0]:.1%}-{r['test_ci'][1]:.1%})" for p, r in row.items()]  # fmt: skip
    return f"| `{name}` | {' | '.join(cells)} | {ceiling} | {'-' if info is None else f'{info:.1%}'} |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(SUITE), choices=SUITE)
    parser.add_argument("--calibration", type=int, default=200, help="calibration trials per task")
    parser.add_argument("--test", type=int, default=500, help="test trials per task (500: the benchmark's)")
    parser.add_argument("--out", default="results/position_blind.json")
    parser.add_argument("--show", default=None, help="print the table of this finished run's JSON file and stop")
    args = parser.parse_args(argv)
    ref = (reference() or {}).get("tasks", {})
    if args.show:
        done = json.loads(open(args.show).read())
        print(HEADER + "\n" + "\n".join(table_row(n, r, ref) for n, r in done["tasks"].items()))
        return 0
    rows, began = {}, time.perf_counter()
    print(HEADER)
    for name in args.tasks:
        config = make_config(task(name).test)
        chosen = search_positioned(config, args.calibration)
        row = {}
        for policy, controller in positioned_policies(config, chosen).items():
            success = run_trials(controller, config, args.test, 0).success
            k = int(success.sum())
            row[policy] = {**chosen[policy], "test_success": k / args.test,
                           "test_ci": list(wilson_interval(k, args.test)),
                           "outcomes": "".join("1" if s else "0" for s in success)}  # fmt: skip
        rows[name] = row
        print(table_row(name, row, ref), flush=True)
    seconds = time.perf_counter() - began
    write_json(args.out, {"settings": vars(args), "grids": {k: len(v) for k, v in positioned_grids().items()},
                          "numerics": numerics.record(), "seconds": seconds, "tasks": rows})  # fmt: skip
    print(f"{len(rows)} tasks in {seconds:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
