"""``odor-marl study calibrate``: the calibrated world's one scalar, the wind meander.

The paper's teacher succeeds in ~85 % of its test trials; ours does so only in a calmer wind than the
paper's noise gain of 5. This study evaluates the teacher on calibration trials (trial indices from
``odor_marl.seeds.WORLD_CALIBRATION_FIRST`` of the faithful test preset: no test, training or teacher
calibration trial uses them) at a grid of noise gains, fits a non-increasing curve to the success
rates (isotonic regression) and interpolates the gain where it crosses the target. The presets
``paper_calibrated`` / ``paper_calibrated_test`` carry the result (``CALIBRATED_NOISE_GAIN``, rounded to
0.1). Each gain is saved as soon as it is done, so an interrupted run resumes.
"""

from __future__ import annotations

from argparse import Namespace
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import isotonic_regression

from baselines import CONTROLLERS
from experiments.studies.cells import run_cells
from experiments.study import study_tree
from odor_marl.checks import check_int, check_number, coerce_numbers
from odor_marl.io import write_json
from odor_marl.seeds import WORLD_CALIBRATION_FIRST
from odor_marl.world.config import make_config


@dataclass(frozen=True)
class CalibrateConfig:
    """``gains`` to try on ``trials`` calibration trials of ``test_config`` for ``controller``."""

    test_config: str = "paper_test"
    controller: str = "teacher"
    target: float = 0.85
    gains: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0)
    trials: int = 1000
    first_trial: int = WORLD_CALIBRATION_FIRST

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "gains", tuple(sorted(float(g) for g in self.gains)))
        make_config(self.test_config)
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller = {self.controller!r} is not one of {sorted(CONTROLLERS)}")
        check_number("target", self.target, 0.0, 1.0, low_open=True, high_open=True)
        if len(self.gains) < 2:
            raise ValueError("gains needs at least two noise gains to interpolate between")
        for g in self.gains:
            check_number("gains", g, 0.0, 100.0)
        check_int("trials", self.trials, 1, 10**6)
        check_int("first_trial", self.first_trial, WORLD_CALIBRATION_FIRST, 10**8)


def crossing(gains: np.ndarray, success: np.ndarray, target: float) -> float | None:
    """Gain where the non-increasing (isotonic) fit of ``success`` over ``gains`` falls to ``target``:
    linear interpolation between the two grid points around it; None if the fit never crosses it."""
    fit = isotonic_regression(np.asarray(success, float), increasing=False).x
    above = np.flatnonzero(fit >= target)
    if above.size == 0 or above[-1] == len(fit) - 1:
        return None
    i = above[-1]
    return float(gains[i] + (fit[i] - target) / (fit[i] - fit[i + 1]) * (gains[i + 1] - gains[i]))


def calibrate(out: str | Path, cfg: CalibrateConfig, progress: bool = True) -> dict:
    """Run (or resume) the calibration into ``out``; writes and returns ``calibration.json``'s content."""
    out = Path(out)
    settings = asdict(cfg)
    cells = {f"{g:g}": make_config(cfg.test_config, noise_gain=g) for g in cfg.gains}
    policies = {cfg.controller: CONTROLLERS[cfg.controller]()}
    done = run_cells(out / "cells.json", settings, cells, policies, cfg.trials, cfg.first_trial, progress)
    rows = []
    for g, cell in zip(cfg.gains, done.values(), strict=True):
        result = cell["policies"][cfg.controller]
        rows.append({"noise_gain": g, "wind_dir_std_deg": cell["wind_dir_std_deg"],
                     "success_rate": result["success_rate"], "success_ci": result["success_ci"]})  # fmt: skip
    gain = crossing(np.array(cfg.gains), np.array([r["success_rate"] for r in rows]), cfg.target)
    result = {"config": settings, "rows": rows, "crossing": gain,
              "calibrated_noise_gain": None if gain is None else round(gain, 1)}  # fmt: skip
    write_json(out / "calibration.json", result)
    return result


def run_study(args: Namespace) -> str:
    """``odor-marl study calibrate``: the calibration into its folder; its table."""
    tree, out = study_tree(args, {"calibrate": CalibrateConfig()})
    cfg = tree["calibrate"]
    result = calibrate(out, cfg)
    lines = ["| noise gain | wind direction std (deg) | teacher success (Wilson 95 % CI) |", "|---|---|---|"]
    for r in result["rows"]:
        lo, hi = r["success_ci"]
        lines.append(f"| {r['noise_gain']:g} | {r['wind_dir_std_deg']:.1f} | {r['success_rate']:.1%} "
                     f"({lo:.1%}-{hi:.1%}) |")  # fmt: skip
    gain = result["calibrated_noise_gain"]
    if gain is not None:
        lines.append(f"{cfg.controller} reaches {cfg.target:.0%} at noise gain {result['crossing']:.3g} -> {gain}")
    else:
        lines.append(f"the fitted success never crosses {cfg.target:.0%} on this grid")
    return "\n".join([*lines, f"wrote {out}/calibration.json"])
