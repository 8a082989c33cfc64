"""Score your own policy on the benchmark's tasks, judged as the benchmark judges its baselines.

``score(policy)`` runs ``policy`` on each task's test trials (trials 0, ..., trials - 1 of its ``_test`` preset,
the trials of the benchmark's tables; ``seed_block="calibration"``: the calibration block the benchmark tunes
its baselines on, for choosing among your own variants) and again with its odour readings masked
(``OdourBlind``), and returns a result in the format ``check_result`` validates (``FORMAT``, version
``VERSION``): per task its success with the Wilson interval, the median steps and distance overhead of the
successes, the masked success, the odour share with McNemar's exact test, every trial's outcome, and, on the
test trials, the task's blind ceiling and best baseline from the benchmark's reference file
(``odor_marl/data/benchmark/reference_v0.json``, written by ``scripts/benchmark_reference.py`` from an
``odor-marl benchmark`` run) with McNemar's test against the ceiling on the same trials. ``result_table`` writes
the standard table, ``write_result`` the JSON file.

A policy is an ``odor_marl.evaluation.controller.Controller`` (batched: ``act(obs (B, N, D), sensed)``), or a
callable from a PettingZoo observation dict ``{"robot_0": obs, ...}`` (the running robots' float32
observations) to an action dict in the task's action model (``policy_for`` wraps it; one call per world and
step, as an env would make), or a mapping from task name to either (a learned actor trained per task). Only numpy
is needed. On the v0 tasks a controller never sees its position (``Sensed.position`` is None): their source is
fixed, so a position is a map to it (a blind walk tuned to it reaches 92-100 %: ``scripts/position_blind.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from odor_marl import __version__, numerics
from odor_marl.evaluation.controller import Controller, OdourBlind, Sensed
from odor_marl.evaluation.monte_carlo import mcnemar, odour_share, run_trials, wilson_interval
from odor_marl.io import read_json, write_json
from odor_marl.seeds import BENCHMARK_FIRST, CALIBRATION_FIRST, VALIDATION_FIRST
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.observations import odour_columns
from odor_marl.world.tasks import TASKS, task

FORMAT = "odor_marl.benchmark_result"
VERSION = 1
#: The benchmark's reference rows (blind ceiling, best baseline, every baseline's test outcomes).
REFERENCE = Path(__file__).resolve().parent / "data" / "benchmark" / "reference_v0.json"
#: Where each seed block starts on a task's test preset, and how many trials it holds.
SEED_BLOCKS = {"test": (0, CALIBRATION_FIRST), "calibration": (BENCHMARK_FIRST, VALIDATION_FIRST - BENCHMARK_FIRST)}
#: The tasks ``score`` runs by default: every v0 task of the suite but the paper's reference task (the reference
#: rows are v0's; the v1 tasks, ``SUITE_V1``, have their own benchmark run).
SUITE = tuple(name for name, t in TASKS.items() if not t.reference and t.suite == "v0")
SUITE_V1 = tuple(name for name, t in TASKS.items() if t.suite == "v1")


class CallablePolicy:
    """A PettingZoo-style callable (observation dict -> action dict) as a batched ``Controller``."""

    def __init__(self, fn: Callable[[dict[str, np.ndarray]], dict[str, Any]], action_model: str,
                 action_size: int) -> None:  # fmt: skip
        self.fn, self.action_model, self.action_size = fn, action_model, action_size

    def reset(self, batch_size: int, n_robots: int) -> None:
        self.agents = [f"robot_{i}" for i in range(n_robots)]

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        running = np.ones(obs.shape[:2], bool) if sensed.running is None else sensed.running
        out = np.zeros((*obs.shape[:2], self.action_size))
        for b in range(obs.shape[0]):  # the user's code sees one env at a time
            given = {a: obs[b, i] for i, a in enumerate(self.agents) if running[b, i]}
            actions = self.fn(given)
            if not isinstance(actions, dict) or set(actions) != set(given):
                raise ValueError(f"the policy must return one action per running agent ({sorted(given)}), got "
                                 f"{type(actions).__name__} {sorted(actions) if isinstance(actions, dict) else ''}")
            for i, a in enumerate(self.agents):
                if a in actions:
                    out[b, i] = np.asarray(actions[a], dtype=float).reshape(-1)
        return out


class Positionless:
    """``controller`` that never sees its position (``Sensed.position`` None), as the v0 tasks require."""

    def __init__(self, controller: Controller) -> None:
        self.controller, self.action_model = controller, controller.action_model

    def reset(self, batch_size: int, n_robots: int) -> None:
        self.controller.reset(batch_size, n_robots)

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        return self.controller.act(obs, replace(sensed, position=None))


def policy_for(policy: Controller | Callable, config: SearchConfig) -> Controller:
    """``policy`` as a ``Controller`` for ``config``'s task (a callable acts in the task's action model)."""
    if all(hasattr(policy, k) for k in ("act", "reset", "action_model")):
        return policy  # type: ignore[return-value]
    if callable(policy):
        return CallablePolicy(policy, config.action_model, config.action_size)
    raise ValueError(f"a policy is a Controller or a callable from observation dict to action dict, got "
                     f"{type(policy).__name__}")  # fmt: skip


def reference(path: str | Path = REFERENCE) -> dict | None:
    """The benchmark's reference rows, or None where the file is missing or not one."""
    data = read_json(path)
    return data if isinstance(data, dict) and data.get("format") == "odor_marl.benchmark_reference" else None


