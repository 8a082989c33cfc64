"""Write the benchmark's reference rows, which ``odor_marl.benchmark.score`` sets beside a user's policy, from an
``odor-marl benchmark`` run.

    python scripts/benchmark_reference.py results/benchmark      # -> odor_marl/data/benchmark/reference_v0.json
    python scripts/benchmark_reference.py results/benchmark_k2 --update   # only the run's tasks replaced
    python scripts/benchmark_reference.py --figure docs/benchmark/fig_benchmark.png   # the rows' bar chart

Per task: the test trials, the blind ceiling and the best odour-using baseline (each chosen on the calibration
trials, with its test success, and its test outcomes where the benchmark keeps them: a masked baseline's are
not kept), and every baseline's success and outcomes (one character 0 or 1 per trial). ``--figure`` draws the
benchmark's bar chart (``plot_success``: test success with Wilson 95 % intervals) from the file at ``--out``, so
the chart follows the rows when only some tasks were re-run.
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
from pathlib import Path

from experiments.judging import BLIND
from experiments.studies.benchmark import BenchmarkConfig
from experiments.studies.benchmark_report import plot_success
from odor_marl.benchmark import REFERENCE
from odor_marl.evaluation.monte_carlo import wilson_interval
from odor_marl.io import read_json, write_json


def _row(pick: dict, policies: dict) -> dict:
    """A chosen policy with its test success and, where the benchmark keeps them, its outcomes."""
    kept = policies.get(pick["policy"])
    return {"policy": pick["policy"], "success": pick["success"], "outcomes": kept["outcomes"] if kept else None}


def figure(reference: dict, path: str) -> None:
    """The benchmark's bar chart of the reference rows (the v0 suite's blind policies hatched)."""
    defaults = BenchmarkConfig()
    tasks = {}
    for name, unit in reference["tasks"].items():
        n = unit["test_trials"]
        policies = {}
        for p, r in unit["policies"].items():
            k = r["outcomes"].count("1")
            policies[p] = {"success": k / n, "success_ci": wilson_interval(k, n)}
        tasks[name] = {"policies": policies, "blind": list(BLIND)}
    plot_success({"tasks": tasks, "config": {"ceiling_max": defaults.ceiling_max, "odour_min": defaults.odour_min}},
                 path)  # fmt: skip
    print(f"wrote {path} ({len(tasks)} tasks)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", nargs="?", help="an odor-marl benchmark folder (its benchmark.json)")
    parser.add_argument("--out", default=str(REFERENCE))
    parser.add_argument("--update", action="store_true", help="keep the other tasks' rows of the file at --out")
    parser.add_argument("--figure", default=None, help="also draw the bar chart of the file at --out here (.png)")
    args = parser.parse_args()
    if args.benchmark is None and args.figure is None:
        parser.error("give a benchmark folder, --figure, or both")
    if args.benchmark is not None:
        write_rows(args)
    if args.figure is not None:
        figure(read_json(args.out, 1 << 28), args.figure)


def write_rows(args: argparse.Namespace) -> None:
    """The reference rows of the benchmark at ``args.benchmark`` into ``args.out``."""
    result = read_json(Path(args.benchmark) / "benchmark.json", 1 << 28)
    if not isinstance(result, dict) or "tasks" not in result:
        raise SystemExit(f"{args.benchmark}/benchmark.json is not an odor-marl benchmark result")
    tasks = {}
    if args.update and Path(args.out).exists():
        tasks = dict(read_json(args.out, 1 << 28)["tasks"])
    for name, unit in result["tasks"].items():
        policies = {p: {"success": r["success"], "outcomes": "".join(str(int(o)) for o in r["outcomes"])}
                    for p, r in unit["policies"].items()}  # fmt: skip

        tasks[name] = {"test_trials": result["config"]["test_trials"], "calibration_trials":
                       result["config"]["calibration_trials"], "blind_ceiling": _row(unit["blind_ceiling"], policies),
                       "best_baseline": _row(unit["best_odour"], policies), "policies": policies}  # fmt: skip
    write_json(args.out, {"format": "odor_marl.benchmark_reference", "version": 1, "tasks": tasks})
    print(f"wrote {args.out} ({len(tasks)} tasks; {len(result['tasks'])} from {args.benchmark})")


if __name__ == "__main__":
    main()
