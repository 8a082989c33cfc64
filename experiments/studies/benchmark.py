"""``odor-marl benchmark``: every baseline on every task of the suite (``odor_marl.world.tasks``), judged against the
task's blind ceiling.

Per task (a *unit*, cached in ``out/tasks/NAME``), all on the task's test preset:

1. **Calibration** (trials ``odor_marl.seeds.BENCHMARK_FIRST`` onwards, which no test uses): the blind
   policies' grids, a constant action of each action model, Levy (mu, alpha, beta), direct (turn, step) and
   wind (offset from upwind, step), each candidate scored on the same trials; surge-and-cast's parameters over
   ``experiments.tuning.SURGE_AXES``; and infotaxis's detection threshold (plain and space-aware) among the
   thresholds of the task's stored detection map. Each family keeps its best candidate. Then every policy
   below and its masked twin on the same calibration trials: the **blind ceiling** is the blind policy
   (Straight, Upwind, the three constants, every masked twin, and on the v1 tasks, whose robots know their
   position, the best lawnmower sweep and wall-reflecting walk of ``experiments.judging.positioned_grids``)
   best there, the **best odour-using baseline** the odour-using one best there (first of ties in report order).
2. **Test** (trials 0, ..., test_trials - 1): Straight, Upwind, the three constants, the Fuzzy Levy Taxis
   teacher, surge-and-cast (the fixed default and the tuned one), infotaxis and space-aware infotaxis,
   cooperative (one shared belief) on the multi-robot tasks; each policy again with its odour readings
   masked (``OdourBlind``): its **odour share** is its success minus the masked one's, with McNemar's
   exact test on the paired trials. A policy *uses odour* when its share is > 0 at p < 0.05. The ceiling and
   the best odour-using baseline report their test success; the highest of each kind on the test trials is
   given beside them (a maximum over test trials is biased upwards: it does not judge).
3. **Rules**: a task meets the suite's rules when its blind ceiling is <= ``ceiling_max`` and its best
   odour-using baseline >= ``odour_min`` on the test trials (the paper's task is a reference row and meets
   neither by design).

Every policy meets the same trials (common random numbers). Units run in turn or on Ray
(``experiments.executor``) and give the same results either way.
"""

from __future__ import annotations

import json
import time
from argparse import Namespace
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from baselines import FuzzyLevyTaxis, SurgeCast
from baselines.infotaxis import Infotaxis
from experiments import settings, tuning
from experiments.cache import cached_unit
from experiments.executor import BACKENDS, run_units
from experiments.judging import (
    BLIND,
    POSITIONED,
    BlindGrids,
    blind_policies,
    masked,
    positioned_policies,
    search_blind,
    search_positioned,
    with_masked_twins,
)
from experiments.studies.benchmark_report import task_picture, write_report
from experiments.study import study_tree
from odor_marl import numerics
from odor_marl.checks import check_choice, check_int, check_names, check_number, coerce_numbers
from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.monte_carlo import Trials, evaluate, odour_share, record_batches, wilson_interval
from odor_marl.io import atomic_path, write_json
from odor_marl.seeds import BENCHMARK_FIRST, CALIBRATION_FIRST, VALIDATION_FIRST
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.detection import DetectionMap, stored_detection_map
from odor_marl.world.tasks import TASKS, Task, task

#: The baselines that read odour.
ODOUR = ("teacher", "surge_cast", "surge_cast (tuned)", "infotaxis", "space-aware infotaxis")


def knows_position(config: SearchConfig) -> bool:
    """Whether a task's robots observe their position (the v1 tasks), which admits position-aware blind policies."""
    return "position" in config.observations


def blind_names(config: SearchConfig) -> tuple[str, ...]:
    """The blind policies of a task: Straight, Upwind, the three constants, and where its robots know their
    position the position-aware lawnmower and billiard (``experiments.judging.POSITIONED``)."""
    return (*BLIND, *POSITIONED) if knows_position(config) else BLIND


