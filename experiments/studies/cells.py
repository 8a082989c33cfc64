"""Monte Carlo cells: the success of a few controllers in one world, on trials shared by every cell.

A study (the world's calibration, the sensitivity map) evaluates controllers over many variants of the
paper's world. Every cell runs the same trial seeds, so the cells differ only in the world (common
random numbers); each batch of trials records its plume once and replays it for every controller.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from experiments.judging import BLIND, judge_odour, with_masked_twins
from odor_marl import numerics
from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.monte_carlo import record_batches, run_trials, wilson_interval
from odor_marl.io import write_json
from odor_marl.world.config import SearchConfig

#: Where the wind direction is measured (m): the middle of the 20 m the robots travel upwind.
WIND_PROBE = (15.0, 0.0)


def wind_directions(plume, config: SearchConfig) -> np.ndarray:
    """(T + 1, B) wind direction (deg, the direction it blows towards) at ``WIND_PROBE`` at every step."""
    probe = np.broadcast_to(np.array([WIND_PROBE]), (plume.batch_size, 1, 2))
    plume.reset(seed=plume.seeds)
    out = []
    for step in range(config.max_steps + 1):
        if step:
            plume.advance(config.step_duration)
        wind = plume.wind_at(probe)[:, 0]
        out.append(np.degrees(np.arctan2(wind[:, 1], wind[:, 0])))
    return np.array(out)


def evaluate_cell(config: SearchConfig, policies: dict[str, Controller], trials: int, first_trial: int) -> dict:
    """Per policy the success rate and its Wilson 95 % interval on trials ``first_trial`` onwards, the
    per-trial outcomes (for paired tests across cells), its odour share (against itself with its readings
    masked, McNemar; ``experiments.judging``); the cell's blind ceiling (the best of Straight and Upwind where
    they are among the policies, and every masked twin); and the wind-direction std over all trials and steps."""
    runs = with_masked_twins(policies, config)
    success = {name: [] for name in runs}
    directions = []
    for start, plume in record_batches(config, trials, first_trial):
        n = plume.batch_size
        for name, controller in runs.items():
            success[name].append(run_trials(controller, config, n, start, plume=plume).success)
        directions.append(wind_directions(plume, config))
    out = {"trials": trials, "wind_dir_std_deg": float(np.concatenate(directions, axis=1).std()), "policies": {}}
    wins = {name: np.concatenate(parts) for name, parts in success.items()}
    shares, out["blind_ceiling"] = judge_odour(wins, policies, [n for n in policies if n in BLIND])
    for name in policies:
        ci = wilson_interval(int(wins[name].sum()), trials)
        out["policies"][name] = {"success_rate": float(wins[name].mean()), "success_ci": ci,
                                 "outcomes": wins[name].astype(int).tolist(), **shares[name]}  # fmt: skip
    return out


def valid_cell(cell, policies: list[str], trials: int) -> bool:
    """Whether a cached cell is what ``evaluate_cell`` writes for these policies and trials: per policy
    ``trials`` outcomes of 0 or 1 whose mean is its success rate, a Wilson interval around it, an odour
    share in [-1, 1], a blind ceiling in [0, 1] and a wind-direction std in [0, 180] degrees; a cell edited by hand
    or damaged is recomputed rather than reported."""
    try:
        if not isinstance(cell.get("config"), dict) or cell["trials"] != trials:
            return False
        for name in policies:
            p = cell["policies"][name]
            wins = np.asarray(p["outcomes"], float)
            rate, (lo, hi) = float(p["success_rate"]), (float(x) for x in p["success_ci"])
            if wins.shape != (trials,) or not np.isin(wins, (0.0, 1.0)).all() or rate != wins.mean():
                return False
            if not (0.0 <= lo <= rate <= hi <= 1.0) or not -1.0 <= float(p["odour_share"]) <= 1.0:
                return False
        spread = float(cell["wind_dir_std_deg"])  # deg: a std, finite and at most the 180 degrees of a circle
        return 0.0 <= float(cell["blind_ceiling"]["success"]) <= 1.0 and 0.0 <= spread <= 180.0
    except (KeyError, TypeError, ValueError, AttributeError):
        return False


def run_cells(path: str | Path, settings: dict, cells: dict[str, SearchConfig], policies: dict[str, Controller],
              trials: int, first_trial: int, progress: bool = True) -> dict[str, dict]:  # fmt: skip
    """``evaluate_cell`` for every cell, saved to ``path`` after each one; a rerun with the same
    ``settings`` (plain data) and controllers skips the cells already there with the same world, so an
    interrupted study resumes and a changed one recomputes what changed."""
    path = Path(path)
    settings = json.loads(json.dumps({**settings, "policies": list(policies), "judged": True,
                                      "numerics": numerics.record()}))  # fmt: skip
    done: dict[str, dict] = {}
    try:
        saved = json.loads(path.read_text()) if path.exists() else None
    except ValueError:  # a damaged cache is recomputed
        saved = None
    if isinstance(saved, dict) and saved.get("settings") == settings and isinstance(saved.get("cells"), dict):
        done = {k: v for k, v in saved["cells"].items() if valid_cell(v, list(policies), trials)}
    for label, config in tqdm(cells.items(), desc="cells", disable=None if progress else True):
        if label not in done or done[label]["config"] != json.loads(json.dumps(config.to_dict())):
            done[label] = {"config": config.to_dict(), **evaluate_cell(config, policies, trials, first_trial)}
            write_json(path, {"settings": settings, "cells": done})
    return json.loads(json.dumps({label: done[label] for label in cells}))  # the same plain data as a reread
