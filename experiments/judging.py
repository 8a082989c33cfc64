"""Honest judging: the blind ceiling of a world and the odour share of a policy, as every report gives them.

* The **blind policies** of a world: Straight, Upwind, and the best constant action of each action model,
  Levy (mu, alpha, beta), direct (turn, step) and wind (heading offset from upwind, step), each chosen by a
  grid search (``experiments.tuning``: 1,331, 1,460 and 1,460 candidates by default, fine enough that
  doubling every axis moves no task's best by 2 points on calibration trials: ``scripts/blind_grid_check.py``)
  on calibration trials of the world (trial indices from ``odor_marl.seeds.BENCHMARK_FIRST``, which no
  test uses). Reports that also run odour-using policies with their readings masked count those masked twins
  as blind policies too (a masked policy with memory, e.g. a zigzag, is still odour-blind). The benchmark's
  **blind ceiling** is the blind policy best on its calibration trials, reported on the test trials; the
  other reports give the best blind policy on the trials they evaluate.
* A policy's **odour share** (``odor_marl.evaluation.monte_carlo.odour_share``): its success minus the success
  of the same policy with its odour readings masked (``OdourBlind``), on the same trials, with McNemar's exact
  test; a policy *uses odour* only when the share is > 0 at p < 0.05.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from baselines import Straight, Upwind
from experiments import tuning
from experiments.cache import cached_json
from odor_marl.evaluation.controller import Controller, OdourBlind
from odor_marl.evaluation.monte_carlo import odour_share, record_batches
from odor_marl.seeds import BENCHMARK_FIRST
from odor_marl.world.actions import LEVY_BOUNDS
from odor_marl.world.config import SearchConfig
from odor_marl.world.observations import odour_columns

#: The blind policies' names, in report order.
BLIND = ("straight", "upwind", "blind levy", "blind direct", "blind wind")
#: The constant families of the blind search: name -> controller from parameter rows (``experiments.tuning``).
CONSTANTS = {"blind levy": tuning.constant_levy, "blind direct": tuning.constant_direct,
             "blind wind": tuning.constant_wind}  # fmt: skip


def masked(name: str) -> str:
    """The report name of ``name`` with its odour readings masked."""
    return f"{name} (odour masked)"


@dataclass(frozen=True)
class BlindGrids:
    """The blind search's grid sizes: ``levy_steps`` per Levy axis; ``turns`` x ``steps`` for the direct and the
    wind model (``experiments.tuning.levy_grid`` and ``direct_grid``)."""

    levy_steps: int = 11
    turns: int = 73
    steps: int = 20

    def grids(self) -> dict[str, np.ndarray]:
        angles = tuning.direct_grid(self.turns, self.steps)
        return {"blind levy": tuning.levy_grid(self.levy_steps), "blind direct": angles, "blind wind": angles}

    def doubled(self) -> BlindGrids:
        """Every axis twice as fine, the old points among the new ones (n -> 2n - 1)."""
        return BlindGrids(2 * self.levy_steps - 1, 2 * self.turns - 1, 2 * self.steps)


def search_blind(config: SearchConfig, trials: int = 200, grids: BlindGrids = BlindGrids(),
                 plumes: list | None = None) -> dict:  # fmt: skip
    """The best constant action of each model on ``trials`` calibration trials: {"blind levy" | "blind direct" |
    "blind wind": {"params", "calibration_success", "candidates"}}. ``plumes``: those trials' recorded batches,
    when the caller shares them."""
    return _best_of_each(CONSTANTS, grids.grids(), config, trials, plumes)


def _best_of_each(makers: dict, grids: dict[str, np.ndarray], config: SearchConfig, trials: int,
                  plumes: list | None) -> dict:  # fmt: skip
    """Per family ``name``: the row of ``grids[name]`` whose controllers (``makers[name](rows)``) succeed most on
    ``trials`` calibration trials, {"params", "calibration_success", "candidates"}."""
    plumes = list(record_batches(config, trials, BENCHMARK_FIRST)) if plumes is None else plumes
    out = {}
    for name, grid in grids.items():
        success = tuning.score_grid(makers[name], grid, config, trials, BENCHMARK_FIRST, plumes)
        params, rate = tuning.best(grid, success)
        out[name] = {"params": params.tolist(), "calibration_success": rate, "candidates": len(grid)}
    return out


def blind_policies(chosen: dict) -> dict[str, Controller]:
    """Straight, Upwind and the chosen constant actions (``search_blind``'s result) as controllers."""
    return {"straight": Straight(), "upwind": Upwind(),
            **{name: make(np.array(chosen[name]["params"])) for name, make in CONSTANTS.items()}}


def cached_blind_search(path: str | Path, config: SearchConfig, trials: int = 200) -> dict:
    """``search_blind`` on ``config``, kept in the JSON file ``path`` for this config, trial count and grids
    (searched again when the file holds no ``valid_blind_search``)."""
    key = {"config": config.to_dict(), "trials": trials, "grids": asdict(BlindGrids())}
    return cached_json(Path(path), key, "chosen", lambda: search_blind(config, trials), valid_blind_search)


def valid_blind_search(chosen: dict) -> bool:
    """Whether ``chosen`` is what ``search_blind`` writes: a Levy (mu, alpha, beta) inside ``LEVY_BOUNDS``, a
    direct and a wind (angle in [-pi, pi] rad, step in (0, 1] m), each with a calibration success in [0, 1]."""
    levy, *angled = (np.asarray(chosen[name]["params"], dtype=float) for name in CONSTANTS)
    lo, hi = np.array(LEVY_BOUNDS, dtype=float).T
    rates = [float(chosen[name]["calibration_success"]) for name in CONSTANTS]
    return (levy.shape == (3,) and bool(((lo <= levy) & (levy <= hi)).all())
            and all(a.shape == (2,) and abs(a[0]) <= np.pi and 0.0 < a[1] <= 1.0 for a in angled)
            and all(0.0 <= r <= 1.0 for r in rates))  # fmt: skip


#: The position-aware blind families (``baselines.sweep``): name -> maker of controllers from a config's arena.
POSITIONED = {"lawnmower": tuning.lawnmower, "billiard": tuning.billiard}


def positioned_grids() -> dict[str, np.ndarray]:
    """The position-aware blind search's candidates: lawnmowers (lane 2-32 m, upwind or downwind, either side
    first, wall margin 0.5-5 m: 192) and billiards (every 5 degrees from upwind, the same margins: 432)."""
    margins = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)
    return {"lawnmower": tuning.product((2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0), (1.0, 0.0), (1.0, -1.0),
                                        margins),
            "billiard": tuning.product(np.radians(np.arange(-180, 180, 5)), margins)}  # fmt: skip