#: Every policy of a v0 task's report, in report order (a v1 task's adds the position-aware ones after ``BLIND``).
POLICIES = (*BLIND, *ODOUR)


def ceiling_candidates(blind: tuple[str, ...] = BLIND) -> tuple[str, ...]:
    """The blind ceiling's candidates: the ``blind`` policies and every odour-using baseline's masked twin."""
    return (*blind, *(masked(m) for m in ODOUR))
#: ``--quick``: every task at toy sizes (a few minutes; the rules are not meant to hold at these sizes).
QUICK = {"calibration_trials": 30, "test_trials": 40, "levy_steps": 3, "direct_turns": 5, "direct_steps": 3,
         "surge": "quick"}  # fmt: skip
SURGE = {"full": tuning.SURGE_AXES, "quick": ((0.1, 0.5), (1, 3), (3,), (0, 1), (np.radians(75),))}


@dataclass(frozen=True)
class BenchmarkConfig:
    """The tasks, the trials of each stage, the blind grids' sizes (``levy_steps`` per Levy axis, ``direct_turns``
    x ``direct_steps`` for the direct and the wind model), surge-and-cast's grid ("full" or "quick"), the rules'
    bounds. The tasks default to the v0 suite with the paper's reference task; the v1 tasks run by name."""

    tasks: tuple[str, ...] = tuple(name for name, t in TASKS.items() if t.suite == "v0")
    calibration_trials: int = 200
    test_trials: int = 500
    levy_steps: int = BlindGrids.levy_steps
    direct_turns: int = BlindGrids.turns
    direct_steps: int = BlindGrids.steps
    surge: str = "full"
    ceiling_max: float = 0.35
    odour_min: float = 0.65
    backend: str = "sequential"
    address: str | None = None

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "tasks", check_names("tasks", self.tasks, sorted(TASKS)))
        check_int("calibration_trials", self.calibration_trials, 1, VALIDATION_FIRST - BENCHMARK_FIRST)
        check_int("test_trials", self.test_trials, 1, CALIBRATION_FIRST)
        check_int("levy_steps", self.levy_steps, 2, 50)
        check_int("direct_turns", self.direct_turns, 1, 200)
        check_int("direct_steps", self.direct_steps, 1, 200)
        check_choice("surge", self.surge, list(SURGE))
        check_number("ceiling_max", self.ceiling_max, 0.0, 1.0)
        check_number("odour_min", self.odour_min, 0.0, 1.0)
        check_choice("backend", self.backend, BACKENDS)


def infotaxis_for(config: SearchConfig, detection: DetectionMap, threshold: float, space_aware: bool,
                  n_sources: int | None = None) -> Infotaxis:  # fmt: skip
    """Infotaxis in ``config``'s arena (cooperative when several robots share the world), its belief over
    ``n_sources`` sources (None: the world's number; 1 is the one-source infotaxis of the benchmark before
    2026-12-25)."""
    p = config.plume
    return Infotaxis(detection, (p.x_min, p.x_max, p.y_min, p.y_max), threshold, config.success_radius,
                     space_aware=space_aware, region=config.source_region,
                     n_sources=p.n_sources if n_sources is None else n_sources)  # fmt: skip


def calibrate(config: SearchConfig, cfg: BenchmarkConfig, detection: DetectionMap) -> dict:
    """Stage 1: each family's best candidate on the calibration trials, with its calibration success."""
    n = cfg.calibration_trials
    plumes = list(record_batches(config, n, BENCHMARK_FIRST))
    out = search_blind(config, n, BlindGrids(cfg.levy_steps, cfg.direct_turns, cfg.direct_steps), plumes)
    if knows_position(config):
        out |= search_positioned(config, n, plumes)
    grid = tuning.surge_grid(SURGE[cfg.surge])
    params, rate = tuning.best(grid, tuning.score_grid(tuning.surge_cast, grid, config, n, BENCHMARK_FIRST, plumes))
    out["surge_cast (tuned)"] = {"params": params.tolist(), "calibration_success": rate, "candidates": len(grid)}
    for name, space_aware in (("infotaxis", False), ("space-aware infotaxis", True)):
        out[name] = tune_infotaxis(config, detection, space_aware, plumes)
    return out