Configure = Callable[[SearchConfig], SearchConfig]


def score(policy: Controller | Callable | Mapping[str, Controller | Callable], tasks: Iterable[str] = SUITE,
          trials: int = 500, seed_block: str = "test", name: str = "policy", progress: bool = True,
          configure: Configure | Mapping[str, Configure] | None = None) -> dict:  # fmt: skip
    """``policy`` judged on ``trials`` trials of ``seed_block`` on each task (module docstring); the result dict.
    ``configure``: the robot's settings (``ROBOT_FIELDS``: what it observes, its action model) from each task's
    test config, e.g. those an actor was trained with; the world must stay the task's, and the v0 tasks never
    show a robot its position. ``policy`` and ``configure`` may be mappings from task name (one entry per task
    of ``tasks``)."""
    if seed_block not in SEED_BLOCKS:
        raise ValueError(f"seed_block = {seed_block!r} is not one of {list(SEED_BLOCKS)}")
    first, most = SEED_BLOCKS[seed_block]
    if not isinstance(trials, int) or isinstance(trials, bool) or not 1 <= trials <= most:
        raise ValueError(f"trials = {trials!r} must be an integer in [1, {most}] for the {seed_block} block")
    tasks = list(tasks)
    for t in tasks:
        task(t)  # unknown names are refused by name
    policies, configures = (_per_task(x, tasks, what) for x, what in ((policy, "policy"), (configure, "configure")))
    ref = reference() if seed_block == "test" else None
    rows = {}
    for t in tqdm(tasks, desc="tasks", disable=None if progress else True):
        spec = task(t)
        config = make_config(spec.test)
        if configures[t] is not None:
            config = _same_world(config, configures[t](config), t)
        controller = policy_for(policies[t], config)  # run_trials acts in the controller's action model
        if t.endswith("_v0"):
            controller = Positionless(controller)
        got = run_trials(controller, config, trials, first)
        blind = run_trials(OdourBlind(controller, odour_columns(config)), config, trials, first)
        k, steps = int(got.success.sum()), got.finish_steps[got.success]
        row = {"test_preset": spec.test, "first_trial": first, "trials": trials, "n_robots": config.n_robots,
               "n_sources": config.plume.n_sources, "success": k / trials,
               "success_ci": list(wilson_interval(k, trials)),
               "any_source": float(got.any_success.mean()),
               "steps_median": float(np.median(steps)) if steps.size else None,
               "overhead_median": float(np.median(got.overhead[got.success])) if steps.size else None,
               **odour_share(got.success, blind.success), "outcomes": _bits(got.success),
               "masked_outcomes": _bits(blind.success)}  # fmt: skip
        row["odour_share_ci"] = list(row["odour_share_ci"])
        row.update(_against_reference(ref, t, got.success, trials))
        rows[t] = row
    return {"format": FORMAT, "version": VERSION, "policy": name, "package_version": __version__,
            "numerics": numerics.record(), "seed_block": seed_block, "task_versions": {t: t.rsplit("_", 1)[-1]
            for t in tasks}, "tasks": rows}  # fmt: skip


