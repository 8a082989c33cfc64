"""The reinforced stage's verdict over worlds: each world judged in the learning study that ran it.

    python scripts/learning_verdict.py results/learning_paper20 results/learning_team_noexit \\
        --out results/learning_verdict.md

Every world (task folder) of every study folder given is judged as ``odor-marl study learning`` judges it, from
its cached units and with the study's own reward setting (``experiments.studies.learning_report.verdict_rows``):
the best learner from the clone, whether it improves on the clone and the teacher (p < 0.05, no seed more than 5
points below its clone) and whether it reaches the CEM. Prints a markdown table and the count of worlds improved at
20 seeds or more; ``--out`` also writes the table, ``--json`` the rows. ``--arms``: instead, every arm of every
world, its success, margin over the clone and odour share (``learning_report.arm_table``).
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import sys
from pathlib import Path

from experiments.studies.learning_report import arm_table, verdict_rows, verdict_table
from odor_marl.io import atomic_path, write_json


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", type=Path, nargs="+", help="learning study folders")
    parser.add_argument("--out", type=Path, help="also write the table here (markdown)")
    parser.add_argument("--json", type=Path, help="also write the rows here")
    parser.add_argument("--arms", action="store_true", help="every arm of every world instead of the verdict")
    args = parser.parse_args(argv)
    try:
        rows = [] if args.arms else [row for study in args.studies for row in verdict_rows(study)]
        text = arm_table(args.studies) if args.arms else verdict_table(rows)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(text, end="")
    if args.out:
        with atomic_path(args.out) as tmp:
            tmp.write_text(text)
    if args.json:
        write_json(args.json, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
