"""``odor-marl study learning``: the reinforced stage from a DAgger clone, by DDPG, PPO and ES, at a fair budget.

Per world (the benchmark's tasks, and the calibrated paper world with the paper's teacher and actor) and seed (a
*unit*, cached in ``out/NAME/seed_S``); on a task, the memory study's actor and teacher (``experiments.studies.memory``:
memory features, the ``wind`` action model, a surge-and-cast teacher tuned on the benchmark's calibration trials),
on a v1 task fuzzy infotaxis (``infotaxis_world``: space-aware infotaxis teaching an actor that reads the belief):

- teacher data (``teacher_trials`` episodes) -> behaviour cloning (``bc``, the paper's supervised stage) ->
  DAgger from it (``dagger``; ``mcofis.dagger``), stopping within ``dagger.tolerance`` of the teacher on the
  calibration trials;
- from the DAgger clone: DDPG with the paper's settings and budget (``dagger + ddpg (paper)``: ``DDPGConfig()``,
  gamma 0.9, for ``paper_budget`` = 30,000 robot-steps, the paper's 200 episodes of at most 150 steps), DDPG
  with a horizon and budget that fit the task (``dagger + ddpg (horizon)``: the ``ddpg.*`` settings, gamma 0.99
  and a buffer of 200,000 by default), the same anchored to the clone (``dagger + ddpg (anchored)``: TD3+BC's
  actor loss with ``ddpg_anchor``, ``DDPGConfig.anchor``), PPO (``dagger + ppo``, ``ppo.*``) and ES
  (``dagger + es``, ``es.*``), each ``budget`` robot-steps; on the multi-robot tasks also PPO with a centralised
  value network (``dagger + ppo (central value)``, MAPPO's);
- PPO from the authors' grid initialisation (``ppo only``), the same budget;
- the cross-entropy search over every actor parameter from the DAgger clone (``cem``, the class's ceiling probe).

Every learner trains on the world's bank of ``training_plumes`` plume realisations (``odor_marl.plume.bank``),
written once into ``out/NAME/plumes_M`` and shared by every arm and seed: the plume of training episode e of seed
s is realisation (s * EPISODES_PER_SEED + e) mod M of the training seed block, its start and noise the episode's
own. A bank replays the live plume of those seeds bit for bit and costs no simulation per step, so collection runs
~8x faster than on a fresh live plume per episode (``training_plumes = 0``, the earlier setting).
Calibration and test trials stay live plumes of their own seeds.

Each learner's curve: calibration success of its actor (on the same calibration trials as the teacher's and
DAgger's) and the mean training return, at ``curve_points`` points of its budget. The test: every arm on the
task's test trials (the benchmark's) and again with its readings masked. ``learning_report`` judges it.
"""

from __future__ import annotations

import copy
import json
import time
import warnings
from argparse import Namespace
from collections.abc import Callable
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from baselines.fuzzy_levy_taxis import FuzzyLevyTaxis
from experiments.cache import Stage, cached_unit
from experiments.executor import run_units
from experiments.judging import with_masked_twins
from experiments.studies.cem import Scorer
from experiments.studies.fuzzy_infotaxis import infotaxis_world
from experiments.studies.learning_config import (
    HORIZON_DDPG,
    PAPER_WORLD,
    LearningConfig,
    World,
)
from experiments.studies.learning_report import summarise_learning, write_learning_report
from experiments.studies.memory import actor_config, cem, grid_actor, memory_envs, teacher_of, tune_teacher
from experiments.study import study_tree
from experiments.training import method_file
from mcofis.config import DAggerConfig, DDPGConfig, ESConfig, MCOTSKConfig, PPOConfig, SupervisedConfig, TrainConfig
from mcofis.controller import ActorController
from mcofis.dagger import dagger
from mcofis.model import MCOTSK
from mcofis.supervised import train_supervised
from mcofis.trainer import Trainer
from odor_marl import numerics
from odor_marl.evaluation.datasets import collect_pairs
from odor_marl.evaluation.monte_carlo import evaluate
from odor_marl.io import write_json
from odor_marl.plume import write_bank
from odor_marl.seeds import BENCHMARK_FIRST, TRAINING_OFFSET
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.tasks import task


