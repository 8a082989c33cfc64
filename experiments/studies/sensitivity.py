"""``odor-marl study sensitivity``: how the paper's unknowns move the success of memoryless control.

Cells, all on the same test trials (common random numbers):

- the wind meander: noise gain 1 to 5 (with the wind-direction std each gives) in the faithful start
  rectangle (``paper_test``) and in the wide box (``paper_wide_test``);
- one unknown at a time around the literal world (gain 5) and around the calibrated one: pompy's default
  noise integration (sqrt dt); 0.1 s and 0.5 s of plume per robot step (puff steps of 0.1 s); puffs kept
  on the sensor plane (no vertical dispersion); wind diffusivity 10 instead of 20 m^2/s; and pompy's
  notebook wind (k = 10 on a 21 x 21 grid), the set-up the authors' code copies; and start headings drawn
  uniformly instead of facing the source.

Controllers: the teacher, Upwind (odour-blind), Straight (blind to odour and wind: it keeps its start
heading), surge-and-cast, and an MCOTSK behaviour-cloned from the
teacher's data in the literal training world (one clone for every cell: it imitates the teacher's
function of (C_t, dC_t), which does not depend on the world).
"""

from __future__ import annotations

import time
from argparse import Namespace
from dataclasses import asdict, dataclass
from pathlib import Path

from baselines import FuzzyLevyTaxis, Straight, SurgeCast, Upwind
from experiments.studies.cells import run_cells
from experiments.study import study_tree
from mcofis.config import SupervisedConfig
from mcofis.controller import ActorController
from mcofis.supervised import train_supervised
from odor_marl.checks import check_int, coerce_numbers
from odor_marl.evaluation.datasets import collect_pairs
from odor_marl.io import write_json
from odor_marl.world.config import CALIBRATED_NOISE_GAIN, SearchConfig, make_config

BOXES = {"rectangle": "paper_test", "wide box": "paper_wide_test"}
FACTORS = {
    "sqrt_dt noise": {"noise_integration": "sqrt_dt"},
    "0.1 s per step": {"step_duration": 0.1, "puff_dt": 0.1},
    "0.5 s per step": {"step_duration": 0.5, "puff_dt": 0.1},
    "no vertical dispersion": {"vertical_dispersion": False},
    "k = 10": {"wind_diffusivity": (10.0, 10.0)},
    "k = 10, 21 x 21 grid": {"wind_diffusivity": (10.0, 10.0), "wind_grid": (21, 21)},
    "random start heading": {"start_heading": None},
}


@dataclass(frozen=True)
class SensitivityConfig:
    gains: tuple[float, ...] = (1.0, 1.5, CALIBRATED_NOISE_GAIN, 2.5, 3.0, 4.0, 5.0)
    trials: int = 200
    first_trial: int = 0
    seed: int = 0  # teacher data and behaviour cloning

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "gains", tuple(float(g) for g in self.gains))
        check_int("trials", self.trials, 1, 10**6)
        check_int("first_trial", self.first_trial, 0, 10**8)


def cells(cfg: SensitivityConfig) -> dict[str, SearchConfig]:
    """Label -> world of every cell."""
    out = {}
    for box, preset in BOXES.items():
        for g in cfg.gains:
            out[f"{box}, gain {g:g}"] = make_config(preset, noise_gain=g)
    for g in (5.0, CALIBRATED_NOISE_GAIN):
        for label, fields in FACTORS.items():
            out[f"rectangle, gain {g:g}, {label}"] = make_config("paper_test", noise_gain=g, **fields)
    return out


def sensitivity(out: str | Path, cfg: SensitivityConfig, progress: bool = True) -> dict:
    """Run (or resume) the map into ``out``: ``cells.json``, ``sensitivity.json``, the table and the figure."""
    out = Path(out)
    pairs = collect_pairs(FuzzyLevyTaxis(), make_config("paper"), 50, cfg.seed)
    clone, _ = train_supervised(pairs["state"], pairs["action"], config=SupervisedConfig(seed=cfg.seed))
    policies = {"teacher": FuzzyLevyTaxis(), "upwind": Upwind(), "straight": Straight(), "surge_cast": SurgeCast(),
                "clone": ActorController(clone)}  # fmt: skip
    done = run_cells(out / "cells.json", asdict(cfg), cells(cfg), policies, cfg.trials, cfg.first_trial, progress)
    rows = [{"cell": label, "wind_dir_std_deg": c["wind_dir_std_deg"], "blind_ceiling": c["blind_ceiling"],
             **{p: c["policies"][p]["success_rate"] for p in policies},
             "odour_share": {p: {k: c["policies"][p][k] for k in ("odour_share", "odour_share_p", "uses_odour")}
                             for p in policies}} for label, c in done.items()]  # fmt: skip
    result = {"config": asdict(cfg), "rows": rows}
    write_json(out / "sensitivity.json", result)
    from experiments.figures import plot_sensitivity

    plot_sensitivity(rows, list(policies), out / "fig_sensitivity.png")
    return result


def table(rows: list[dict], policies: list[str]) -> str:
    """The map as a Markdown table: success per policy, its odour share in points (* = uses odour: > 0 at
    p < 0.05) where it reads odour, and the cell's blind ceiling."""
    lines = ["| cell | wind direction std (deg) | " + " | ".join(policies) + " | blind ceiling |",
             "|---|---|" + "---|" * (len(policies) + 1)]  # fmt: skip

    def cell(r: dict, p: str) -> str:
        s = r["odour_share"][p]
        share = "" if p in ("upwind", "straight") else f" ({100 * s['odour_share']:+.0f}{'*' * s['uses_odour']})"
        return f"{100 * r[p]:.1f} %{share}"

    for r in rows:
        top = r["blind_ceiling"]
        lines.append(f"| {r['cell']} | {r['wind_dir_std_deg']:.1f} | " + " | ".join(cell(r, p) for p in policies)
                     + f" | {100 * top['success']:.1f} % ({top['policy']}) |")  # fmt: skip
    return "\n".join(lines)


def run_study(args: Namespace) -> str:
    """``odor-marl study sensitivity``: the map into its folder; its table."""
    tree, out = study_tree(args, {"sensitivity": SensitivityConfig()})
    cfg = tree["sensitivity"]
    t0 = time.perf_counter()
    result = sensitivity(out, cfg)
    return (table(result["rows"], ["teacher", "upwind", "straight", "surge_cast", "clone"])
            + f"\n{len(result['rows'])} cells of {cfg.trials} trials in {time.perf_counter() - t0:.0f} s -> {out}")
