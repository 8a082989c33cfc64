"""The single-robot Gymnasium env ``odor_marl/PlumeSearch-v0``: the N = 1 ParallelEnv, unwrapped."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from odor_marl.envs.search_env import RENDER_MODES, OdorSearchEnv
from odor_marl.world.config import SearchConfig


class PlumeSearchEnv(gymnasium.Env):
    """One robot, ``gymnasium.Env`` API; same rules, seeds and infos as ``OdorSearchEnv``.

    ``gymnasium.make("odor_marl/PlumeSearch-v0", config="paper_test")``.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 4}

    def __init__(self, config: str | Path | SearchConfig | dict = "paper", render_mode: str | None = None,
                 **overrides: Any) -> None:  # fmt: skip
        self.par = OdorSearchEnv(config, render_mode=render_mode, **overrides)
        if self.par.config.n_robots != 1:
            raise ValueError(f"PlumeSearch-v0 is single-robot: n_robots must be 1, got {self.par.config.n_robots}")
        self.render_mode = render_mode
        self.observation_space = self.par.observation_space("robot_0")
        self.action_space = self.par.action_space("robot_0")

    @property
    def config(self) -> SearchConfig:
        return self.par.config

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if seed is None and not self.par.seeded:  # first reset without a seed: use gymnasium's generator
            seed = int(self.np_random.integers(2**31))
        obs, infos = self.par.reset(seed=seed, options=options)
        return obs["robot_0"], infos["robot_0"]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, rew, term, trunc, info = self.par.step({"robot_0": action})
        return obs["robot_0"], rew["robot_0"], term["robot_0"], trunc["robot_0"], info["robot_0"]

    def render(self) -> np.ndarray | None:
        return self.par.render()

    def close(self) -> None:
        self.par.close()

