"""``odor-marl study ablations``: which changes to the reinforced stage help, each a ``--set`` away.

Every variant (``experiments.paper.variants``) runs the whole protocol (``experiments.paper.reproduce``) on the same
seeds in the same world, on validation trials by default (``odor_marl.seeds``): a variant chosen here is
then reported on the test trials it never saw (``odor-marl reproduce --variant NAME``).

A variant is *stable* when no seed ends supervised + RL more than 5 points below its clone, and it
*helps* when it is stable and supervised + RL beats both the clone and Upwind with p < 0.05 (paired
t-tests over seeds).
"""

from __future__ import annotations

import json
import time
from argparse import Namespace
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from experiments.executor import Shared, run_units
from experiments.learning_settings import AblationConfig, default_tree
from experiments.paper.report import over_seeds, paired_over_seeds
from experiments.paper.reproduce import reproduce
from experiments.paper.variants import VARIANTS
from experiments.settings import apply
from experiments.study import study_tree
from odor_marl.io import atomic_path, write_json


def folder_name(variant: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in variant).strip("_").lower()


def ablations(out: str | Path, cfg: AblationConfig, log: Callable[[str], None] = print) -> dict:
    """Run every variant's protocol into ``out/<variant>/`` (cached and resumable like ``reproduce``) and
    compare them; writes ``ablations.json``, ``ablations.md`` and ``fig_ablations.png``."""
    out = Path(out)
    shared = Shared((cfg, log if cfg.backend == "sequential" else None))  # on Ray a log would go nowhere
    units = [(str(out), v, shared) for v in cfg.variants]
    done = run_units(_variant, units, cfg.backend, cfg.address, label=lambda u: u[1], log=log)
    rows = {u[1]: done[u] for u in units}
    result = {"config": asdict(cfg), "variants": VARIANTS, "rows": rows}
    write_json(out / "ablations.json", result)
    with atomic_path(out / "ablations.md") as tmp:
        tmp.write_text(table(rows, cfg))
    from experiments.figures import plot_ablations

    plot_ablations({v: json.loads((out / folder_name(v) / "summary.json").read_text())["curve"] for v in rows},
                   out / "fig_ablations.png")  # fmt: skip
    return result


def _variant(out: str, variant: str, shared: Shared) -> dict:
    """One variant's protocol into ``out/<variant>/`` (a unit of ``experiments.executor``; ``shared``: the
    study's config and log) and its row."""
    cfg, log = shared.value
    tree = apply(default_tree(), {**dict(cfg.base), "world": cfg.world, "reproduce.trials": cfg.trials})
    tree = apply(tree, VARIANTS[variant])
    say = (lambda msg: log(f"{variant}: {msg}")) if log is not None else (lambda *_: None)
    reproduce(Path(out) / folder_name(variant), cfg.seeds, tree, log=say, runs_per_process=cfg.runs_per_process)
    return compare(json.loads((Path(out) / folder_name(variant) / "summary.json").read_text()))


def compare(summary: dict) -> dict:
    """One variant's row: final successes over seeds, its worst seed against the clone, and paired tests."""
    success = {label: row["success"]["per_seed"] for label, row in summary["table"].items()}
    final, clone = np.array(success["supervised + RL"]), np.array(success["supervised only"])
    vs_clone = paired_over_seeds(final, clone)
    vs_upwind = paired_over_seeds(final, success["Upwind"])
    worst = float((final - clone).min())
    helps = worst >= -0.05 and all(t["p_value"] is not None and t["p_value"] < 0.05 and t["mean"] > 0
                                   for t in (vs_clone, vs_upwind))  # fmt: skip
    odour = summary["odour_use"]["supervised + RL"]
    return {"supervised + RL": over_seeds(final.tolist()), "RL only": over_seeds(success["RL only"]),
            "clone": over_seeds(clone.tolist()), "Upwind": over_seeds(success["Upwind"]),
            "Straight": over_seeds(success["Straight"]), "worst_vs_clone": worst, "stable": worst >= -0.05,
            "vs_clone": vs_clone, "vs_upwind": vs_upwind, "vs_straight": paired_over_seeds(final, success["Straight"]),
            "rl_only_vs_upwind": paired_over_seeds(success["RL only"], success["Upwind"]),
            "odour_blind": odour["blind_success"], "odour_gain": odour["mcnemar"]["difference"],
            "helps": helps}  # fmt: skip


def _cell(c: dict) -> str:
    return f"{100 * c['mean']:.1f}" + ("" if c["ci_half"] is None else f" +- {100 * c['ci_half']:.1f}")


def _diff(t: dict) -> str:
    p = "-" if t["p_value"] is None else f"{t['p_value']:.2g}"
    return f"{100 * t['mean']:+.1f} (p = {p})"


def table(rows: dict, cfg: AblationConfig) -> str:
    lines = [f"# Ablations of the reinforced stage: `{cfg.world}`, {cfg.seeds} seeds, {cfg.trials} trials\n",
             "| variant | supervised + RL (%) | RL only (%) | clone (%) | worst seed vs clone | supervised + RL vs "
             "clone | vs Upwind | vs Straight | RL only vs Upwind | odour's share | stable | helps |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for v, r in rows.items():
        lines.append(f"| {v} | {_cell(r['supervised + RL'])} | {_cell(r['RL only'])} | {_cell(r['clone'])} | "
                     f"{100 * r['worst_vs_clone']:+.1f} | {_diff(r['vs_clone'])} | {_diff(r['vs_upwind'])} | "
                     f"{_diff(r['vs_straight'])} | {_diff(r['rl_only_vs_upwind'])} | {100 * r['odour_gain']:+.1f} | "
                     f"{'yes' if r['stable'] else 'no'} | {'**yes**' if r['helps'] else 'no'} |")  # fmt: skip
    first = next(iter(rows.values()))
    lines.append(f"\nMeans over seeds with 95 % t-intervals; differences in points with paired t-tests over seeds. "
                 f"Null models, the same in every variant: Upwind {_cell(first['Upwind'])} %, Straight "
                 f"{_cell(first['Straight'])} %. Odour's share: supervised + RL's success minus that of the same "
                 "actors with their readings masked (pooled trials). Stable: no seed ends more than 5 points below "
                 "its clone. Helps: stable, and above the clone and Upwind with p < 0.05.")  # fmt: skip
    return "\n".join(lines) + "\n"


def run_study(args: Namespace) -> str:
    """``odor-marl study ablations``: every variant into its folder; its Markdown table."""
    tree, out = study_tree(args, {"ablations": AblationConfig()})
    t0 = time.perf_counter()
    ablations(out, tree["ablations"])
    return (Path(out) / "ablations.md").read_text() + f"\ndone in {time.perf_counter() - t0:.0f} s -> {out}"


__all__ = ["AblationConfig", "ablations", "compare", "folder_name", "table"]
