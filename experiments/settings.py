"""Every setting of a run as one tree of dataclass configs, and ``--set key=value`` on any of them.

A tree maps section names to configs, e.g. ``{"search": SearchConfig, "ddpg": DDPGConfig, ...}``. A key
is ``section.field`` or a bare field name that only one section of the tree has (``rho=0.99``). A
``SearchConfig`` section takes ``SearchConfig`` and ``PlumeConfig`` fields alike; a dict section holds
such fields as overrides for several envs at once (the reproduction's ``env``: both its training and
its test env). Values are read as YAML (numbers, lists, true/false, null).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from odor_marl.checks import did_you_mean, load_yaml
from odor_marl.plume.config import PlumeConfig
from odor_marl.world.config import SearchConfig, make_config

Tree = dict[str, Any]


def parse_set(pairs: list[str]) -> dict[str, Any]:
    """``["key=value", ...]`` to a dict; values read as YAML (1.2's numbers: ``1e-9`` is a float)."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {pair!r}")
        out[key] = load_yaml(value)
    return out


def field_names(config: Any) -> set[str]:
    """The settable fields of one section's config."""
    env = {f.name for f in dataclasses.fields(SearchConfig)}
    env |= {f.name for f in dataclasses.fields(PlumeConfig) if f.init}
    return env if isinstance(config, SearchConfig | dict) else {f.name for f in dataclasses.fields(config) if f.init}


def apply(tree: Tree, overrides: dict[str, Any]) -> Tree:
    """A copy of ``tree`` with ``overrides`` applied; unknown or ambiguous keys raise ``ValueError``."""
    per_section: dict[str, dict[str, Any]] = {name: {} for name in tree}
    fields = {name: field_names(cfg) for name, cfg in tree.items()}
    for key, value in overrides.items():
        section, dot, name = key.rpartition(".")
        if dot:
            if section not in tree:
                raise ValueError(f"--set {key}: no section {section!r}; sections are {sorted(tree)}")
            if name not in fields[section]:
                raise ValueError(f"--set {key}: {section} has no field {name!r}{did_you_mean(name, fields[section])}; "
                                 f"its fields: {sorted(fields[section])}")  # fmt: skip
        else:
            owners = [s for s in tree if name in fields[s]]
            if not owners:
                known = sorted({f for s in tree for f in fields[s]})
                hint = did_you_mean(name, known) or f"; the sections are {sorted(tree)} ({len(known)} settings)"
                raise ValueError(f"--set {key}: unknown setting{hint}")
            if len(owners) > 1:
                raise ValueError(f"--set {key} is ambiguous: say {' or '.join(f'{s}.{name}' for s in owners)}")
            section = owners[0]
        per_section[section][name] = value
    out = dict(tree)
    for section, changes in per_section.items():
        if not changes:
            continue
        cfg = tree[section]
        if isinstance(cfg, SearchConfig):
            out[section] = make_config(cfg, **changes)
        elif isinstance(cfg, dict):
            out[section] = {**cfg, **changes}
        else:
            out[section] = dataclasses.replace(cfg, **changes)
    return out


def search_config(config: str, pairs: list[str]) -> SearchConfig:
    """The env's config of a command: ``--config`` (a preset or file) with ``--set`` pairs."""
    return apply({"search": make_config(config)}, parse_set(pairs))["search"]


def plume_config(noise: str, pairs: list[str]) -> PlumeConfig:
    """``odor-marl plume``'s config: the default plume with ``--noise`` and ``--set`` pairs; it renders the live
    filament model, so another ``model`` is refused."""
    config = apply({"plume": dataclasses.replace(PlumeConfig(), noise_integration=noise)}, parse_set(pairs))["plume"]
    if config.model != "filament":
        raise ValueError(f"model = {config.model!r}: odor-marl plume renders the live filament model only")
    return config


def to_dict(tree: Tree) -> dict[str, Any]:
    """The tree as plain data (what runs write beside their results)."""
    out = {}
    for name, cfg in tree.items():
        if hasattr(cfg, "to_dict"):
            out[name] = cfg.to_dict()
        else:
            out[name] = _plain(dict(cfg) if isinstance(cfg, dict) else dataclasses.asdict(cfg))
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value
