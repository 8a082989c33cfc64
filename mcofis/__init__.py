"""MCOTSK, the multi-continuous-output TSK fuzzy actor (Eqs. 1-5), its supervised training (Eq. 6) and its
reinforced training (``mcofis.algorithms``: DDPG, Eqs. 7-10; ``mcofis.trainer``: the multi-robot loop).

The names below load their modules on first use (PEP 562): the settings (``mcofis.config``) can be read and
checked without loading torch."""

from odor_marl import numerics  # isort: skip  (first: pins the numeric code paths before numpy and torch load)
from importlib import import_module

#: Each public name and the module that holds it.
_HOMES = {"DDPG": "algorithms.ddpg", "DDPGConfig": "config", "ActorController": "controller", "MCOTSK": "model",
          "MCOTSKConfig": "config", "RunsTrainer": "trainer", "SupervisedConfig": "config", "TrainConfig": "config",
          "Trainer": "trainer", "train": "trainer", "train_supervised": "supervised"}  # fmt: skip
__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(import_module(f"mcofis.{_HOMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mcofis' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])


numerics.warn_if_unpinned()  # torch imported before odor_marl keeps its CPU-specific kernels
