"""The plume world: Farrell et al. (2002) wind and filament (puff) odour model, batched over worlds.

The names below load their modules on first use (PEP 562), so a config can be read and checked without
loading the compiled kernels.
"""

from odor_marl.lazy import lazy_names

#: Each public name and the module that holds it.
_HOMES = {"BankPlume": "bank", "write_bank": "bank", "PlumeConfig": "config", "allow_imports": "factory",
          "make_plume": "factory", "register_plume": "factory", "FilamentPlume": "filament",
          "GaussianPlume": "gaussian", "PlumeModel": "protocol", "RecordedPlume": "recorded"}  # fmt: skip
__all__ = sorted(_HOMES)


__getattr__, __dir__ = lazy_names(__name__, _HOMES, globals())