def search_positioned(config: SearchConfig, trials: int = 200, plumes: list | None = None) -> dict:
    """The best of each position-aware blind family on ``trials`` calibration trials (as ``search_blind``)."""
    makers = {name: make(config) for name, make in POSITIONED.items()}
    return _best_of_each(makers, positioned_grids(), config, trials, plumes)


def describe_positioned(policy: str, params: list[float]) -> str:
    """A chosen position-aware candidate in words: the lawnmower's lane, direction, first side and wall margin; the
    billiard's angle from upwind and margin."""
    if policy == "lawnmower":
        lane, upwind, first, margin = params
        return (f"lanes {lane:g} m, {'upwind' if upwind else 'downwind'}, {'+y' if first > 0 else '-y'} first, "
                f"margin {margin:g} m")  # fmt: skip
    angle, margin = params
    return f"{np.degrees(angle):+.0f} deg from upwind, margin {margin:g} m"


def positioned_policies(config: SearchConfig, chosen: dict) -> dict[str, Controller]:
    """The chosen position-aware blind policies (``search_positioned``'s result) as controllers."""
    return {name: make(config)(np.array(chosen[name]["params"])) for name, make in POSITIONED.items()}


def ceiling(blind_success: dict[str, float]) -> dict:
    """The best of the blind policies' success rates: {"policy", "success"}."""
    best = max(blind_success, key=blind_success.get)
    return {"policy": best, "success": float(blind_success[best])}


def with_masked_twins(policies: dict[str, Controller], config: SearchConfig) -> dict[str, Controller]:
    """The policies, then each one's masked twin (``masked(name)``: the policy with its odour readings replaced by
    a never-smelling robot's, ``OdourBlind``), to run on the same trials."""
    columns = odour_columns(config)
    return {**policies, **{masked(name): OdourBlind(c, columns) for name, c in policies.items()}}


def judge_odour(success: dict[str, np.ndarray], policies: Iterable[str], blind: Iterable[str]) -> tuple[dict, dict]:
    """The judged evaluation of every report: per policy its odour share against its masked twin on the same
    trials (``success``: per-trial outcomes by name, twins included), and the blind ceiling, the best of the
    ``blind`` policies and of every policy's masked twin."""
    policies = list(policies)
    shares = {name: odour_share(success[name], success[masked(name)]) for name in policies}
    return shares, blind_ceiling(success, policies, blind)


def blind_ceiling(success: dict[str, np.ndarray], policies: Iterable[str], blind: Iterable[str]) -> dict:
    """The best success rate of the ``blind`` policies and of every policy's masked twin (``success``: per-trial
    outcomes by name)."""
    rates = {name: float(np.mean(success[name])) for name in blind}
    return ceiling(rates | {masked(name): float(np.mean(success[masked(name)])) for name in policies})