def _per_task(value: Any, tasks: list[str], what: str) -> dict[str, Any]:
    """``value`` for each of ``tasks``: its entry where ``value`` is a mapping by task name, else itself."""
    if not isinstance(value, Mapping):
        return dict.fromkeys(tasks, value)
    missing, extra = sorted(set(tasks) - set(value)), sorted(set(value) - set(tasks))
    if missing or extra:
        raise ValueError(f"{what} by task must have one entry per task scored: "
                         + "; ".join([f"missing {missing}"] * bool(missing) + [f"not scored {extra}"] * bool(extra)))
    return dict(value)


#: The settings of the robot rather than the world, which ``configure`` may change: what it observes (and the
#: memory and belief features' parameters) and how its actions map to moves, within the task's ``max_step``.
ROBOT_FIELDS = ("observations", "n_neighbours", "memory_threshold", "memory_horizon", "trace_tau", "belief_threshold",
                "belief_team", "action_model", "max_turn", "mu_bounds", "alpha_bounds", "beta_bounds")  # fmt: skip


def _same_world(task_config: SearchConfig, config: SearchConfig, name: str) -> SearchConfig:
    """``config`` if it differs from the task's only in ``ROBOT_FIELDS`` (and never shows a v0 robot its position),
    else ``ValueError``."""
    changed = [k for k, v in task_config.to_dict().items() if k not in ROBOT_FIELDS and config.to_dict()[k] != v]
    if changed:
        raise ValueError(f"configure may change only the robot's settings ({', '.join(ROBOT_FIELDS)}); it changed "
                         f"{changed} of {name}")  # fmt: skip
    if name.endswith("_v0") and "position" in config.observations:
        raise ValueError(f"{name} hides the robots' position (its source is fixed: a position is a map to it)")
    return config


def _bits(success: np.ndarray) -> str:
    return "".join("1" if s else "0" for s in np.asarray(success, bool))


def _against_reference(ref: dict | None, name: str, success: np.ndarray, trials: int) -> dict:
    """The task's blind ceiling and best baseline (reference file) on the same trials, with McNemar's test against
    the ceiling where its outcomes are stored (a masked baseline's are not: then the difference alone)."""
    entry = (ref or {}).get("tasks", {}).get(name)
    if entry is None or entry["test_trials"] != trials:
        return {"blind_ceiling": None, "best_baseline": None, "vs_blind_ceiling": None}
    ceiling, best = entry["blind_ceiling"], entry["best_baseline"]
    vs = {"difference": float(success.mean()) - ceiling["success"], "p": None}
    if ceiling.get("outcomes"):
        vs = {k: mcnemar(success, np.array([c == "1" for c in ceiling["outcomes"]]))[key]
              for k, key in (("difference", "difference"), ("p", "success_p_value"))}  # fmt: skip
    return {"blind_ceiling": {"policy": ceiling["policy"], "success": ceiling["success"]},
            "best_baseline": {"policy": best["policy"], "success": best["success"]}, "vs_blind_ceiling": vs}


