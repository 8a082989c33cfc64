"""Learning algorithms for the robots' actors, each a ``Learner`` that a ``mcofis.trainer.Trainer`` drives (its
names load their modules on first use, as ``mcofis``'s do)."""

from odor_marl.lazy import lazy_names

_HOMES = {"DDPG": "ddpg", "DDPGConfig": "ddpg", "Learner": "learner", "StackedDDPG": "ddpg"}
__all__ = sorted(_HOMES)


__getattr__, __dir__ = lazy_names(__name__, _HOMES, globals())
