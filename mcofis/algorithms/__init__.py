"""Learning algorithms for the robots' actors, each a ``Learner`` that a ``mcofis.trainer.Trainer`` drives (its
names load their modules on first use, as ``mcofis``'s do)."""

from importlib import import_module

_HOMES = {"DDPG": "ddpg", "DDPGConfig": "ddpg", "Learner": "learner", "StackedDDPG": "stacked"}
__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(import_module(f"mcofis.algorithms.{_HOMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mcofis.algorithms' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
