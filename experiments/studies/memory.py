"""``odor-marl study memory``: MCOTSK actors with memory, trained by the framework on the benchmark's tasks.

The actor (``memory_envs``) observes the memory features (``odor_marl.world.observations``: its reading, the time
since its last detection, its travel along and across the wind since then, a leaky trace of its readings,
its heading relative to the wind; and its nearest neighbours on the multi-robot tasks) and acts in the
``wind`` action model (a heading offset from upwind within +-max_turn, and a step), so that surging and
casting are constant actions. Its teacher is ``MemorySurgeCast``, whose rule base the MCOTSK class contains
(``mcofis.handset``, tested), tuned per task on the benchmark's calibration trials (``tune_teacher``: its
surge time, amplitude and growth, the cast angle, which becomes the env's max_turn, and the detection
threshold of the memory features).

Per task and seed (a *unit*, cached in ``out/NAME/seed_S``): teacher data (``teacher_trials`` episodes of
the training preset) -> behaviour cloning -> DDPG from the clone with the paper's settings and with the
critic warm-up found before (``actor_delay``) -> RL only (the authors' grid initialisation) -> a
cross-entropy search over the actor's parameters from the clone on calibration trials (the ceiling of the
policy class) -> on the multi-robot tasks the clone also trained with the centralised critic (MADDPG) ->
the test: every arm on the task's test trials (the benchmark's, common random numbers), and again with its
readings masked. ``memory_report`` judges it as the benchmark judges. Units run in turn or on Ray.
"""

from __future__ import annotations

import copy
import json
import time
from argparse import Namespace
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from baselines.surge_cast import MemorySurgeCast
from experiments import tuning
from experiments.cache import cached_json, cached_unit
from experiments.executor import BACKENDS, run_units
from experiments.judging import with_masked_twins
from experiments.studies.ceiling import ParameterVector
from experiments.studies.cem import Scorer, generation
from experiments.study import study_tree
from experiments.training import method_file
from mcofis.config import DDPGConfig, MCOTSKConfig, SupervisedConfig, TrainConfig
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from mcofis.supervised import train_supervised
from mcofis.trainer import Trainer
from odor_marl import numerics
from odor_marl.benchmark import SUITE
from odor_marl.checks import check_choice, check_int, check_names, check_text, coerce_numbers
from odor_marl.evaluation.datasets import collect_pairs
from odor_marl.evaluation.monte_carlo import evaluate, record_batches
from odor_marl.io import write_json
from odor_marl.seeds import BENCHMARK_FIRST, CALIBRATION_FIRST
from odor_marl.world.actions import ACTION_MODELS
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.observations import feature_names
from odor_marl.world.tasks import TASKS, task

#: The memory actor's observations (single robot; the multi-robot tasks add their neighbours).
MEMORY_OBSERVATIONS = ("concentration", "since_detection", "travel", "trace", "upwind_heading")
#: The teacher's search (``tune_teacher``): surge time (s), amplitude (m), growth (m/s), then per cast angle
#: (deg) and detection threshold (reading units).
TEACHER_AXES = ((0.0, 1.0, 2.0, 4.0, 8.0), (1.0, 2.0, 4.0, 8.0, 12.0), (0.0, 0.1, 0.25, 0.5, 1.0))
CAST_ANGLES = (60.0, 75.0, 90.0)
THRESHOLDS = (0.03, 0.1)
#: The CEM's start spread (standard deviation) of every actor parameter, in the actor's own units.
CEM_SPREAD = 0.3