def tune_infotaxis(config: SearchConfig, detection: DetectionMap, space_aware: bool, plumes: list) -> dict:
    """Infotaxis's detection threshold among the map's, best on the calibration trials whose recorded batches
    ``plumes`` holds (the first of ties): {"params": [threshold], "calibration_success", "candidates"}."""
    rates = []
    for threshold in detection.thresholds:
        policy = infotaxis_for(config, detection, threshold, space_aware)
        wins = [evaluate({"p": policy}, config, p.batch_size, s, progress=False, plume=p)[1]["p"].success
                for s, p in plumes]  # fmt: skip
        rates.append(float(np.concatenate(wins).mean()))
    k = int(np.argmax(rates))
    return {"params": [detection.thresholds[k]], "calibration_success": rates[k], "candidates": len(rates)}


def policies_from(config: SearchConfig, tuned: dict, detection: DetectionMap) -> dict[str, Controller]:
    """Every policy of the test, from the calibration's choices."""
    positioned = positioned_policies(config, tuned) if knows_position(config) else {}
    return {**blind_policies(tuned), **positioned, "teacher": FuzzyLevyTaxis(), "surge_cast": SurgeCast(),
            "surge_cast (tuned)": tuning.surge_cast(np.array(tuned["surge_cast (tuned)"]["params"])),
            "infotaxis": infotaxis_for(config, detection, tuned["infotaxis"]["params"][0], False),
            "space-aware infotaxis": infotaxis_for(config, detection, tuned["space-aware infotaxis"]["params"][0],
                                                   True)}  # fmt: skip


def judge(raw: dict[str, Trials], calibration: dict[str, Trials], cfg: BenchmarkConfig,
          blind: tuple[str, ...] = BLIND) -> dict:  # fmt: skip
    """Per policy: success (every source) and any-source success with Wilson intervals, steps, overhead, the
    odour share against its masked twin and its calibration success; the blind ceiling and the best odour-using
    baseline chosen on the calibration trials (``calibration``: every policy and twin there), the highest of
    each kind on the test trials, and the rules."""
    rows = {}
    for name in (*blind, *ODOUR):
        t, twin = raw[name], raw[masked(name)]
        n, k, k_any = len(t.success), int(t.success.sum()), int(t.any_success.sum())
        steps = t.finish_steps[t.success]
        rows[name] = {
            "success": k / n, "success_ci": wilson_interval(k, n), "any_source": k_any / n,
            "any_source_ci": wilson_interval(k_any, n),
            "steps_median": float(np.median(steps)) if steps.size else None,
            "overhead_median": float(np.median(t.overhead[t.success])) if steps.size else None,
            **odour_share(t.success, twin.success), "outcomes": t.success.astype(int).tolist(),
            "calibration_success": float(calibration[name].success.mean()),
            "masked_calibration_success": float(calibration[masked(name)].success.mean()),
        }  # fmt: skip
    def pick(names: tuple[str, ...], on: dict[str, Trials]) -> dict:
        best = max(names, key=lambda m: float(on[m].success.mean()))  # the first of ties, in report order
        return {"policy": best, "success": float(raw[best].success.mean()),
                "calibration_success": float(calibration[best].success.mean())}  # fmt: skip

    candidates = ceiling_candidates(blind)
    ceiling, best = pick(candidates, calibration), pick(ODOUR, calibration)
    rules = {"ceiling": ceiling["success"] <= cfg.ceiling_max, "odour": best["success"] >= cfg.odour_min}
    return {"policies": rows, "blind": list(blind), "blind_ceiling": ceiling,
            "highest_blind_on_test": pick(candidates, raw),
            "best_odour": best, "highest_odour_on_test": pick(ODOUR, raw), "rules": rules}  # fmt: skip


