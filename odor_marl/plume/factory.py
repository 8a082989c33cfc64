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

from odor_marl.plume.bank import PREFIX, BankPlume, bank_folder
from odor_marl.plume.config import PlumeConfig
from odor_marl.plume.filament import FilamentPlume
from odor_marl.plume.gaussian import GaussianPlume
from odor_marl.plume.protocol import PlumeModel
from odor_marl.plume.recorded import RecordedPlume

_MODELS: dict[str, type] = {"filament": FilamentPlume, "gaussian": GaussianPlume}
_imports = {"allowed": False}


def allow_imports(allowed: bool = True) -> None:
    """Let ``PlumeConfig.model`` name a ``"module:Class"`` path (importing the module runs its code)."""
    _imports["allowed"] = bool(allowed)


def register_plume(name: str, cls: type) -> None:
    """Make ``PlumeConfig(model=name)`` build ``cls(config, batch_size)``."""
    if name == "recorded" or ":" in name:
        raise ValueError(f"plume model name {name!r} is reserved or contains ':'")
    _MODELS[name] = cls


def plume_class(model: str) -> type:
    """The class a ``PlumeConfig.model`` string names (``recorded``: ``RecordedPlume``; ``bank:PATH``:
    ``BankPlume``, the folder checked when the plume is made)."""
    if model == "recorded":
        return RecordedPlume
    if model.startswith(PREFIX):
        bank_folder(model)
        return BankPlume
    if model in _MODELS:
        return _MODELS[model]
    module, sep, name = model.partition(":")
    if not sep:
        raise ValueError(f"plume model = {model!r} is not one of {[*_MODELS, 'recorded']}, 'bank:PATH' or a "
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
    if cls in (RecordedPlume, BankPlume):
        return cls(config, batch_size, n_intervals, interval)
    try:
        plume = cls(config, batch_size)
    except TypeError as err:
        raise ValueError(f"plume model = {config.model!r} cannot be built as cls(config, batch_size): {err}") from None
    if not isinstance(plume, PlumeModel):
        raise ValueError(f"plume model = {config.model!r} does not implement odor_marl.plume.PlumeModel")
    return plume
