"""odor-marl: robotic odour-source search in a filament plume, for one robot or many."""

from odor_marl import numerics

numerics.pin()  # before numpy, numba and torch load: the same numbers on any x86-64 CPU

import gymnasium

from odor_marl.config import PRESETS, SearchConfig, make_config
from odor_marl.core import SearchCore
from odor_marl.plume import FilamentPlume, GaussianPlume, PlumeConfig, PlumeModel
from odor_marl.search_env import OdorSearchEnv, aec_env, parallel_env

#: PettingZoo's convention: ``env()`` is the AEC env, ``parallel_env()`` the parallel one.
env = aec_env

__all__ = [
    "PRESETS",
    "FilamentPlume",
    "GaussianPlume",
    "OdorSearchEnv",
    "PlumeConfig",
    "PlumeModel",
    "SearchConfig",
    "SearchCore",
    "aec_env",
    "env",
    "make_config",
    "parallel_env",
]
__version__ = "0.1.0"

numerics.warn_if_unpinned()

if "odor_marl/PlumeSearch-v0" not in gymnasium.registry:
    gymnasium.register(id="odor_marl/PlumeSearch-v0", entry_point="odor_marl.gym_env:PlumeSearchEnv")
