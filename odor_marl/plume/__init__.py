"""The plume world: Farrell et al. (2002) wind and filament (puff) odour model, batched over worlds.

The names below load their modules on first use (PEP 562), so a config can be read and checked without
loading the compiled kernels.
"""

from importlib import import_module

#: Each public name and the module that holds it.
_HOMES = {"BankPlume": "bank", "write_bank": "bank", "PlumeConfig": "config", "allow_imports": "factory",
          "make_plume": "factory", "register_plume": "factory", "FilamentPlume": "filament",
          "GaussianPlume": "gaussian", "PlumeModel": "protocol", "RecordedPlume": "recorded"}  # fmt: skip
__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(import_module(f"odor_marl.plume.{_HOMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'odor_marl.plume' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
