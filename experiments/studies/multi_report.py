"""The multi-robot study's statistics, report and figures (``odor-marl study multi``).

Per cell (N, K) and method, over seeds: the success rate (every source found), the fraction of sources
found, the success per robot (found a source), the median steps to the first and to the last source and
the median distance overhead, each as a mean with its 95 % t-interval; successes pooled over seeds with
a Wilson 95 % interval. Every method of a cell met the same trials (common random numbers).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments.paper.report import over_seeds
from odor_marl.evaluation.monte_carlo import wilson_interval
from odor_marl.io import atomic_path, write_json

FIGURES = {"success": "every source found (%)", "sources_found": "sources found (%)",
           "robot_success": "robots that found a source (%)", "first_source_steps": "steps to the first source",
           "all_sources_steps": "steps to the last source", "overhead": "distance overhead"}  # fmt: skip
_PICK = {"success": lambda m: m["success_rate"], "sources_found": lambda m: m["sources_found_fraction"],
         "robot_success": lambda m: m["robot_success_rate"],
         "first_source_steps": lambda m: m["steps_to_first_source"]["median"],
         "all_sources_steps": lambda m: m["steps_to_all_sources"]["median"],
         "overhead": lambda m: m["distance_overhead"]["median"]}  # fmt: skip


def summarise_multi(units: dict[tuple[int, int, int], dict], cfg) -> dict:
    """{"cells": {"N{n}_K{k}": {method: {figure: over_seeds, "pooled": {...}}}}, "config": ...}."""
    cells, cost, ceilings = {}, {}, {}
    for n in cfg.robots:
        for k in cfg.sources:
            seeds = [units[(n, k, s)] for s in range(cfg.seeds)]
            row = {}
            for method in seeds[0]["metrics"]:
                row[method] = {f: over_seeds([pick(u["metrics"][method]) for u in seeds]) for f, pick in _PICK.items()}
                pooled = np.concatenate([u["outcomes"][method] for u in seeds])
                row[method]["pooled"] = {"successes": int(pooled.sum()), "trials": int(pooled.size),
                                         "ci": list(wilson_interval(int(pooled.sum()), int(pooled.size)))}  # fmt: skip
                if "odour_share" in seeds[0]:
                    row[method]["odour_share"] = over_seeds([u["odour_share"][method]["odour_share"] for u in seeds])
            cells[f"N{n}_K{k}"] = row
            if "blind_ceiling" in seeds[0]:
                ceilings[f"N{n}_K{k}"] = over_seeds([u["blind_ceiling"]["success"] for u in seeds])
            seconds = [u["seconds"] for u in seeds if "seconds" in u]
            if seconds:
                cost[f"N{n}_K{k}"] = float(np.mean(seconds))
    return {"cells": cells, "robots": list(cfg.robots), "sources": list(cfg.sources), "seeds": cfg.seeds,
            "unit_seconds": cost, "blind_ceilings": ceilings}  # fmt: skip


def _cell(c: dict, pct: bool) -> str:
    if not np.isfinite(c["mean"]):
        return "-"
    scale = 100 if pct else 1
    text = f"{scale * c['mean']:.1f}" if pct else f"{c['mean']:.1f}"
    return text if c["ci_half"] is None else text + f" +- {scale * c['ci_half']:.1f}"


#: The N = K = 1 cell's methods and the reproduction's models they correspond to.
PAPER_CASE = {"teacher": "teacher", "upwind": "Upwind", "straight": "Straight", "bc": "supervised only",
              "bc + iddpg (shared)": "supervised + RL", "rl only": "RL only"}  # fmt: skip


def markdown(summary: dict, cfg, reproduction: dict | None = None) -> str:
    """The report: a table per figure and K (methods x N), and, given a reproduction's ``summary.json`` of
    the same world, the N = K = 1 cell beside it."""
    lines = [f"# Multi-robot, multi-source study: `{cfg.world}` world, robots {list(cfg.robots)}, sources "
             f"{list(cfg.sources)}, {cfg.seeds} seeds, {cfg.test_trials} test trials per cell and seed, "
             f"{cfg.episodes} RL episodes\n",
             "Means over seeds with 95 % t-intervals (none with one seed). Success: every source found; the "
             "pooled Wilson intervals are in summary.json.\n"]  # fmt: skip
    if reproduction is not None and "N1_K1" in summary["cells"]:
        lines += _paper_case(summary["cells"]["N1_K1"], reproduction, cfg)
    for figure, label in FIGURES.items():
        for k in summary["sources"]:
            lines.append(f"## {label}, K = {k}\n")
            lines.append("| method | " + " | ".join(f"N = {n}" for n in summary["robots"]) + " |")
            lines.append("|---|" + "---|" * len(summary["robots"]))
            methods = summary["cells"][f"N{summary['robots'][0]}_K{k}"]
            for method in methods:
                cells = [summary["cells"][f"N{n}_K{k}"][method][figure] for n in summary["robots"]]
                pct = figure in ("success", "sources_found", "robot_success")
                lines.append(f"| {method} | " + " | ".join(_cell(c, pct) for c in cells) + " |")
            lines.append("")
    if summary.get("blind_ceilings"):
        for k in summary["sources"]:
            lines.append(f"## Odour share (points: success minus the same method with its readings masked), K = {k}\n")
            lines.append("| method | " + " | ".join(f"N = {n}" for n in summary["robots"]) + " |")
            lines.append("|---|" + "---|" * len(summary["robots"]))
            for method in summary["cells"][f"N{summary['robots'][0]}_K{k}"]:
                cells = [summary["cells"][f"N{n}_K{k}"][method]["odour_share"] for n in summary["robots"]]
                lines.append(f"| {method} | " + " | ".join(_cell(c, True) for c in cells) + " |")
            ceilings = [summary["blind_ceilings"][f"N{n}_K{k}"] for n in summary["robots"]]
            lines.append("| **blind ceiling** (Straight, Upwind, every masked method) | "
                         + " | ".join(_cell(c, True) for c in ceilings) + " |")  # fmt: skip
            lines.append("")
    if summary.get("unit_seconds"):
        lines.append("## Cost: wall seconds per unit (one cell and seed, every method), mean over seeds\n")
        lines.append("| K | " + " | ".join(f"N = {n}" for n in summary["robots"]) + " |")
        lines.append("|---|" + "---|" * len(summary["robots"]))
        for k in summary["sources"]:
            times = [summary["unit_seconds"].get(f"N{n}_K{k}") for n in summary["robots"]]
            lines.append(f"| {k} | " + " | ".join("-" if t is None else f"{t:.0f}" for t in times) + " |")
        lines.append("")
    return "\n".join(lines)


def _paper_case(cell: dict, reproduction: dict, cfg) -> list[str]:
    """The N = K = 1 cell (the reproduction's world, with this study's budgets) beside the reproduction
    (``{"summary": its summary.json, "config": its config.json}``): pooled success, Wilson 95 % intervals."""
    r = reproduction["config"]
    lines = ["## The paper's case, N = K = 1, against the reproduction\n",
             f"The same world and test preset; this study trains {cfg.episodes} episodes ({cfg.worlds} worlds at "
             f"once) from {cfg.teacher_trials} teacher trials and tests {cfg.test_trials} trials per seed, the "
             f"reproduction {r['train']['episodes']} episodes ({r['train']['worlds']} at once) from "
             f"{r['reproduce']['teacher_trials']} teacher trials on {r['reproduce']['test_trials']} "
             f"{r['reproduce']['trials']} trials per seed. The baselines should agree within their intervals; the "
             "learned methods show what the study's budget costs.\n",
             "| method | this study | reproduction (its model) |", "|---|---|---|"]  # fmt: skip
    table = reproduction["summary"]["table"]
    for method, model in PAPER_CASE.items():
        if method not in cell or model not in table:
            continue
        mine, theirs = cell[method]["pooled"], table[model]["pooled"]
        lines.append(f"| {method} | {_pooled(mine)} | {_pooled(theirs)} ({model}) |")
    return [*lines, ""]


def _pooled(p: dict) -> str:
    lo, hi = p["ci"]
    return f"{100 * p['successes'] / p['trials']:.1f} % ({100 * lo:.1f}-{100 * hi:.1f}), {p['trials']} trials"


def write_outputs(out: Path, summary: dict, cfg, reproduction: dict | None = None) -> None:
    from experiments.figures import plot_multi

    write_json(out / "summary.json", summary)
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(markdown(summary, cfg, reproduction))
    for figure in ("success", "first_source_steps"):
        plot_multi(summary, figure, FIGURES[figure], out / f"fig_multi_{figure}.png")
