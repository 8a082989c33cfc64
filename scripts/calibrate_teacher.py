"""Calibrate the teacher (Fuzzy Levy Taxis): a cross-entropy search over its thresholds and rules.

    python scripts/calibrate_teacher.py                 # ~5 min on 2 cores; writes results/calibrate_teacher/
    python scripts/calibrate_teacher.py --resume        # continue an interrupted search

Each candidate is a full rule base (4 shoulder thresholds, 2 widths, 27 consequents); its score is the
success rate on ``--trials`` calibration trials of ``paper_wide_test`` (trial seeds from ``--first-seed``,
disjoint from every test seed the reproduction uses) with the plume recorded once and replayed. The
cross-entropy method keeps the best ``--elite`` of each population and refits a diagonal Gaussian to
them; the result is the last mean, rounded to the printed precision, scored again on the calibration
trials and on ``--held-out`` further trials. The tables to paste into ``baselines/fuzzy_levy_taxis.py``
are printed and saved with the history and the resolved config (``calibration.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from baselines.fuzzy_levy_taxis import CHANGE_SETS, FuzzyLevyTaxis
from experiments.studies.cem import Scorer, generation, teacher_from_vector, teacher_start
from odor_marl import make_config
from odor_marl.io import write_json


def rounded(teacher: FuzzyLevyTaxis) -> FuzzyLevyTaxis:
    """The teacher with every number at the precision the module's tables print."""

    def sig(x: float) -> float:
        return float(f"{x:.2g}")

    bounds = [tuple((sig(t), sig(w)) for t, w in b) for b in (teacher.reading_boundaries, teacher.change_boundaries)]
    rules = {
        (c, d): tuple(round(float(x), 2) for x in teacher.table[i, j])
        for i, c in enumerate(teacher.reading_sets)
        for j, d in enumerate(CHANGE_SETS)
    }
    return FuzzyLevyTaxis(bounds[0], bounds[1], rules)


def tables(teacher: FuzzyLevyTaxis) -> str:
    lines = [f"READING_BOUNDARIES = {teacher.reading_boundaries}", f"CHANGE_BOUNDARIES = {teacher.change_boundaries}"]
    lines.append("RULES = {")
    for i, c in enumerate(teacher.reading_sets):
        for j, d in enumerate(CHANGE_SETS):
            a, b, m = teacher.table[i, j]
            lines.append(f'    ("{c}", "{d}"): ({a:.2f}, {b:.2f}, {m:.2f}),')
    return "\n".join([*lines, "}"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="paper_wide_test", help="the wide box, where the teacher was calibrated")
    ap.add_argument("--trials", type=int, default=800)
    ap.add_argument("--first-seed", type=int, default=5000)
    ap.add_argument("--held-out", type=int, default=400, help="further trials, after the calibration ones")
    ap.add_argument("--iterations", type=int, default=12)
    ap.add_argument("--population", type=int, default=40)
    ap.add_argument("--elite", type=int, default=8)
    ap.add_argument("--reading-sets", type=int, choices=(2, 3), default=2, help="none/present, or none/weak/strong")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="results/calibrate_teacher")
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args()
    out = Path(args.out)
    state_path = out / "search_state.json"
    config = make_config(args.config)
    if args.trials < 1 or not 1 <= args.elite <= args.population:
        raise SystemExit("need --trials >= 1 and 1 <= --elite <= --population")

    if args.resume and state_path.exists():
        state = json.loads(state_path.read_text())
        if state["args"] != {k: v for k, v in vars(args).items() if k != "resume"}:
            raise SystemExit(f"{state_path} was made with other arguments: {state['args']}")
    else:
        mean, std = teacher_start(args.reading_sets)
        state = {"args": {k: v for k, v in vars(args).items() if k != "resume"}, "iteration": 0,
                 "mean": mean.tolist(), "std": std.tolist(), "history": []}  # fmt: skip
    score = Scorer(config, args.trials, args.first_seed)
    bar = tqdm(range(state["iteration"], args.iterations), desc="cross-entropy search", initial=state["iteration"],
               total=args.iterations, disable=None)  # fmt: skip
    for it in bar:
        candidate = lambda v: score(teacher_from_vector(v, args.reading_sets))  # noqa: E731
        mean, std, scores = generation(np.array(state["mean"]), np.array(state["std"]), candidate, args.population,
                                       args.elite, 5, args.seed, it)  # fmt: skip
        state.update(iteration=it + 1, mean=mean.tolist(), std=std.tolist())
        state["history"].append({"iteration": it, "best": float(scores.max()), "mean": float(scores.mean())})
        write_json(state_path, state)
        bar.set_postfix(best=f"{scores.max():.3f}", mean=f"{scores.mean():.3f}")

    teacher = rounded(teacher_from_vector(np.array(state["mean"]), args.reading_sets))
    held = Scorer(config, args.held_out, args.first_seed + args.trials)
    result = {"config": config.to_dict(), "args": state["args"], "history": state["history"],
              "calibration_success": score(teacher), "held_out_success": held(teacher),
              "reading_boundaries": teacher.reading_boundaries, "change_boundaries": teacher.change_boundaries,
              "rules": {f"{c}|{d}": teacher.table[i, j].tolist() for i, c in enumerate(teacher.reading_sets)
                        for j, d in enumerate(CHANGE_SETS)}}  # fmt: skip
    write_json(out / "calibration.json", result)
    print(tables(teacher))
    print(f"calibration trials: {result['calibration_success']:.1%}; held-out: {result['held_out_success']:.1%}")


if __name__ == "__main__":
    main()