def evaluate_task(spec: Task, config: SearchConfig, cfg: BenchmarkConfig, detection: DetectionMap,
                  picture: Path | None = None) -> dict:  # fmt: skip
    """Calibrate, test and judge every policy on task ``spec`` (test preset ``config``); ``picture``: where to
    draw the task."""
    began = time.perf_counter()
    tuned = calibrate(config, cfg, detection)
    policies = policies_from(config, tuned, detection)
    everything = with_masked_twins(policies, config)
    _, calibration = evaluate(everything, config, cfg.calibration_trials, BENCHMARK_FIRST, progress=False)
    _, raw = evaluate(everything, config, cfg.test_trials, 0, progress=False)
    unit = {"task": spec.name, "why": spec.why, "reference": spec.reference, "n_robots": config.n_robots,
            "n_sources": config.plume.n_sources, "tuned": tuned, **judge(raw, calibration, cfg, blind_names(config)),
            "seconds": time.perf_counter() - began}  # fmt: skip
    if picture is not None:
        best = unit["best_odour"]["policy"]
        task_picture(policies[best], raw[best], config, spec, picture, title=best)
    return unit


def run_task(out: str, cfg: BenchmarkConfig, name: str) -> dict:
    """One task of the suite, cached in ``out/tasks/NAME``: ``evaluate_task`` with its picture."""
    folder = Path(out) / "tasks" / name
    spec = task(name)
    config = make_config(spec.test)
    detection = stored_detection_map(config)
    settings = json.loads(json.dumps({"benchmark": {**asdict(cfg), "tasks": None, "backend": None, "address": None},
                                      "task": name, "test_env": config.to_dict(), "detection": detection.world,
                                      "infotaxis_sources": config.plume.n_sources,
                                      "teacher": FuzzyLevyTaxis().to_dict()}))  # fmt: skip
    return cached_unit(folder, settings, lambda: evaluate_task(spec, config, cfg, detection, folder / f"{name}.png"),
                       lambda unit: valid_unit(unit, name, cfg.test_trials))


def valid_unit(unit: dict, name: str, trials: int) -> bool:
    """Whether a cached task unit is what ``evaluate_task`` writes for task ``name`` and ``trials`` test trials: this
    task's name, per policy ``trials`` outcomes of 0 or 1 whose mean is its success, rates in [0, 1], a blind
    ceiling in [0, 1] and a best odour-using policy among the policies; anything else (a unit edited by hand,
    another task's copied over it) is computed again."""
    if unit["task"] != name or unit["best_odour"]["policy"] not in ODOUR:
        return False
    blind = blind_names(make_config(task(name).test))
    if unit["blind_ceiling"]["policy"] not in ceiling_candidates(blind):
        return False
    for policy in (*blind, *ODOUR):
        row = unit["policies"][policy]
        wins = np.asarray(row["outcomes"], dtype=float)
        if wins.shape != (trials,) or not np.isin(wins, (0.0, 1.0)).all() or float(row["success"]) != wins.mean():
            return False
        if not all(0.0 <= float(row.get(k, -1.0)) <= 1.0 for k in ("any_source", "calibration_success")):
            return False
    return 0.0 <= float(unit["blind_ceiling"]["success"]) <= 1.0


def benchmark(out: str | Path, cfg: BenchmarkConfig, log=print) -> dict:
    """Run (or resume) every task into ``out``; writes ``benchmark.json``, ``benchmark.md``, the success figure
    and each task's picture."""
    out = Path(out)
    write_json(out / "config.json", {"benchmark": asdict(cfg), "numerics": numerics.record()})
    units = run_units(run_task, [(str(out), cfg, name) for name in cfg.tasks], cfg.backend, cfg.address,
                      label=lambda a: f"task {a[2]}", log=log)  # fmt: skip
    result = json.loads(json.dumps({"config": asdict(cfg), "tasks": {n: units[(str(out), cfg, n)] for n in cfg.tasks}}))
    write_json(out / "benchmark.json", result)
    write_report(out, result)
    return result