@dataclass(frozen=True)
class MemoryConfig:
    """The tasks and ``seeds``; each unit's sizes: teacher data, the actor's rules, RL ``episodes`` (``worlds``
    at once, ``updates_per_step``; the warm-up arm's critic learns alone for ``warmup_updates``, a third to
    a half of the default budget's updates, where the paper world's warm-up was 3,000 of ~11,700), the CEM
    (``cem_iterations`` generations of ``cem_population``, the best ``cem_elite`` refit, on ``cem_trials``
    calibration trials), the test trials; ``benchmark``: the folder of an ``odor-marl benchmark`` run, whose
    blind ceilings and baselines the report sets beside the actors."""

    tasks: tuple[str, ...] = SUITE
    seeds: int = 5
    teacher_trials: int = 100
    n_rules: int = 16
    episodes: int = 200
    worlds: int = 4
    updates_per_step: int = 1
    warmup_updates: int = 1000
    calibration_trials: int = 200
    cem_trials: int = 100
    cem_iterations: int = 8
    cem_population: int = 24
    cem_elite: int = 6
    test_trials: int = 500
    benchmark: str = "results/benchmark"
    backend: str = "sequential"
    address: str | None = None

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "tasks", check_names("tasks", self.tasks, tuple(TASKS)))
        check_text("benchmark", self.benchmark)
        for name in self.tasks:
            if task(name).reference:
                raise ValueError(f"tasks: {name!r} is the reference task; memory actors train on {list(SUITE)}")
        check_int("seeds", self.seeds, 1, 100)
        for name in ("teacher_trials", "n_rules", "episodes", "worlds", "updates_per_step", "calibration_trials",
                     "cem_trials", "cem_population", "cem_elite", "warmup_updates"):  # fmt: skip
            check_int(name, getattr(self, name), 1, 10**6)
        check_int("cem_iterations", self.cem_iterations, 0, 10**4)
        check_int("test_trials", self.test_trials, 1, CALIBRATION_FIRST)
        if self.cem_elite > self.cem_population:
            raise ValueError(f"cem_elite = {self.cem_elite} must be at most cem_population = {self.cem_population}")
        check_choice("backend", self.backend, BACKENDS)
        TrainConfig(episodes=self.episodes, snapshot_every=self.episodes, worlds=self.worlds)


def memory_envs(name: str, threshold: float, cast_angle: float) -> tuple[SearchConfig, SearchConfig]:
    """The training and test envs of task ``name`` for a memory actor: its observations, the ``wind`` action
    model with max_turn = ``cast_angle`` (deg), the memory features' detection ``threshold``."""
    spec = task(name)
    base = make_config(spec.name)
    observations = MEMORY_OBSERVATIONS + (("neighbours",) if base.n_robots > 1 else ())
    fields = {"observations": observations, "action_model": "wind", "max_turn": float(np.radians(cast_angle)),
              "memory_threshold": threshold}  # fmt: skip
    return make_config(spec.name, **fields), make_config(spec.test, **fields)


def teacher_grid() -> np.ndarray:
    """(C, 4) rows (surge time, amplitude, growth, cast angle in rad): ``TEACHER_AXES`` x ``CAST_ANGLES``."""
    return tuning.product(*TEACHER_AXES, np.radians(CAST_ANGLES))


def tune_teacher(out: Path, name: str, cfg: MemoryConfig) -> dict:
    """The best ``MemorySurgeCast`` of task ``name`` on its calibration trials (for each threshold a batched
    grid; the env's max_turn does not change a controller's headings), cached in ``out/NAME/teacher.json``."""
    path = out / name / "teacher.json"
    key = {"task": make_config(task(name).test).to_dict(), "trials": cfg.calibration_trials,
           "axes": [TEACHER_AXES, CAST_ANGLES, THRESHOLDS], "numerics": numerics.record()}

    def search() -> dict:
        grid, best = teacher_grid(), None
        for threshold in THRESHOLDS:
            _, test = memory_envs(name, threshold, 90.0)
            plumes = list(record_batches(test, cfg.calibration_trials, BENCHMARK_FIRST))

            def make(p, env=test):
                return MemorySurgeCast(env, p[..., 0], p[..., 1], p[..., 2], p[..., 3])

            scores = tuning.score_grid(make, grid, test, cfg.calibration_trials, BENCHMARK_FIRST, plumes)
            params, rate = tuning.best(grid, scores)
            if best is None or rate > best["calibration_success"]:
                best = {"surge_time": params[0], "amplitude": params[1], "growth": params[2],
                        "cast_angle": float(np.degrees(params[3])), "threshold": threshold,
                        "calibration_success": rate, "candidates": len(grid) * len(THRESHOLDS)}  # fmt: skip
        return best

    return cached_json(path, key, "teacher", search)


def teacher_of(env: SearchConfig, tuned: dict) -> MemorySurgeCast:
    angle = np.radians(tuned["cast_angle"])
    return MemorySurgeCast(env, tuned["surge_time"], tuned["amplitude"], tuned["growth"], angle)


