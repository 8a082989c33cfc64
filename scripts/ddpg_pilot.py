"""Pilot of the reinforced stage: DDPG from the behaviour-cloned actor, then a Monte Carlo test of snapshots.

    odor-marl collect && odor-marl bc && python scripts/ddpg_pilot.py    # ~1.5 minutes

Trains 360 episodes on ``paper`` (one replayed plume, the authors' choice) and evaluates the teacher and
the snapshots at 0, 120, 240 and 360 episodes on ``paper_test`` (200 trials, seed 0). A stand-in until
``odor-marl train`` / ``reproduce`` exist.
"""

from __future__ import annotations

import time

import numpy as np

from baselines import FuzzyLevyTaxis
from mcofis.controller import ActorController
from mcofis.ddpg import DDPGConfig, train
from mcofis.model import MCOTSK
from odor_marl import make_config
from odor_marl.evaluation import evaluate

ACTOR = "results/bc/actor.pt"


def main() -> None:
    actor = MCOTSK.load(ACTOR)
    start = time.perf_counter()
    history = train(actor, make_config("paper"), DDPGConfig(episodes=360, seed=0))
    print(f"360 episodes in {time.perf_counter() - start:.0f} s")
    rewards = np.array(history["episode_reward"]).reshape(-1, 20).mean(axis=1)
    print("mean reward per 20 episodes:", np.round(rewards, 1).tolist())
    policies = {"teacher": FuzzyLevyTaxis()}
    for episode in (0, 120, 240, 360):
        snapshot = MCOTSK.load(ACTOR)
        snapshot.load_state_dict(history["snapshots"][episode])
        policies[f"episode {episode}"] = ActorController(snapshot)
    results, _ = evaluate(policies, "paper_test", trials=200, seed=0, progress=False)
    for name, m in results.items():
        lo, hi = m["success_ci"]
        print(f"{name:12s} success {m['success_rate']:.1%} ({lo:.1%}-{hi:.1%})")


if __name__ == "__main__":
    main()
