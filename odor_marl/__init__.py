"""odor-marl: robotic odour-source search in a filament plume, for one robot or many.

The names below load their modules on first use (PEP 562): a config can be read and checked (the command line's
one-line errors) without loading torch or the compiled kernels.
"""

from odor_marl import numerics

numerics.pin()  # before numpy, numba and torch load: the same numbers on any x86-64 CPU

import gymnasium

from odor_marl.lazy import lazy_names

#: Each public name and the module that holds it. PettingZoo's convention: ``env()`` is the AEC env,
#: ``parallel_env()`` the parallel one.
_HOMES = {"PRESETS": "world.config", "SearchConfig": "world.config", "make_config": "world.config",
          "SearchCore": "world.core",
          "FilamentPlume": "plume", "GaussianPlume": "plume", "PlumeConfig": "plume", "PlumeModel": "plume",
          "OdorSearchEnv": "envs.search_env", "aec_env": "envs.search_env", "env": "envs.search_env:aec_env",
          "parallel_env": "envs.search_env"}  # fmt: skip
__all__ = sorted(_HOMES)
__version__ = "0.1.0"

__getattr__, __dir__ = lazy_names(__name__, _HOMES, globals())

numerics.warn_if_unpinned()

if "odor_marl/PlumeSearch-v0" not in gymnasium.registry:
    from odor_marl.world.tasks import gym_ids

    gymnasium.register(id="odor_marl/PlumeSearch-v0", entry_point="odor_marl.envs.gym_env:PlumeSearchEnv")
    for _id, _preset in gym_ids().items():  # one id per single-robot task and paper preset
        gymnasium.register(id=_id, entry_point="odor_marl.envs.gym_env:PlumeSearchEnv", kwargs={"config": _preset})
