"""The env under PettingZoo's module convention: ``odor_search_v0.env()`` gives the AEC env,
``odor_search_v0.parallel_env()`` the parallel one, ``odor_search_v0.raw_env`` is the class.

    from odor_marl import odor_search_v0
    env = odor_search_v0.parallel_env("multi_4x2")
"""

from odor_marl.search_env import OdorSearchEnv as raw_env
from odor_marl.search_env import aec_env as env
from odor_marl.search_env import parallel_env

__all__ = ["env", "parallel_env", "raw_env"]
