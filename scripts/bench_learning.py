"""Learning speed: robot-steps per second of each learner from a clone on ``search_lateral_v0``, and of the
collection alone (the clone acting on the batched core, nothing learned): on live plumes (every world's plume
advanced to its batch's end, or only the worlds with a robot still running, ``SearchCore``'s default) and on a
bank of recorded training plumes (the learning study's ``training_plumes``, cycled).

    python scripts/bench_learning.py              # ~6 minutes on a 2-core machine
    python scripts/bench_learning.py --steps 100000 --repeats 3
    python scripts/bench_learning.py --million    # and one timed run of 10^6 robot-steps of PPO from the bank

Medians over the repeats, each repeat the cases in turn (side by side); the learners' settings are the learning
study's (``experiments.studies.learning``). The bank (``--realisations`` of the task's plume) is written into a
temporary folder first. Writes results/bench_learning.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import shutil
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import odor_marl  # noqa: F401  isort: skip  (first: it pins the numeric code paths before numpy loads)
import numpy as np

from experiments.studies.learning_config import HORIZON_DDPG, LearningConfig
from experiments.studies.memory import actor_config, memory_envs, teacher_of
from mcofis.config import ESConfig, PPOConfig, SupervisedConfig, TrainConfig
from mcofis.controller import ActorController
from mcofis.supervised import train_supervised
from mcofis.trainer import Trainer
from odor_marl.evaluation.datasets import collect_pairs
from odor_marl.evaluation.rollout import rollout
from odor_marl.io import write_json
from odor_marl.plume import write_bank
from odor_marl.seeds import TRAINING_OFFSET
from odor_marl.world.core import SearchCore

TEACHER = {"surge_time": 2.0, "amplitude": 4.0, "growth": 0.25, "cast_angle": 75.0}


def learner_rate(clone, env, config, algorithm: str, worlds: int, steps: int) -> float:
    run = TrainConfig(episodes=worlds * 1000, snapshot_every=worlds * 1000, worlds=worlds, reuse_plume=False,
                      algorithm=algorithm)  # fmt: skip
    trainer = Trainer(clone, env, config, run)
    start = time.perf_counter()
    while trainer.robot_steps[0] < steps:
        trainer.run_episodes()
    return float(trainer.robot_steps[0] / (time.perf_counter() - start))


def collection_rate(clone, env, worlds: int, steps: int, skip_finished: bool) -> float:
    controller, done, batch = ActorController(clone), 0, 0
    start = time.perf_counter()
    while done < steps:
        core = SearchCore(env, batch_size=worlds)
        core._advance_some = core._advance_some and skip_finished
        for step in rollout(core, controller.act, TRAINING_OFFSET + np.arange(worlds) + batch * worlds):
            done += int(step.running.sum())
        batch += 1
    return done / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="robot-steps per case and repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--realisations", type=int, default=256, help="plume realisations in the bank")
    parser.add_argument("--million", action="store_true", help="also time 10^6 robot-steps of PPO from the bank")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", "plume bank .* holds the plumes of seeds")  # the bank is cycled on purpose
    env, _ = memory_envs("search_lateral_v0", 0.1, TEACHER["cast_angle"])
    pairs = collect_pairs(teacher_of(env, TEACHER), env, 100, 0)
    clone, _ = train_supervised(pairs["state"], pairs["action"], actor_config(env, 16), SupervisedConfig(seed=0))
    study = LearningConfig()
    folder = Path(tempfile.mkdtemp(prefix="bench_learning_")) / "bank"
    began = time.perf_counter()
    write_bank(folder, env.plume, args.realisations, env.max_steps, env.step_duration, first_seed=TRAINING_OFFSET,
               progress=False)  # fmt: skip
    bank_s = time.perf_counter() - began
    bank = dataclasses.replace(env, plume=dataclasses.replace(env.plume, model=f"bank:{folder}"))
    cases = {
        "collection, live, every plume to the batch's end": lambda: collection_rate(clone, env, 64, args.steps, False),
        "collection, live, running worlds' plumes only": lambda: collection_rate(clone, env, 64, args.steps, True),
        "collection, training bank": lambda: collection_rate(clone, bank, 64, args.steps, True),
        "ppo, live": lambda: learner_rate(clone, env, PPOConfig(), "ppo", study.ppo_worlds, args.steps),
        "ppo, training bank": lambda: learner_rate(clone, bank, PPOConfig(), "ppo", study.ppo_worlds, args.steps),
        "es, training bank": lambda: learner_rate(clone, bank, ESConfig(), "es", study.es_worlds, args.steps),
        "ddpg (task horizon), training bank": lambda: learner_rate(clone, bank, HORIZON_DDPG, "ddpg",
                                                                   study.ddpg_worlds, args.steps),
    }  # fmt: skip
    rates: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, case in cases.items():
            rates[name].append(case())
    medians = {name: statistics.median(r) for name, r in rates.items()}
    print(f"bank of {args.realisations} realisations x {env.max_steps} steps written in {bank_s:.0f} s")
    for name, rate in medians.items():
        print(f"{name:50s} {rate:8.0f} robot-steps/s   (10^6 in {1e6 / rate / 60:.1f} min)")
    names = list(medians)
    print(f"running worlds' plumes only / every plume: {medians[names[1]] / medians[names[0]]:.2f}x; training bank / "
          f"live (running worlds only): collection {medians[names[2]] / medians[names[1]]:.2f}x, PPO "
          f"{medians[names[4]] / medians[names[3]]:.2f}x")  # fmt: skip
    million = None
    if args.million:
        began = time.perf_counter()
        learner_rate(clone, bank, PPOConfig(), "ppo", study.ppo_worlds, 1_000_000)
        million = time.perf_counter() - began
        print(f"10^6 robot-steps of PPO from the clone on the training bank: {million:.0f} s ({million / 60:.1f} min)")
    shutil.rmtree(folder.parent)
    write_json("results/bench_learning.json", {"robot_steps_per_s": medians, "all": rates, "steps": args.steps,
                                                "bank_seconds": bank_s, "ppo_million_seconds": million,
                                                "load_average": os.getloadavg(), "cpu": platform.processor(),
                                                "cores": os.cpu_count()})  # fmt: skip


if __name__ == "__main__":
    main()