def world(out: Path, name: str, cfg: LearningConfig) -> World:
    """Task ``name`` with the memory study's actor and teacher (``tune_teacher``, cached in ``out``), or the
    calibrated paper world (``PAPER_WORLD``) with the paper's: Fuzzy Levy Taxis (Eqs. 11-13), its 50 trials of
    teacher data and the paper's MCOTSK (10 rules on [C_t, dC_t], LayerNorm and ReLU, Levy outputs)."""
    if name == PAPER_WORLD:
        return World(make_config(name), make_config(f"{name}_test"), FuzzyLevyTaxis(), FuzzyLevyTaxis(),
                     MCOTSKConfig(), 50, {"teacher": "Fuzzy Levy Taxis"}, _paper_grid_actor)  # fmt: skip
    if task(name).suite == "v1":
        return infotaxis_world(out, name, cfg)
    tuned = tune_teacher(out, name, cfg.memory())
    train, test = memory_envs(name, tuned["threshold"], tuned["cast_angle"])
    return World(train, test, teacher_of(train, tuned), teacher_of(test, tuned), actor_config(train, cfg.n_rules),
                 cfg.teacher_trials, tuned, lambda seed: grid_actor(train, cfg.n_rules, seed))  # fmt: skip


def training_env(out: Path, name: str, env: SearchConfig, cfg: LearningConfig) -> SearchConfig:
    """``env`` on the world's bank of ``cfg.training_plumes`` training plumes, written into ``out/NAME/plumes_M``
    the first time (resumable; ~1.7 MB per realisation of an 80-step task); ``env`` itself when 0."""
    if not cfg.training_plumes:
        return env
    path = (out / name / f"plumes_{cfg.training_plumes}").resolve()
    if not (path / "bank.json").is_file():
        write_bank(path, env.plume_domain, cfg.training_plumes, env.max_steps, env.step_duration,
                   first_seed=TRAINING_OFFSET + env.seed_offset)  # fmt: skip
    return replace(env, plume=replace(env.plume, model=f"bank:{path}"))


def learners_env(env: SearchConfig, reward: str) -> SearchConfig:
    """``env`` with the learners' ``reward`` (``REWARDS``)."""
    if reward == "paper":
        return env
    ours = replace(env, boundary_penalty=env.step_penalty * env.max_steps)
    return ours if reward == "no early exit" else replace(ours, reward="no shaping")


def _paper_grid_actor(seed: int) -> MCOTSK:
    """The paper's RL-only start: the authors' grid initialisation, its random parts drawn from ``seed``."""
    torch.manual_seed(seed)
    actor = MCOTSK(MCOTSKConfig())
    actor.init_grid()
    return actor


