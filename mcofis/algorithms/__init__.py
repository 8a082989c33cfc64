"""Learning algorithms for the robots' actors, each a ``Learner`` that a ``mcofis.trainer.Trainer`` drives."""

from mcofis.algorithms.ddpg import DDPG, DDPGConfig
from mcofis.algorithms.learner import Learner
from mcofis.algorithms.stacked import StackedDDPG

__all__ = ["DDPG", "DDPGConfig", "Learner", "StackedDDPG"]
