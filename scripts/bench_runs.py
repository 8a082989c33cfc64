"""Runs as a batch dimension: S DDPG runs stacked in one process against S runs one after another.

Two measurements, side by side in one process (medians of ``--repeats``):
1. one learning step (``DDPG.update``, batch 32, the paper's networks) of S lone learners, one after another,
   against one ``StackedDDPG.update`` of S members;
2. ``--episodes`` training episodes on ``paper`` from the grid initialisation: S one-run ``Trainer`` runs in
   turn against one ``Trainer`` of S runs.

    python scripts/bench_runs.py                 # S = 5
    python scripts/bench_runs.py --runs 10 --episodes 20
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (pins the numeric code paths before torch loads)

import argparse
import time

import numpy as np
import torch

from mcofis.algorithms.ddpg import DDPG, StackedDDPG
from mcofis.config import DDPGConfig, TrainConfig
from mcofis.model import MCOTSK
from mcofis.trainer import Trainer
from odor_marl import make_config


def _actor(seed: int) -> MCOTSK:
    torch.manual_seed(seed)
    actor = MCOTSK()
    actor.init_grid()
    return actor.eval()


def _learner(seed: int) -> DDPG:
    learner = DDPG(_actor(seed), DDPGConfig(), seed=seed)
    rng = np.random.default_rng(seed)
    n = 1000
    learner.buffer.add((5 * rng.standard_normal((n, 2))).astype(np.float32),
                       rng.uniform(-1, 1, (n, 3)).astype(np.float32),
                       rng.standard_normal(n).astype(np.float32), (5 * rng.standard_normal((n, 2))).astype(np.float32),
                       np.zeros(n, np.float32))  # fmt: skip
    return learner


def _timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5, help="S, the runs stacked")
    p.add_argument("--steps", type=int, default=200, help="learning steps per repeat of measurement 1")
    p.add_argument("--episodes", type=int, default=10, help="training episodes per run in measurement 2")
    p.add_argument("--repeats", type=int, default=5, help="repeats of each measurement (medians)")
    args = p.parse_args()
    s = args.runs
    torch.set_num_threads(1)

    lone = [_learner(k) for k in range(s)]
    stacked = StackedDDPG([_learner(k) for k in range(s)], [torch.Generator().manual_seed(k) for k in range(s)])
    every = np.ones(s, bool)

    def lone_steps() -> None:
        for _ in range(args.steps):
            for learner in lone:
                learner.update()

    def stacked_steps() -> None:
        for _ in range(args.steps):
            stacked.update(every)

    lone_steps(), stacked_steps()  # warm up
    t_lone, t_stacked = _timed(lone_steps, args.repeats) / args.steps, _timed(stacked_steps, args.repeats) / args.steps
    print(f"one learning step, S = {s}: {s} lone updates {1e3 * t_lone:.2f} ms, one stacked update "
          f"{1e3 * t_stacked:.2f} ms: {t_stacked / t_lone:.2f} of the lone cost ({t_lone / t_stacked:.1f}x)")

    search = make_config("paper")
    configs = [TrainConfig(episodes=args.episodes, seed=k) for k in range(s)]

    def trainers() -> None:
        for c in configs:
            trainer = Trainer(_actor(c.seed), search, None, c)
            while trainer.episode < c.episodes:
                trainer.run_episodes()

    def runs() -> None:
        trainer = Trainer([_actor(c.seed) for c in configs], search, None, configs)
        while trainer.episode < args.episodes:
            trainer.run_episodes()

    t_lone, t_runs = _timed(trainers, args.repeats), _timed(runs, args.repeats)
    print(f"{args.episodes} training episodes on paper, S = {s}: {s} one-run Trainers in turn {t_lone:.1f} s, "
          f"one Trainer of {s} runs {t_runs:.1f} s: {t_runs / t_lone:.2f} of the time ({t_lone / t_runs:.1f}x)")


if __name__ == "__main__":
    main()