def train_curve(actor: MCOTSK, env: SearchConfig, learner, algorithm: str, worlds: int, budget: int, seed: int,
                score: Scorer, points: int) -> tuple[MCOTSK, list[dict]]:  # fmt: skip
    """``budget`` robot-steps (rounded up to whole batches of ``worlds`` episodes) of ``algorithm`` from ``actor``
    on ``env``'s plumes; the curve: at the start and after each of ``points`` equal parts of the budget, the robot-
    steps and episodes so far, the actor's calibration success and the mean training return since the last
    point."""
    episodes = worlds * (10**7 // worlds)  # the loop stops on the budget, not on an episode count
    run = TrainConfig(episodes=episodes, snapshot_every=episodes, worlds=worlds, reuse_plume=False, seed=seed,
                      algorithm=algorithm)  # fmt: skip
    trainer = Trainer(copy.deepcopy(actor), env, learner, run)
    bar = tqdm(total=budget, desc=algorithm, unit=" robot-steps", disable=None, leave=False)
    curve = [{"robot_steps": 0, "episodes": 0, "success": score(ActorController(copy.deepcopy(actor))),
              "return": None}]  # fmt: skip
    returns: list[float] = []
    while trainer.robot_steps[0] < budget:
        with warnings.catch_warnings():  # a training bank is cycled on purpose: its seeds wrap around
            warnings.filterwarnings("ignore", "plume bank .* holds the plumes of seeds")
            returns += trainer.run_episodes()[0].tolist()
        bar.update(min(int(trainer.robot_steps[0]), budget) - bar.n)
        if trainer.robot_steps[0] >= budget * len(curve) / points or trainer.robot_steps[0] >= budget:
            final = copy.deepcopy(trainer.actors()[0]).eval()
            curve.append({"robot_steps": int(trainer.robot_steps[0]), "episodes": trainer.episode,
                          "success": score(ActorController(final)), "return": float(np.mean(returns))})  # fmt: skip
            returns = []
    bar.close()
    return copy.deepcopy(trainer.actors()[0]).eval(), curve


def learners(cfg: LearningConfig, tree: dict) -> dict[str, tuple]:
    """Each budgeted arm: (start, learner config, algorithm, worlds)."""
    return {"dagger + ddpg (horizon)": ("dagger", tree["ddpg"], "ddpg", cfg.ddpg_worlds),
            "dagger + ddpg (anchored)": ("dagger", replace(tree["ddpg"], anchor=cfg.ddpg_anchor), "ddpg",
                                         cfg.ddpg_worlds),
            "dagger + ppo": ("dagger", tree["ppo"], "ppo", cfg.ppo_worlds),
            "dagger + ppo (central value)": ("dagger", replace(tree["ppo"], value_input="central"), "ppo",
                                             cfg.ppo_worlds),
            "dagger + es": ("dagger", tree["es"], "es", cfg.es_worlds),
            "ppo only": ("grid", tree["ppo"], "ppo", cfg.ppo_worlds)}  # fmt: skip


def run_unit(out: str, sections: tuple[tuple[str, object], ...], name: str, seed: int) -> dict:
    """One task and seed: teacher data, BC, DAgger, every arm with its curve, the test; cached in
    ``out/NAME/seed_S``. ``sections``: the settings tree's items (hashable, as a unit's arguments must be)."""
    tree = dict(sections)
    cfg: LearningConfig = tree["learning"]
    folder = Path(out) / name / f"seed_{seed}"
    w = world(Path(out), name, cfg)
    others = {k: asdict(v) for k, v in tree.items() if k != "learning"}
    settings = json.loads(json.dumps({"learning": {**asdict(cfg), "tasks": None, "seeds": None, "backend": None,
                                                   "address": None, "benchmark": None}, **others, "task": name,
                                      "seed": seed, "teacher": w.about, "train_env": w.train.to_dict(),
                                      "test_env": w.test.to_dict()}))  # fmt: skip

    # a trained arm is its own stage: a killed unit resumes arm by arm, and adding arms or test trials retrains none
    trained = json.loads(json.dumps({**settings, "learning": {**settings["learning"], "arms": None,
                                                              "test_trials": None}}))  # fmt: skip

    def stage(arm: str, train: Callable[[], tuple[MCOTSK, dict]]) -> tuple[MCOTSK, dict]:
        """``train()``'s actor and plain-data result for ``arm``, from ``folder/arms/ARM`` when done before; the
        actor is read back from its file either way, so a resumed unit goes on with the same numbers."""
        sub = folder / "arms" / method_file(arm)
        done = Stage(sub, {**trained, "arm": arm}, ["actor.pt", "result.json"])
        if not done.done:
            began = time.perf_counter()
            actor, result = train()
            actor.save(sub / "actor.pt")
            write_json(sub / "result.json", {**result, "seconds": time.perf_counter() - began})
            done.finish()
        return MCOTSK.load(sub / "actor.pt").eval(), json.loads((sub / "result.json").read_text())

    def compute() -> dict:
        began = time.perf_counter()
        train_env, test, teacher = w.train, w.test, w.teacher
        score = Scorer(test, cfg.calibration_trials, BENCHMARK_FIRST)  # the trials the teacher was tuned on
        teacher_score = score(w.test_teacher)
        pairs = collect_pairs(teacher, train_env, w.teacher_trials, seed * w.teacher_trials)
        supervised = SupervisedConfig(seed=seed, circular=w.whole_turns if cfg.turn_loss == "circular" else ())

        def bc() -> tuple[MCOTSK, dict]:
            clone, history = train_supervised(pairs["state"], pairs["action"], w.actor, supervised)
            return clone, {"epochs": len(history["train"]), "pairs": int(len(pairs["state"]))}

        clone, cloned = stage("bc", bc)
        student, rounds = stage("dagger", lambda: _dagger(clone, pairs, w, score, teacher_score, tree, supervised,
                                                          seed))  # fmt: skip
        actors, results = {"bc": clone, "dagger": student}, {"bc": cloned, "dagger": rounds}
        plumes = learners_env(training_env(Path(out), name, train_env, cfg), cfg.reward)
        jobs = {"dagger + ddpg (paper)": lambda: train_curve(student, plumes, DDPGConfig(), "ddpg", 4,
                                                             cfg.paper_budget, seed, score, cfg.curve_points)}
        for arm, (start, learner, algorithm, worlds) in learners(cfg, tree).items():
            initial = student if start == "dagger" else w.grid_actor(seed)
            jobs[arm] = lambda i=initial, le=learner, al=algorithm, wo=worlds: train_curve(
                i, plumes, le, al, wo, cfg.budget, seed, score, cfg.curve_points)  # fmt: skip
        jobs["cem"] = lambda: cem(student, test, cfg.memory(), seed)
        for arm in cfg.arms:
            if arm in jobs and (train_env.n_robots > 1 or "central" not in arm):  # MAPPO: teams only
                actors[arm], results[arm] = stage(arm, lambda f=jobs[arm]: _as_result(*f()))
        policies = {"teacher": w.test_teacher, **{arm: ActorController(a) for arm, a in actors.items()}}
        everything = with_masked_twins(policies, test)
        evaluated, raw = evaluate(everything, test, cfg.test_trials, 0, progress=False)
        curves = {a: r["curve"] for a, r in results.items() if "curve" in r}
        return {"task": name, "seed": seed, "teacher": {**w.about, "calibration_success": teacher_score},
                "pairs": cloned["pairs"], "bc_epochs": cloned["epochs"], "dagger": rounds["rounds"],
                "curves": curves, "cem_history": results.get("cem", {}).get("history", []),
                "seconds_per_arm": {a: r["seconds"] for a, r in results.items()},
                "success": {p: evaluated[p]["success_rate"] for p in everything},
                "outcomes": {p: t.success.astype(int).tolist() for p, t in raw.items()},
                "seconds": time.perf_counter() - began}  # fmt: skip

    return cached_unit(folder, settings, compute)


def _dagger(clone: MCOTSK, pairs: dict, w: World, score: Scorer, teacher_score: float, tree: dict,
            supervised: SupervisedConfig, seed: int) -> tuple[MCOTSK, dict]:  # fmt: skip
    student, rounds = dagger(clone, pairs, w.teacher, w.train, score, teacher_score, tree["dagger"], supervised,
                             first_seed=10**6 + seed * 10**4)  # fmt: skip
    return student, {"rounds": rounds}


def _as_result(actor: MCOTSK, trace: list[dict]) -> tuple[MCOTSK, dict]:
    """A learner's (actor, curve) or the CEM's (actor, history) as an arm's result."""
    return actor, {"curve" if trace and "robot_steps" in trace[0] else "history": trace}


def learning_study(out: str | Path, tree: dict, log=print) -> dict:
    """Run (or resume) every task and seed into ``out``; writes ``summary.json``, ``report.md`` and the curves."""
    out, cfg = Path(out), tree["learning"]
    write_json(out / "config.json", {**{k: asdict(v) for k, v in tree.items()}, "numerics": numerics.record()})
    for name in cfg.tasks:  # the teachers and training plumes first, once per task (every unit of it reads them)
        training_env(out, name, world(out, name, cfg).train, cfg)
    sections = tuple(tree.items())
    units = [(str(out), sections, name, s) for name in cfg.tasks for s in range(cfg.seeds)]
    done = run_units(run_unit, units, cfg.backend, cfg.address, label=lambda a: f"{a[2]}, seed {a[3]}", log=log)
    per_task = {name: [done[(str(out), sections, name, s)] for s in range(cfg.seeds)] for name in cfg.tasks}
    summary = summarise_learning(per_task, cfg)
    write_learning_report(out, summary, per_task, cfg)
    return summary


def default_tree() -> dict:
    return {"learning": LearningConfig(), "dagger": DAggerConfig(), "ppo": PPOConfig(), "es": ESConfig(),
            "ddpg": HORIZON_DDPG}  # fmt: skip


#: ``odor-marl study learning --quick``: one task, two seeds at toy sizes.
QUICK = {"tasks": ["search_lateral_v0"], "seeds": 2, "teacher_trials": 6, "n_rules": 4, "budget": 600,
         "paper_budget": 300, "ppo_worlds": 8, "es_worlds": 8, "ddpg_worlds": 4, "training_plumes": 16,
         "curve_points": 2, "calibration_trials": 8, "cem_trials": 8, "cem_iterations": 1, "cem_population": 4,
         "cem_elite": 2, "test_trials": 10, "dagger.iterations": 1, "dagger.trials": 4, "es.pairs": 2}  # fmt: skip


def run_study(args: Namespace) -> str:
    """``odor-marl study learning``: every task and seed into its folder; its report."""
    tree, out = study_tree(args, default_tree(), QUICK)
    t0 = time.perf_counter()
    learning_study(out, tree)
    return (Path(out) / "report.md").read_text() + f"\ndone in {time.perf_counter() - t0:.0f} s -> {out}/report.md"


__all__ = ["learners_env", "learning_study", "run_unit", "train_curve", "world"]