def check_result(data: Any) -> dict:
    """``data`` if it is a result of this format (types, ranges, outcomes that give the rates), else
    ``ValueError`` naming the field."""

    def need(ok: bool, field: str, what: str) -> None:
        if not ok:
            raise ValueError(f"benchmark result: {field} {what}")

    need(isinstance(data, dict) and data.get("format") == FORMAT, "format", f"must be {FORMAT!r}")
    need(data.get("version") == VERSION, "version", f"must be {VERSION}")
    need(data.get("seed_block") in SEED_BLOCKS, "seed_block", f"must be one of {list(SEED_BLOCKS)}")
    for key in ("policy", "package_version"):
        need(isinstance(data.get(key), str), key, "must be a string")
    need(isinstance(data.get("numerics"), dict), "numerics", "must be the numerics record")
    tasks = data.get("tasks")
    need(isinstance(tasks, dict) and bool(tasks), "tasks", "must map task names to rows")
    for name, row in tasks.items():
        need(name in TASKS, f"tasks.{name}", "is not a task of the suite")
        need(isinstance(row, dict), f"tasks.{name}", "must be a row")
        n = row.get("trials")
        need(isinstance(n, int) and n >= 1, f"tasks.{name}.trials", "must be a positive integer")
        for key in ("outcomes", "masked_outcomes"):
            bits = row.get(key)
            need(isinstance(bits, str) and len(bits) == n and set(bits) <= {"0", "1"}, f"tasks.{name}.{key}",
                 f"must be {n} characters 0 or 1")  # fmt: skip
        need(row.get("success") == row["outcomes"].count("1") / n, f"tasks.{name}.success", "must follow outcomes")
        need(row.get("masked_success") == row["masked_outcomes"].count("1") / n, f"tasks.{name}.masked_success",
             "must follow masked_outcomes")  # fmt: skip
        share = row.get("odour_share")
        need(isinstance(share, float) and abs(share - (row["success"] - row["masked_success"])) < 1e-12,
             f"tasks.{name}.odour_share", "must be success - masked_success")  # fmt: skip
        p = row.get("odour_share_p")
        need(isinstance(p, float) and 0.0 <= p <= 1.0, f"tasks.{name}.odour_share_p", "must be in [0, 1]")
        need(row.get("uses_odour") == (share > 0 and p < 0.05), f"tasks.{name}.uses_odour", "must follow the share")
    return data


def write_result(path: str | Path, data: dict) -> Path:
    """Check ``data`` and write it as JSON (atomically)."""
    return write_json(path, check_result(data))


def result_table(data: dict) -> str:
    """The standard table of a result: per task success (Wilson 95 % CI), median steps and overhead, masked
    success, odour share (McNemar p), and where known the blind ceiling, the margin over it and the best
    baseline."""
    lines = [f"`{data['policy']}` on the {data['seed_block']} trials (odor_marl {data['package_version']}):", "",
             "| task | success (95 % CI) | median steps | median overhead | masked | odour share (points, p) | "
             "blind ceiling | vs ceiling (points, p) | best baseline |", "|---" * 9 + "|"]  # fmt: skip
    for name, r in data["tasks"].items():
        lo, hi = r["success_ci"]
        steps = "-" if r["steps_median"] is None else f"{r['steps_median']:.0f}"
        overhead = "-" if r["overhead_median"] is None else f"{r['overhead_median']:.2f}"
        star = " (uses odour)" if r["uses_odour"] else ""
        ceiling, best, vs = r.get("blind_ceiling"), r.get("best_baseline"), r.get("vs_blind_ceiling")
        lines.append(f"| `{name}` | {r['success']:.1%} ({lo:.1%}-{hi:.1%}) | {steps} | {overhead} | "
                     f"{r['masked_success']:.1%} | {100 * r['odour_share']:+.1f}, p = {r['odour_share_p']:.2g}{star} | "
                     + ("- | - | -" if ceiling is None else f"{ceiling['success']:.1%} ({ceiling['policy']}) | "
                        f"{100 * vs['difference']:+.1f}" + ("" if vs["p"] is None else f", p = {vs['p']:.2g}")
                        + f" | {best['success']:.1%} ({best['policy']})") + " |")  # fmt: skip
    return "\n".join(lines)
