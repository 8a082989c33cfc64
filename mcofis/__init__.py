"""MCOTSK, the multi-continuous-output TSK fuzzy actor (Eqs. 1-5), and its supervised training."""

from mcofis.controller import ActorController
from mcofis.model import MCOTSK, MCOTSKConfig
from mcofis.supervised import SupervisedConfig, train_supervised

__all__ = ["MCOTSK", "ActorController", "MCOTSKConfig", "SupervisedConfig", "train_supervised"]
