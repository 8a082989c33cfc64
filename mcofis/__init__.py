"""MCOTSK, the multi-continuous-output TSK fuzzy actor (Eqs. 1-5), its supervised training (Eq. 6) and its
reinforced training (``mcofis.algorithms``: DDPG, Eqs. 7-10; ``mcofis.trainer``: the multi-robot loop)."""

from odor_marl import numerics  # isort: skip  (first: pins the numeric code paths before numpy and torch load)
from mcofis.algorithms import DDPG, DDPGConfig
from mcofis.controller import ActorController
from mcofis.model import MCOTSK, MCOTSKConfig
from mcofis.supervised import SupervisedConfig, train_supervised
from mcofis.trainer import RunsTrainer, TrainConfig, Trainer, train

numerics.warn_if_unpinned()  # torch imported before odor_marl keeps its CPU-specific kernels

__all__ = ["DDPG", "MCOTSK", "ActorController", "DDPGConfig", "MCOTSKConfig", "RunsTrainer", "SupervisedConfig",
           "TrainConfig", "Trainer", "train", "train_supervised"]  # fmt: skip
