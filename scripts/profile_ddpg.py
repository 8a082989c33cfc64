"""Where a DDPG training run spends its time: 60 episodes on ``paper`` from the behaviour-cloned actor.

python scripts/profile_ddpg.py      # needs results/bc/actor.pt (odor-marl collect && odor-marl bc)
"""

from __future__ import annotations

import cProfile
import pstats

from mcofis.config import TrainConfig
from mcofis.model import MCOTSK
from mcofis.trainer import Trainer
from odor_marl import make_config


def main() -> None:
    trainer = Trainer(MCOTSK.load("results/bc/actor.pt"), make_config("paper"), configs=TrainConfig(episodes=60))
    prof = cProfile.Profile()
    prof.enable()
    while trainer.episode < 60:
        trainer.run_episodes()
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt

    def share(name: str, file: str) -> float:
        return sum(v[3] for k, v in stats.stats.items() if k[2] == name and k[0].endswith(file)) / total

    print(
        f"60 episodes, {total:.1f} s under the profiler: DDPG.update {share('update', 'ddpg.py'):.0%}, "
        f"SearchCore.step {share('step', 'core.py'):.0%}, acting {share('act', 'ddpg.py'):.0%}, "
        f"replay sampling {share('sample', 'replay.py'):.0%}"
    )


if __name__ == "__main__":
    main()
