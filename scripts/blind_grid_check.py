"""Is the blind search's grid fine enough? Each constant family's best on a task's calibration trials at the
default grid and at the grid with every axis twice as fine (``BlindGrids.doubled``: Levy 11 -> 21 steps per
axis, angles 73 -> 145, steps 20 -> 40).

    python scripts/blind_grid_check.py                  # every task of the suite, 200 calibration trials

The rule (the reliability issue): doubling moves no task's blind best by 2 points or more. Prints one row per
task and family and writes results/blind_grid_check.json (per task, resumable: finished tasks are kept).
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import time
from dataclasses import asdict

from tqdm.auto import tqdm

from experiments.judging import BlindGrids, search_blind
from odor_marl.evaluation.monte_carlo import record_batches
from odor_marl.io import read_json, write_json
from odor_marl.seeds import BENCHMARK_FIRST
from odor_marl.world.config import make_config
from odor_marl.world.tasks import TASKS, task


def check(name: str, trials: int, grids: BlindGrids) -> dict:
    """Both searches of task ``name`` on the same calibration trials."""
    config = make_config(task(name).test)
    began = time.perf_counter()
    plumes = list(record_batches(config, trials, BENCHMARK_FIRST))
    base, fine = (search_blind(config, trials, g, plumes) for g in (grids, grids.doubled()))
    moves = {k: fine[k]["calibration_success"] - base[k]["calibration_success"] for k in base}
    best = max(v["calibration_success"] for v in base.values())
    best_fine = max(v["calibration_success"] for v in fine.values())
    return {"base": base, "doubled": fine, "moves": moves, "ceiling_move": best_fine - best,
            "seconds": time.perf_counter() - began}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--out", default="results/blind_grid_check.json")
    args = parser.parse_args()
    grids = BlindGrids()
    key = {"trials": args.trials, "grids": asdict(grids)}
    done = read_json(args.out) or {}
    results = done.get("tasks", {}) if done.get("key") == key else {}
    for name in tqdm([t for t in args.tasks if t not in results], desc="tasks", disable=None):
        results[name] = check(name, args.trials, grids)
        write_json(args.out, {"key": key, "tasks": results})
    print("| task | family | best, default grid | best, doubled | move (points) |\n|---|---|---|---|---|")
    for name in args.tasks:
        r = results[name]
        for family, move in r["moves"].items():
            print(f"| `{name}` | {family} | {r['base'][family]['calibration_success']:.1%} | "
                  f"{r['doubled'][family]['calibration_success']:.1%} | {100 * move:+.1f} |")
        print(f"| `{name}` | **best of the three** | | | **{100 * r['ceiling_move']:+.1f}** ({r['seconds']:.0f} s) |")
    worst = max(abs(results[n]["ceiling_move"]) for n in args.tasks)
    print(f"largest move of a task's blind best: {100 * worst:.1f} points (rule: < 2) -> {args.out}")


if __name__ == "__main__":
    main()