def load_policy(spec: str):
    """``--policy``: an actor file (``.pt``, an MCOTSK) or ``module:callable`` (importing it runs its code:
    only with ``--allow-import``; the working directory is searched first, as ``python -m`` does)."""
    import importlib
    import os
    import sys

    from odor_marl.plume.factory import imports_allowed

    if spec.endswith(".pt"):
        from mcofis.controller import ActorController
        from mcofis.model import MCOTSK

        return ActorController(MCOTSK.load(spec))
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"--policy = {spec!r} is neither an actor file (.pt) nor a 'module:callable' path")
    if not imports_allowed():
        raise ValueError(f"--policy = {spec!r}: importing {module!r} would run its code; allow it with --allow-import")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"--policy = {spec!r}: cannot import it ({err})") from None


def observations_for(names: tuple[str, ...], config: SearchConfig) -> tuple[str, ...]:
    """The observation features whose names, in order, are ``names`` (an actor's inputs) in ``config``'s world."""
    from odor_marl.world.observations import FEATURES

    out, i = [], 0
    while i < len(names):
        match = [f for f, feat in FEATURES.items()
                 if (own := tuple(feat.names(config))) and own == tuple(names[i : i + len(own)])]  # fmt: skip
        if not match:
            raise ValueError(f"the actor's inputs {list(names)} are not observation features of this world "
                             f"(from {names[i]!r} on)")  # fmt: skip
        out.append(match[0])
        i += len(FEATURES[match[0]].names(config))
    return tuple(out)


def score_policy(args: Namespace) -> str:
    """``odor-marl benchmark --policy``: the policy judged on the suite's test trials (``odor_marl.benchmark``)."""
    from odor_marl.benchmark import result_table, score, write_result

    tree = settings.apply({"benchmark": BenchmarkConfig()}, settings.parse_set(args.set))
    cfg = tree["benchmark"]
    policy, configure = load_policy(args.policy), None
    if hasattr(policy, "actor"):  # an actor reads the observations it was trained on
        from odor_marl.world.observations import MEMORY_FEATURES

        inputs = tuple(policy.actor.config.input_names)
        read = observations_for(inputs, make_config(task(cfg.tasks[0]).test))
        if not set(read).isdisjoint(MEMORY_FEATURES) or policy.action_model != "levy":
            raise ValueError(f"{args.policy} reads memory features or acts in the {policy.action_model!r} model, whose "
                             "settings (memory_threshold, max_turn, ...) its file does not hold: score it from Python "
                             "with odor_marl.benchmark.score(..., configure=) (docs/benchmark.md)")  # fmt: skip

        def configure(config: SearchConfig) -> SearchConfig:
            features = observations_for(inputs, config)
            return replace(config, observations=features,
                           n_neighbours=config.n_neighbours if "neighbours" in features else 0)  # fmt: skip

    out = Path(args.out or "results/score")
    result = score(policy, cfg.tasks, cfg.test_trials, name=args.name or args.policy, configure=configure)
    write_result(out / "score.json", result)
    table = result_table(result)
    with atomic_path(out / "score.md") as tmp:
        tmp.write_text(table + "\n")
    return table + f"\n-> {out}/score.json, {out}/score.md"


def run_study(args: Namespace) -> str:
    """``odor-marl benchmark``: every task into its folder; the summary table (``--policy``: ``score_policy``)."""
    from experiments.studies.benchmark_report import summary_table

    if getattr(args, "policy", None):
        return score_policy(args)

    tree, out = study_tree(args, {"benchmark": BenchmarkConfig()}, QUICK)
    t0 = time.perf_counter()
    result = benchmark(out, tree["benchmark"])
    seconds = time.perf_counter() - t0
    return summary_table(result) + f"\n{len(result['tasks'])} tasks in {seconds:.0f} s -> {out}/benchmark.md"
