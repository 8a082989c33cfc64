"""Monte Carlo evaluation on the batched core, with common random numbers.

``evaluate(policies, config, trials=200, seed=0)`` runs every trial of a policy at once (B = trials
worlds). Trial i uses world seed ``seed + i`` for every policy, so all policies meet the same plume
realisation and the same start in trial i (the plume does not depend on the robots), and two policies
can be compared trial by trial (``paired_test``). The plume of the trials is simulated once and replayed
for every policy (``RecordedPlume``).

Metrics follow the paper: success rate (Wilson 95 % interval); steps of the successful trials and their
distance overhead (travelled distance / straight-line distance from start to stop), each as median,
quartiles and mean with a 95 % t-interval; plus time to source (s). With several robots or sources also
the fraction of sources found, the steps to the first and to the last source, and success per robot.
A trial succeeds when every source is found; its steps are those until the last source was found, and
its overhead is that of the robot that found it (for N = K = 1: the robot's own steps and overhead).
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats
from tqdm.auto import tqdm

from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.rollout import rollout
from odor_marl.io import atomic_path, write_json
from odor_marl.plume.factory import make_plume
from odor_marl.plume.protocol import PlumeModel
from odor_marl.plume.recorded import RecordedPlume
from odor_marl.plume.tiled import TiledPlume
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.core import FOUND, STATUS, SearchCore


@dataclass
class Trials:
    """Raw outcome of B trials of one policy: arrays (B, N) per robot, (B, K) per source."""

    seeds: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    path: np.ndarray
    straight: np.ndarray
    found_by: np.ndarray
    found_step: np.ndarray
    trajectory: np.ndarray | None  # (T + 1, B, N, 2) when recorded

    @classmethod
    def concat(cls, parts: list[Trials]) -> Trials:
        """The trials of ``parts`` in order; trajectories are padded with each robot's last position."""
        fields = ("seeds", "status", "steps", "path", "straight", "found_by", "found_step")
        joined = {f: np.concatenate([getattr(p, f) for p in parts]) for f in fields}
        trajectory = None
        if all(p.trajectory is not None for p in parts):
            length = max(len(p.trajectory) for p in parts)
            trajectory = np.concatenate([np.concatenate([p.trajectory, np.repeat(p.trajectory[-1:], length - len(
                p.trajectory), axis=0)]) for p in parts], axis=1)  # fmt: skip
        return cls(**joined, trajectory=trajectory)

    @property
    def success(self) -> np.ndarray:
        """(B,) a trial succeeds when every source is found (N = K = 1: the robot reached the source)."""
        return (self.found_by >= 0).all(axis=1)

    @property
    def any_success(self) -> np.ndarray:
        """(B,) at least one source was found."""
        return (self.found_by >= 0).any(axis=1)

    @property
    def finder(self) -> np.ndarray:
        """(B,) the robot that found the last source found (-1 where none was found)."""
        last = np.argmax(self.found_step, axis=1)
        return self.found_by[np.arange(len(last)), last]

    @property
    def finish_steps(self) -> np.ndarray:
        """(B,) steps until every source was found; NaN for trials that did not succeed."""
        return np.where(self.success, self.found_step.max(axis=1), np.nan)

    @property
    def overhead(self) -> np.ndarray:
        """(B,) distance overhead of the finder of the last source; NaN for trials that did not succeed."""
        rows, robot = np.arange(len(self.seeds)), np.maximum(self.finder, 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = self.path[rows, robot] / self.straight[rows, robot]
        return np.where(self.success, ratio, np.nan)


#: Trials per recorded plume when a study records many (~170 MB each at the paper's settings).
RECORD_BATCH = 200


def record_plume(config: SearchConfig, trials: int, seed: int = 0) -> PlumeModel:
    """The plume of trials seed, ..., seed + trials - 1 in the config's model: the filament model's
    realisations recorded at every robot step, any other model (``gaussian``, ``bank:PATH``, a registered
    one) built and reset to those trials."""
    if config.plume.model in ("filament", "recorded"):
        plume = RecordedPlume(config.plume_domain, trials, config.max_steps, config.step_duration)
    else:
        plume = make_plume(config.plume_domain, trials, config.max_steps, config.step_duration)
    plume.reset(seed=seed + np.arange(trials) + config.seed_offset)
    return plume


def record_batches(config: SearchConfig, trials: int, first: int = 0) -> Iterator[tuple[int, RecordedPlume]]:
    """(first trial, plume) of trials first, ..., first + trials - 1 recorded in batches of ``RECORD_BATCH``,
    each recorded when it is reached (``list(...)`` keeps them all)."""
    for s in range(first, first + trials, RECORD_BATCH):
        yield s, record_plume(config, min(RECORD_BATCH, first + trials - s), s)


def run_trials(
    controller: Controller, config: SearchConfig, trials: int, seed: int = 0, record: bool = False,
    progress: bool = False, plume: PlumeModel | None = None, copies: int = 1,
) -> Trials:  # fmt: skip
    """All trials of one controller at once on a ``SearchCore`` of B = copies x trials worlds.

    ``plume``: a plume model of these trials to use instead of a fresh one (e.g. ``record_plume``'s).
    ``copies``: run every trial ``copies`` times in one batch (world c * trials + i plays trial i, over a
    ``TiledPlume``), for a controller whose parameters differ per world (a search's candidates); the
    result's arrays then have c * trials + i rows.
    """
    config = replace(config, action_model=controller.action_model)
    if copies > 1:
        plume = TiledPlume(record_plume(config, trials, seed) if plume is None else plume, copies)
    core = SearchCore(config, batch_size=copies * trials, plume=plume)
    seeds = np.tile(seed + np.arange(trials), copies)
    controller.reset(copies * trials, config.n_robots)
    path = []
    bar = tqdm(total=config.max_steps, desc=type(controller).__name__, disable=None if progress else True, leave=False)
    for _ in rollout(core, controller.act, seeds):
        if record:
            path.append(core.pos.copy())
        bar.update()
    bar.close()
    straight, _ = core.distance_overhead()
    trajectory = np.array([core.start, *path]) if record else None
    return Trials(seeds, core.status.copy(), core.steps.copy(), core.path.copy(), straight, core.found_by.copy(),
                  core.found_step.copy(), trajectory)  # fmt: skip


def median_success_trial(trials: Trials) -> int:
    """Index of the successful trial with the median number of steps (the "typical" trial of Figure 6);
    trial 0 if none succeeded."""
    solved = np.flatnonzero(trials.success)
    return int(solved[np.argsort(trials.finish_steps[solved])[len(solved) // 2]]) if solved.size else 0


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))


def describe(values: np.ndarray) -> dict[str, float]:
    """Median, quartiles, mean and its 95 % t-interval (NaN where there are too few values)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {k: float("nan") for k in ("n", "median", "q1", "q3", "mean", "mean_low", "mean_high")} | {"n": 0}
    half = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size) if v.size > 1 else float("nan")
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"n": int(v.size), "median": float(med), "q1": float(q1), "q3": float(q3), "mean": float(v.mean()),
            "mean_low": float(v.mean() - half), "mean_high": float(v.mean() + half)}  # fmt: skip


def metrics(trials: Trials, config: SearchConfig) -> dict[str, Any]:
    """The paper's metrics (and the multi-robot ones) of one policy's trials."""
    ok = trials.success
    n = ok.size
    k = int(ok.sum())
    steps = trials.finish_steps[ok]
    out = {
        "trials": n,
        "success_rate": k / n,
        "success_ci": wilson_interval(k, n),
        "steps": describe(steps),
        "distance_overhead": describe(trials.overhead[ok]),
        "time_to_source_s": describe(steps * config.step_duration),
    }
    found = trials.found_by >= 0  # the multi-robot figures (for N = K = 1 they repeat the ones above)
    out["sources_found_fraction"] = float(found.mean())
    out["steps_to_first_source"] = describe(np.where(found, trials.found_step, np.inf).min(axis=1))
    out["steps_to_all_sources"] = describe(trials.finish_steps)
    out["robot_success_rate"] = float((trials.status == FOUND).mean())
    return out


def mcnemar(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """McNemar's exact two-sided test on paired successes ``a``, ``b`` (one per trial), and the 95 % Wald
    interval of the paired difference of success rates (a - b) for matched pairs."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    only_a, only_b, n = int((a & ~b).sum()), int((~a & b).sum()), a.size
    p = stats.binomtest(only_a, only_a + only_b, 0.5).pvalue if only_a + only_b else 1.0
    diff = (only_a - only_b) / n
    half = 1.96 * np.sqrt(max(only_a + only_b - (only_a - only_b) ** 2 / n, 0.0)) / n
    ci = (max(float(diff - half), -1.0), min(float(diff + half), 1.0))
    return {"only_first_succeeded": only_a, "only_second_succeeded": only_b, "success_p_value": float(p),
            "difference": float(diff), "difference_ci": ci}  # fmt: skip


def odour_share(success: np.ndarray, masked_success: np.ndarray) -> dict:
    """A policy's odour share: its success minus its masked twin's on the same trials, the 95 % interval, McNemar's
    p, and whether it *uses odour* (share > 0 at p < 0.05)."""
    test = mcnemar(success, masked_success)
    return {"masked_success": float(np.mean(masked_success)), "odour_share": test["difference"],
            "odour_share_ci": test["difference_ci"], "odour_share_p": test["success_p_value"],
            "uses_odour": bool(test["difference"] > 0 and test["success_p_value"] < 0.05)}  # fmt: skip


def paired_test(a: Trials, b: Trials) -> dict[str, float]:
    """Compare two policies on the same trials: McNemar's exact test on success, Wilcoxon's signed-rank
    test on the steps (to the last source) of the trials both solved."""
    if not np.array_equal(a.seeds, b.seeds):
        raise ValueError("paired_test needs both policies evaluated on the same trial seeds")
    both = a.success & b.success
    out = {**mcnemar(a.success, b.success), "both_succeeded": int(both.sum())}
    if both.sum() >= 10:
        da, db = a.finish_steps[both], b.finish_steps[both]
        out["steps_p_value"] = float(stats.wilcoxon(da, db).pvalue) if np.any(da != db) else 1.0
    return out


def evaluate(
    policies: dict[str, Controller], config: str | SearchConfig = "paper_test", trials: int = 200, seed: int = 0,
    progress: bool = True, reuse_plume: bool = True, record: bool = False, plume: PlumeModel | None = None,
) -> tuple[dict[str, dict], dict[str, Trials]]:  # fmt: skip
    """Metrics and raw trials of every policy, all on trial seeds seed, ..., seed + trials - 1.

    With ``reuse_plume`` the plume of the trials is simulated once, in batches of ``RECORD_BATCH`` trials,
    and replayed for every policy (identical results, one plume simulation instead of one per policy);
    pass ``plume`` (from ``record_plume``) to supply that recording yourself. ``record`` keeps trajectories.
    """
    config = make_config(config)
    if plume is not None or not reuse_plume or config.plume.model not in ("filament", "recorded"):
        batches = [(seed, trials, plume)]
    else:
        batches = ((s, p.batch_size, p) for s, p in record_batches(config, trials, seed))
    parts: dict[str, list[Trials]] = {name: [] for name in policies}
    for s, n, p in batches:
        for name, c in policies.items():
            parts[name].append(run_trials(c, config, n, s, record, progress, p))
    raw = {name: t[0] if len(t) == 1 else Trials.concat(t) for name, t in parts.items()}
    return {name: metrics(t, config) for name, t in raw.items()}, raw


def save_results(folder: str | Path, results: dict[str, dict], raw: dict[str, Trials], config: SearchConfig,
                 seed: int) -> Path:  # fmt: skip
    """``metrics.json`` (with the resolved config and seed), ``trials.csv`` (one row per policy, trial and
    robot) and ``sources.csv`` (one row per policy, trial and source: who found it, at which step)."""
    folder = Path(folder)
    write_json(folder / "metrics.json", {"config": config.to_dict(), "seed": seed, "metrics": results})
    with atomic_path(folder / "trials.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "trial", "seed", "success", "robot", "status", "steps", "path_length", "straight_line"])
        for name, t in raw.items():
            for i, n in np.ndindex(t.steps.shape):
                w.writerow([name, i, int(t.seeds[i]), int(t.success[i]), n, STATUS[t.status[i, n]], int(t.steps[i, n]),
                            f"{t.path[i, n]:.4f}", f"{t.straight[i, n]:.4f}"])  # fmt: skip
    with atomic_path(folder / "sources.csv") as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "trial", "seed", "source", "found_by", "found_step"])
        for name, t in raw.items():
            for i, k in np.ndindex(t.found_by.shape):
                w.writerow([name, i, int(t.seeds[i]), k, int(t.found_by[i, k]), int(t.found_step[i, k])])
    return folder
