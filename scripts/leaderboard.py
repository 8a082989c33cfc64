"""Write docs/leaderboard.md from the committed result files: the benchmark's baselines (the reference rows that ship
with the package) and every result in docs/leaderboard/*.json (``odor_marl.benchmark`` results on the test
trials, each checked by ``check_result``).

    python scripts/leaderboard.py            # rewrite the page
    python scripts/leaderboard.py --check    # exit 1 if the page differs from what the files say (tests/test_docs.py)
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import argparse
import json
import sys
from pathlib import Path

from odor_marl.benchmark import SUITE, check_result, reference

ROOT = Path(__file__).resolve().parents[1]
PAGE, ENTRIES = ROOT / "docs" / "leaderboard.md", ROOT / "docs" / "leaderboard"
BLIND = ("straight", "upwind", "blind levy", "blind direct", "blind wind")
STAR = " \\*"  # a task where a submitted policy uses odour

INTRO = """# Leaderboard

Success (%) on each task's 500 test trials (trials 0-499 of its `_test` preset, the benchmark's tables), every
policy on the same trials. The baselines' rows are the benchmark's (`odor-marl benchmark`, shipped as
`odor_marl/data/benchmark/reference_v0.json`); the other rows are result files in `docs/leaderboard/`, each
scored by `odor_marl.benchmark.score` and checked against the result format. Rows are ordered by their mean over
the six tasks; \\* marks a task where the policy uses odour (odour share > 0 at p < 0.05 against its masked
twin; the baselines' shares are in [Benchmark](benchmark.md)). The last row is each task's blind ceiling, the
blind policy best on the calibration trials. This page is written by `python scripts/leaderboard.py` from
those files, and a test checks that it is current.

**Add a row**: score your policy on the test trials (500 per task, the default) and write its result into
`docs/leaderboard/`, then rewrite the page:

```python
import odor_marl  # first: it pins numpy's and torch's code paths
from odor_marl.benchmark import score, write_result
from odor_marl.world.actions import levy_action


def my_policy(obs):  # {"robot_0": observation, ...} -> {"robot_0": action, ...}, Levy actions on the v0 tasks
    return {agent: levy_action(1.02, 1.0, 1.0) for agent in obs}


result = score(my_policy, tasks=["search_lateral_v0"], trials=4, name="my policy", progress=False)
write_result("my_policy.json", result)  # with trials=500 (the default) on every task: docs/leaderboard/NAME.json
```

```bash
python scripts/leaderboard.py
```

(`odor-marl --allow-import benchmark --policy module:callable --name NAME --out DIR` writes the same file as
`DIR/score.json`.) The memory MCOTSK rows are seed 0 of `odor-marl study learning`, one actor per task
(`python scripts/leaderboard_actor.py --study DIR --arm ARM --seed 0 --name NAME --out docs/leaderboard/FILE.json`
scores them and stops if their outcomes differ from the study's own); means over seeds are in [the reinforced
stage](learning.md). A result of other trials or another seed block is refused: a row must meet the same trials
as every other row.
"""


def entries(folder: Path = ENTRIES) -> list[dict]:
    """The committed results, checked: test trials, the reference's trial counts, every task of the suite."""
    ref = reference()
    out = []
    for path in sorted(folder.glob("*.json")):
        data = check_result(json.loads(path.read_text()))
        wrong = [t for t in SUITE if t not in data["tasks"]
                 or data["tasks"][t]["trials"] != ref["tasks"][t]["test_trials"]]  # fmt: skip
        if data["seed_block"] != "test" or wrong:
            raise SystemExit(f"{path}: not a result on the benchmark's test trials of every task ({wrong})")
        out.append(data)
    return out


def page() -> str:
    ref = reference()
    rows = []  # (name, kind, {task: (success, uses odour or None)})
    for policy in ref["tasks"][SUITE[0]]["policies"]:
        kind = "baseline, blind" if policy in BLIND else "baseline"
        rows.append((policy, kind, {t: (ref["tasks"][t]["policies"][policy]["success"], None) for t in SUITE}))
    for data in entries():
        rows.append((data["policy"], "submitted", {t: (data["tasks"][t]["success"], data["tasks"][t]["uses_odour"])
                                                   for t in SUITE}))  # fmt: skip
    rows.sort(key=lambda r: -sum(s for s, _ in r[2].values()) / len(SUITE))
    lines = ["| policy | kind | " + " | ".join(f"`{t}`" for t in SUITE) + " | mean |", "|---" * (len(SUITE) + 3) + "|"]
    for name, kind, cells in rows:
        shown = [f"{100 * s:.1f}{STAR if used else ''}" for s, used in cells.values()]
        mean = 100 * sum(s for s, _ in cells.values()) / len(SUITE)
        lines.append(f"| {name} | {kind} | " + " | ".join(shown) + f" | {mean:.1f} |")
    ceilings = [ref["tasks"][t]["blind_ceiling"] for t in SUITE]
    lines.append("| **blind ceiling** | | " + " | ".join(f"{100 * c['success']:.1f} ({c['policy']})" for c in ceilings)
                 + " | |")  # fmt: skip
    return INTRO + "\n" + "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="exit 1 if the page is not current")
    args = parser.parse_args()
    text = page()
    if args.check:
        if not PAGE.is_file() or PAGE.read_text() != text:
            print(f"{PAGE} is not current: run python scripts/leaderboard.py", file=sys.stderr)
            sys.exit(1)
        return
    PAGE.write_text(text)
    print(f"wrote {PAGE}")


if __name__ == "__main__":
    main()
