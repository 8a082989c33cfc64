"""Grid searches over controllers with per-world parameters, all candidates of a grid in one batch.

A candidate grid is a (C, P) array of parameter vectors and a function that turns a (B, P) array (one row
per world) into a controller. ``score_grid`` scores every candidate on the same trials (common random
numbers): the plumes are recorded once per batch of trials and every candidate reads them through a
``TiledPlume``. The grids here are the benchmark's: constant Levy, direct and wind actions (the odour-blind
policies of the blind ceiling) and surge-and-cast's parameters.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np

from baselines.constant import ConstantAction
from baselines.surge_cast import SurgeCast
from baselines.sweep import Boustrophedon, WallBilliard
from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.monte_carlo import RECORD_BATCH, record_batches, run_trials
from odor_marl.world.actions import LEVY_BOUNDS, direct_action, levy_action
from odor_marl.world.config import SearchConfig

#: Most worlds x robots one batched run of a grid holds (memory and cache size).
MAX_ROBOTS = 60_000


def product(*axes) -> np.ndarray:
    """(prod of lengths, len(axes)) every combination of the axes' values, the last axis fastest."""
    return np.array(list(itertools.product(*axes)), dtype=float)


def levy_grid(n: int = 11) -> np.ndarray:
    """n^3 constant (mu, alpha, beta), each on n even steps over its bounds (n = 11: 1,331 candidates, alpha and
    beta 0.1 apart)."""
    return product(*(np.linspace(lo, hi, n) for lo, hi in LEVY_BOUNDS))


def direct_grid(turns: int = 73, steps: int = 20) -> np.ndarray:
    """turns x steps constant (turn, step), or (offset from upwind, step) for the wind model: angles evenly over
    [-pi, pi] (0 among them for odd counts; 73: 5 degrees apart), steps evenly over (0, 1] m (20: 0.05 m apart;
    the default 1,460 candidates)."""
    return product(np.linspace(-np.pi, np.pi, turns), np.linspace(1.0 / steps, 1.0, steps))


def constant_levy(params: np.ndarray) -> ConstantAction:
    """Constant Levy actions from rows (mu, alpha, beta): (P,) for every world or (B, P) one per world."""
    return ConstantAction("levy", levy_action(params[..., 0], params[..., 1], params[..., 2]))


def constant_direct(params: np.ndarray) -> ConstantAction:
    """Constant direct actions from rows (turn in rad, step in m), (P,) or (B, P)."""
    return ConstantAction("direct", direct_action(params[..., 0], params[..., 1]))


def constant_wind(params: np.ndarray) -> ConstantAction:
    """Constant wind-model actions from rows (heading offset from upwind in rad, step in m), (P,) or (B, P)."""
    return ConstantAction("wind", direct_action(params[..., 0], params[..., 1]))


def _arena_along_the_wind(config: SearchConfig):
    """``config``'s plume, whose mean wind must blow towards +x (the walks' frame)."""
    if config.plume.wind_direction != 0.0:
        raise ValueError(f"the position-aware walks need the mean wind along +x (wind_direction = 0), got "
                         f"{config.plume.wind_direction}")  # fmt: skip
    return config.plume


def lawnmower(config: SearchConfig) -> Callable[[np.ndarray], Boustrophedon]:
    """Boustrophedon sweeps of ``config``'s arena from rows (lane spacing in m, upwind 1 or 0, first side +1 or
    -1, wall margin in m), (P,) or (B, P)."""
    p = _arena_along_the_wind(config)

    def make(params: np.ndarray) -> Boustrophedon:
        return Boustrophedon((p.x_min, p.x_max, p.y_min, p.y_max), params[..., 0], params[..., 1], params[..., 2],
                             config.max_turn, config.max_step, params[..., 3])  # fmt: skip

    return make


def billiard(config: SearchConfig) -> Callable[[np.ndarray], WallBilliard]:
    """Wall-reflecting walks of ``config``'s arena from rows (angle from upwind in rad, wall margin in m)."""
    p = _arena_along_the_wind(config)

    def make(params: np.ndarray) -> WallBilliard:
        return WallBilliard((p.x_min, p.x_max, p.y_min, p.y_max), params[..., 0], config.max_turn, config.max_step,
                            params[..., 1])  # fmt: skip

    return make


#: Surge-and-cast's search axes: detection threshold (reading units), surge steps after a detection, the
#: first sweep's steps, each sweep's growth (steps), the cast angle off upwind (rad).
SURGE_AXES = ((0.01, 0.03, 0.2), (1, 3, 8, 16), (2, 4, 8, 16), (0, 1, 4), tuple(np.radians((60, 75, 90))))


def surge_grid(axes: tuple = SURGE_AXES) -> np.ndarray:
    """Every combination of ``axes`` (the default 432 candidates)."""
    return product(*axes)


def surge_cast(params: np.ndarray) -> SurgeCast:
    """Surge-and-cast from rows (threshold, surge_steps, cast_steps, cast_growth, cast_angle), (P,) or (B, P),
    casting from the start."""
    return SurgeCast(threshold=params[..., 0], surge_steps=params[..., 1], cast_steps=params[..., 2],
                     cast_growth=params[..., 3], cast_angle=params[..., 4], cast_at_start=True)  # fmt: skip


def score_grid(make: Callable[[np.ndarray], Controller], grid: np.ndarray, config: SearchConfig, trials: int,
               first: int, plumes: list | None = None) -> np.ndarray:  # fmt: skip
    """(C, trials) bool: success of every candidate of ``grid`` on trials first, ..., first + trials - 1.

    ``plumes``: the recorded plumes of those trials in batches (``record_batches``), to share them
    between grids; recorded here otherwise."""
    plumes = list(record_batches(config, trials, first)) if plumes is None else plumes
    chunk = max(1, MAX_ROBOTS // (min(RECORD_BATCH, trials) * config.n_robots))
    out = np.zeros((len(grid), trials), dtype=bool)
    for start, plume in plumes:
        n = plume.batch_size
        for c in range(0, len(grid), chunk):
            part = grid[c : c + chunk]
            result = run_trials(make(np.repeat(part, n, axis=0)), config, n, start, plume=plume, copies=len(part))
            out[c : c + len(part), start - first : start - first + n] = result.success.reshape(len(part), n)
    return out


def best(grid: np.ndarray, success: np.ndarray) -> tuple[np.ndarray, float]:
    """The row of ``grid`` with the highest success rate (the first of ties) and that rate."""
    rates = success.mean(axis=1)
    i = int(np.argmax(rates))
    return grid[i], float(rates[i])
