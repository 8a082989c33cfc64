"""The env under PettingZoo's module convention: ``odor_search_v0.env()`` gives the AEC env,
``odor_search_v0.parallel_env()`` the parallel one, ``odor_search_v0.raw_env`` is the class.

    from odor_marl.envs import odor_search_v0
    env = odor_search_v0.parallel_env("multi_4x2", max_cycles=50)

``max_cycles`` is PettingZoo's name for the step limit (its ``max_cycles_test`` passes it); it sets the
config's ``max_steps``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from odor_marl.envs.search_env import OdorSearchEnv as raw_env
from odor_marl.envs.search_env import aec_env
from odor_marl.envs.search_env import parallel_env as _parallel_env
from odor_marl.world.config import SearchConfig


def _with_limit(overrides: dict[str, Any], max_cycles: int | None) -> dict[str, Any]:
    return overrides if max_cycles is None else {**overrides, "max_steps": max_cycles}


def parallel_env(config: str | Path | SearchConfig | dict = "paper", render_mode: str | None = None,
                 max_cycles: int | None = None, **overrides: Any) -> raw_env:  # fmt: skip
    """``odor_marl.parallel_env``, with ``max_cycles`` for ``max_steps``."""
    return _parallel_env(config, render_mode=render_mode, **_with_limit(overrides, max_cycles))


def env(config: str | Path | SearchConfig | dict = "paper", render_mode: str | None = None,
        max_cycles: int | None = None, **overrides: Any):  # fmt: skip
    """``odor_marl.env`` (the AEC env), with ``max_cycles`` for ``max_steps``."""
    return aec_env(config, render_mode=render_mode, **_with_limit(overrides, max_cycles))


__all__ = ["env", "parallel_env", "raw_env"]
