"""MCOTSK, the multi-continuous-output TSK fuzzy actor (Eqs. 1-5), its supervised training (Eq. 6) and its
reinforced training (``mcofis.algorithms``: DDPG, Eqs. 7-10; ``mcofis.trainer``: the multi-robot loop).

The names below load their modules on first use (PEP 562): the settings (``mcofis.config``) can be read and
checked without loading torch."""

from odor_marl import numerics  # isort: skip  (first: pins the numeric code paths before numpy and torch load)
from odor_marl.lazy import lazy_names  # isort: skip

#: Each public name and the module that holds it.
_HOMES = {"DDPG": "algorithms.ddpg", "DDPGConfig": "config", "ActorController": "controller", "MCOTSK": "model",
          "MCOTSKConfig": "config", "LEARNERS": "config", "SupervisedConfig": "config", "TrainConfig": "config",
          "Trainer": "trainer", "train": "trainer", "train_supervised": "supervised"}  # fmt: skip
__all__ = sorted(_HOMES)

__getattr__, __dir__ = lazy_names(__name__, _HOMES, globals())

numerics.warn_if_unpinned()  # torch imported before odor_marl keeps its CPU-specific kernels
