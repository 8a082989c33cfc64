"""odor-marl: robotic odour-source search in a filament plume, for one robot or many.

The names below load their modules on first use (PEP 562): a config can be read and checked (the command line's
one-line errors) without loading torch or the compiled kernels.
"""

from odor_marl import numerics

numerics.pin()  # before numpy, numba and torch load: the same numbers on any x86-64 CPU

from importlib import import_module

import gymnasium

#: Each public name and the module that holds it. PettingZoo's convention: ``env()`` is the AEC env,
#: ``parallel_env()`` the parallel one.
_HOMES = {"PRESETS": ("config", "PRESETS"), "SearchConfig": ("config", "SearchConfig"),
          "make_config": ("config", "make_config"), "SearchCore": ("core", "SearchCore"),
          "FilamentPlume": ("plume", "FilamentPlume"), "GaussianPlume": ("plume", "GaussianPlume"),
          "PlumeConfig": ("plume", "PlumeConfig"), "PlumeModel": ("plume", "PlumeModel"),
          "OdorSearchEnv": ("search_env", "OdorSearchEnv"), "aec_env": ("search_env", "aec_env"),
          "env": ("search_env", "aec_env"), "parallel_env": ("search_env", "parallel_env")}  # fmt: skip
__all__ = sorted(_HOMES)
__version__ = "0.1.0"


def __getattr__(name: str):
    if name in _HOMES:
        module, attribute = _HOMES[name]
        value = getattr(import_module(f"odor_marl.{module}"), attribute)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'odor_marl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])


numerics.warn_if_unpinned()

if "odor_marl/PlumeSearch-v0" not in gymnasium.registry:
    gymnasium.register(id="odor_marl/PlumeSearch-v0", entry_point="odor_marl.gym_env:PlumeSearchEnv")