def actor_config(env: SearchConfig, n_rules: int) -> MCOTSKConfig:
    """The memory actor: the plain Eqs. 1-5 MCOTSK (no LayerNorm or ReLU, so that it contains the hand-set
    teacher) with DropRule, on the env's observations, two outputs (heading offset, step)."""
    return MCOTSKConfig(n_inputs=len(feature_names(env)), n_rules=n_rules, n_outputs=2, layer_norm=False,
                        relu=False, output_bounds=ACTION_MODELS["wind"].bounds(env),
                        output_names=ACTION_MODELS["wind"].names, input_names=feature_names(env),
                        action_model="wind")  # fmt: skip


def grid_actor(env: SearchConfig, n_rules: int, seed: int) -> MCOTSK:
    """The RL-only arm's start: the authors' grid initialisation over the inputs' working ranges; its random
    consequents and omega drawn from ``seed`` alone (not from whatever ran before)."""
    torch.manual_seed(seed)
    ranges = {"C_t": (0.0, 20.0), "t_since": (0.0, env.memory_horizon), "travel_up": (-10.0, 10.0),
              "travel_cross": (-10.0, 10.0), "C_trace": (0.0, 20.0), "cos_rel": (-1.0, 1.0), "sin_rel": (-1.0, 1.0)}
    bounds = [ranges.get(n, (0.0, 20.0) if n.endswith("_C") else (-20.0, 20.0)) for n in feature_names(env)]
    actor = MCOTSK(actor_config(env, n_rules))
    actor.init_grid(tuple(bounds))
    return actor


def train(actor: MCOTSK, env: SearchConfig, cfg: MemoryConfig, seed: int, ddpg: DDPGConfig,
          algorithm: str = "ddpg") -> MCOTSK:  # fmt: skip
    """``episodes`` of DDPG (or MADDPG) from ``actor``, fresh plumes, the robots sharing one actor."""
    run = TrainConfig(episodes=cfg.episodes, snapshot_every=cfg.episodes, worlds=cfg.worlds, reuse_plume=False,
                      updates_per_step=cfg.updates_per_step, seed=seed, algorithm=algorithm)  # fmt: skip
    trainer = Trainer(copy.deepcopy(actor), env, ddpg, run)
    while trainer.episode < cfg.episodes:
        trainer.run_episodes()
    return trainer.actors()[0].eval()


def cem(clone: MCOTSK, test: SearchConfig, cfg: MemoryConfig, seed: int) -> tuple[MCOTSK, list[dict]]:
    """The cross-entropy search over every parameter of the actor, from the clone, on ``cem_trials`` calibration
    trials of the test env (the benchmark's calibration block, a seed's own stretch of it)."""
    vector = ParameterVector(clone)
    start = vector.get()
    score = Scorer(test, cfg.cem_trials, BENCHMARK_FIRST + cfg.calibration_trials + seed * cfg.cem_trials)
    mean, std, history = start, np.full(start.size, CEM_SPREAD), []
    for it in range(cfg.cem_iterations):
        mean, std, scores = generation(mean, std, lambda v: score(vector.controller(v)), cfg.cem_population,
                                       cfg.cem_elite, start.size, seed, it)  # fmt: skip
        history.append({"iteration": it, "best": float(scores.max()), "mean": float(scores.mean())})
    return vector.controller(mean).actor, history


def arms(clone: MCOTSK, train_env: SearchConfig, test: SearchConfig, cfg: MemoryConfig,
         seed: int) -> tuple[dict[str, MCOTSK], list[dict]]:  # fmt: skip
    """Every learned arm's actor, and the CEM's history."""
    out = {"bc": clone, "bc + ddpg": train(clone, train_env, cfg, seed, DDPGConfig()),
           "bc + ddpg (warm-up)": train(clone, train_env, cfg, seed, DDPGConfig(actor_delay=cfg.warmup_updates)),
           "rl only": train(grid_actor(train_env, cfg.n_rules, seed), train_env, cfg, seed, DDPGConfig())}  # fmt: skip
    if train_env.n_robots > 1:
        out["bc + maddpg"] = train(clone, train_env, cfg, seed, DDPGConfig(), "maddpg")
    out["cem"], history = cem(clone, test, cfg, seed)
    return out, history


