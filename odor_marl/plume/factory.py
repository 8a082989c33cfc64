"""The plume model a config names (``PlumeConfig.model``), built for B worlds.

``filament`` (the live Farrell model), ``gaussian`` (the analytic mean plume), ``recorded`` (the filament
model recorded at reset and replayed while the seeds repeat), ``"bank:PATH"`` (the filament model replayed
from the plume bank in folder PATH, ``odor_marl.plume.bank``), any name added with ``register_plume``, or,
once ``allow_imports()`` was called (the CLI's ``--allow-import``), a class path ``"package.module:Class"``
(importing a module runs its top-level code, so a config file never does it on its own). A plume class is
constructed as ``cls(config, batch_size)`` and must implement ``PlumeModel``; ``recorded`` and ``bank:``
also take the episode's length (``n_intervals`` steps of ``interval`` s).
"""

from __future__ import annotations

import importlib

from odor_marl.plume.config import BANK_PREFIX, PlumeConfig, bank_folder
from odor_marl.plume.protocol import PlumeModel

#: The built-in models by name, imported when first named (a config is checked without loading the kernels).
_BUILTIN = {"filament": ("odor_marl.plume.filament", "FilamentPlume"),
            "gaussian": ("odor_marl.plume.gaussian", "GaussianPlume"),
            "recorded": ("odor_marl.plume.recorded", "RecordedPlume")}  # fmt: skip
_MODELS: dict[str, type] = {}  # registered in code (register_plume)
_imports = {"allowed": False}
def check_model(model: str) -> None:
    """Refuse a ``PlumeConfig.model`` string that names no model, without loading a built-in one (a config is
    checked before the compiled kernels load)."""
    if model.startswith(BANK_PREFIX):
        bank_folder(model)
    elif model not in _BUILTIN and model not in _MODELS:
        plume_class(model)


def _builtin(name: str) -> type:
    module, cls = _BUILTIN[name]
    return getattr(importlib.import_module(module), cls)


def allow_imports(allowed: bool = True) -> None:
    """Let ``PlumeConfig.model`` name a ``"module:Class"`` path (importing the module runs its code)."""
    _imports["allowed"] = bool(allowed)


def imports_allowed() -> bool:
    """Whether ``allow_imports()`` was called (the CLI's ``--allow-import``): the one switch for every
    ``module:name`` path the command line may import (plume models, ``benchmark --policy``)."""
    return _imports["allowed"]


def register_plume(name: str, cls: type) -> None:
    """Make ``PlumeConfig(model=name)`` build ``cls(config, batch_size)``."""
    if name == "recorded" or ":" in name:
        raise ValueError(f"plume model name {name!r} is reserved or contains ':'")
    _MODELS[name] = cls


def plume_class(model: str) -> type:
    """The class a ``PlumeConfig.model`` string names (``recorded``: ``RecordedPlume``; ``bank:PATH``:
    ``BankPlume``, the folder checked when the plume is made)."""
    if model.startswith(BANK_PREFIX):
        from odor_marl.plume.bank import BankPlume

        bank_folder(model)
        return BankPlume
    if model in _MODELS:
        return _MODELS[model]
    if model in _BUILTIN:
        return _builtin(model)
    module, sep, name = model.partition(":")
    if not sep:
        raise ValueError(f"plume model = {model!r} is not one of {[*_BUILTIN, *_MODELS]}, 'bank:PATH' or a "
                         "'module:Class' path")  # fmt: skip
    if not _imports["allowed"]:
        raise ValueError(f"plume model = {model!r}: importing {module!r} would run its code; allow it with "
                         "--allow-import (Python: odor_marl.plume.allow_imports()), or register_plume it")  # fmt: skip
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"plume model = {model!r}: cannot import it ({err})") from None
    if not isinstance(cls, type):
        raise ValueError(f"plume model = {model!r} is not a class")
    return cls


def make_plume(config: PlumeConfig, batch_size: int, n_intervals: int = 0, interval: float = 1.0) -> PlumeModel:
    """A fresh plume model of ``config.model`` for ``batch_size`` worlds."""
    cls = plume_class(config.model)
    if config.model == "recorded" or config.model.startswith(BANK_PREFIX):
        return cls(config, batch_size, n_intervals, interval)
    try:
        plume = cls(config, batch_size)
    except TypeError as err:
        raise ValueError(f"plume model = {config.model!r} cannot be built as cls(config, batch_size): {err}") from None
    if not isinstance(plume, PlumeModel):
        raise ValueError(f"plume model = {config.model!r} does not implement odor_marl.plume.PlumeModel")
    return plume