def run_unit(out: str, cfg: MemoryConfig, name: str, seed: int) -> dict:
    """One task and seed: teacher data, every arm, the test; cached in ``out/NAME/seed_S``."""
    folder = Path(out) / name / f"seed_{seed}"
    tuned = tune_teacher(Path(out), name, cfg)
    train_env, test = memory_envs(name, tuned["threshold"], tuned["cast_angle"])
    settings = json.loads(json.dumps({"memory": {**asdict(cfg), "tasks": None, "seeds": None, "backend": None,
                                                 "address": None, "benchmark": None}, "task": name, "seed": seed,
                                      "teacher": tuned, "train_env": train_env.to_dict(),
                                      "test_env": test.to_dict()}))  # fmt: skip

    def compute() -> dict:
        began = time.perf_counter()
        teacher = teacher_of(train_env, tuned)
        pairs = collect_pairs(teacher, train_env, cfg.teacher_trials, seed * cfg.teacher_trials)
        clone, history = train_supervised(pairs["state"], pairs["action"], actor_config(train_env, cfg.n_rules),
                                          SupervisedConfig(seed=seed))  # fmt: skip
        actors, cem_history = arms(clone, train_env, test, cfg, seed)
        for arm, actor in actors.items():
            actor.save(folder / "actors" / f"{method_file(arm)}.pt")
        policies = {"teacher": teacher_of(test, tuned), **{arm: ActorController(a) for arm, a in actors.items()}}
        everything = with_masked_twins(policies, test)
        results, raw = evaluate(everything, test, cfg.test_trials, 0, progress=False)
        unit = {"task": name, "seed": seed, "teacher": tuned, "pairs": int(len(pairs["state"])),
                "bc_epochs": len(history["train"]), "cem_history": cem_history,
                "success": {p: results[p]["success_rate"] for p in everything},
                "outcomes": {p: t.success.astype(int).tolist() for p, t in raw.items()},
                "seconds": time.perf_counter() - began}  # fmt: skip
        return unit

    return cached_unit(folder, settings, compute)


def memory_study(out: str | Path, cfg: MemoryConfig, log=print) -> dict:
    """Run (or resume) every task and seed into ``out``; writes ``summary.json`` and ``report.md``."""
    from experiments.studies.memory_report import summarise_memory, write_memory_report

    out = Path(out)
    write_json(out / "config.json", {"memory": asdict(cfg), "numerics": numerics.record()})
    for name in cfg.tasks:  # the teachers first, once per task (every unit of the task reads them)
        tune_teacher(out, name, cfg)
    units = [(str(out), cfg, name, s) for name in cfg.tasks for s in range(cfg.seeds)]
    done = run_units(run_unit, units, cfg.backend, cfg.address, label=lambda a: f"{a[2]}, seed {a[3]}", log=log)
    per_task = {name: [done[(str(out), cfg, name, s)] for s in range(cfg.seeds)] for name in cfg.tasks}
    summary = summarise_memory(per_task, cfg)
    write_memory_report(out, summary, cfg)
    return summary


#: ``odor-marl study memory --quick``: one task, two seeds at toy sizes.
QUICK = {"tasks": ["search_lateral_v0"], "seeds": 2, "teacher_trials": 6, "n_rules": 4, "episodes": 8, "worlds": 4,
         "warmup_updates": 20, "calibration_trials": 8, "cem_trials": 8, "cem_iterations": 1, "cem_population": 4,
         "cem_elite": 2, "test_trials": 10}  # fmt: skip


def run_study(args: Namespace) -> str:
    """``odor-marl study memory``: every task and seed into its folder; its report."""
    tree, out = study_tree(args, {"memory": MemoryConfig()}, QUICK)
    t0 = time.perf_counter()
    memory_study(out, tree["memory"])
    return (Path(out) / "report.md").read_text() + f"\ndone in {time.perf_counter() - t0:.0f} s -> {out}/report.md"


__all__ = ["MemoryConfig", "actor_config", "memory_envs", "memory_study", "run_unit", "teacher_of", "tune_teacher"]
