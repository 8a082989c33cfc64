"""The PettingZoo ``ParallelEnv``: N robots, K sources; a B = 1 view of ``SearchCore``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium.spaces import Box
from gymnasium.utils import EzPickle
from pettingzoo import ParallelEnv

from odor_marl.plume.filament import MAX_SEED
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.core import TRUNCATED, SearchCore

RENDER_MODES = ("human", "rgb_array")
#: The keys of every info dict; ``status`` is a code of ``odor_marl.world.core.STATUS``; the last two are the
#: running straight-line distance from the start and the path length over it (1 before the robot moves),
#: the paper's distance overhead at the robot's last step.
INFO_KEYS = ("position", "heading", "path_length", "steps", "status", "found_source", "reading",
             "straight_line_distance", "distance_overhead")  # fmt: skip


class OdorSearchEnv(ParallelEnv, EzPickle):
    """Odour-source search for ``robot_0 ... robot_{N-1}``; see ``SearchConfig`` for every option.

    Observations and actions are float32 Boxes, identical for all robots (also as the public dicts
    ``observation_spaces`` / ``action_spaces``); actions are clipped to [-1, 1] (NaN or inf raise).
    Actions for robots that have finished are ignored (libraries such as TorchRL send actions for every
    robot of a group); a name that is no robot's raises. Infos hold finite numbers only, with the same keys
    at every step (``INFO_KEYS``): the status as a code (``odor_marl.world.core.STATUS``), and the running
    straight-line distance and distance overhead, the paper's figures at the robot's last step. Seeding
    only through ``reset(seed=...)``: the episode then uses exactly that world seed (so it matches world
    ``seed`` of a batched ``SearchCore``); later resets without a seed draw their seeds from a generator
    seeded by it.

    With ``frozen_agents`` every robot stays in ``agents`` until the episode is over; then each reports
    ``terminated`` if its own outcome is terminal (a source found, the area left, all sources found) and
    every robot reports ``truncated`` if the step limit ended the episode, so that "all terminated or all
    truncated" (RLlib's convention) always ends it. Without it, the robots that leave at the step limit all
    report ``truncated`` (one that found a source then also reports ``terminated``), for the same reason.
    """

    metadata = {"render_modes": list(RENDER_MODES), "name": "odor_search_v0", "is_parallelizable": True,
                "render_fps": 4}  # fmt: skip

    def __init__(self, config: str | Path | SearchConfig | dict = "paper", render_mode: str | None = None,
                 **overrides: Any) -> None:  # fmt: skip
        EzPickle.__init__(self, config, render_mode, **overrides)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode = {render_mode!r} is not one of {list(RENDER_MODES)} or None")
        self.config = make_config(config, **overrides)
        self.render_mode = render_mode
        self.core = SearchCore(self.config, batch_size=1)
        self.possible_agents = [f"robot_{i}" for i in range(self.config.n_robots)]
        self.agents: list[str] = []
        low, high = self.core.obs_bounds
        size = self.config.action_size
        self.observation_spaces = {a: Box(low, high, dtype=np.float32) for a in self.possible_agents}
        self.action_spaces = {a: Box(-1.0, 1.0, (size,), dtype=np.float32) for a in self.possible_agents}
        self.state_space = Box(*self.core.state_bounds(), dtype=np.float32)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._seeder: np.random.Generator | None = None
        self.episode_seed: int | None = None
        self.trajectory: list[np.ndarray] = []
        self._figure = None

    def __getstate__(self) -> dict:
        """Pickle and deepcopy carry the whole state, so a copy continues the episode exactly (EzPickle's
        default would rebuild a fresh, never-reset env); an open window is not copied."""
        return {k: v for k, v in vars(self).items() if k != "_figure"}

    def __setstate__(self, state: dict) -> None:
        vars(self).update(state)
        self._figure = None

    @property
    def seeded(self) -> bool:
        """Whether a reset has fixed the seed sequence (later unseeded resets continue it)."""
        return self._seeder is not None

    def observation_space(self, agent: str) -> Box:
        return self.observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> Box:
        return self.action_spaces[self._check_agent(agent)]

    def _check_agent(self, agent: str) -> str:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return agent

    # ----------------------------------------------------------------------------------------- reset
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < MAX_SEED:
                raise ValueError(f"seed must be an integer in [0, 2**62), got {seed!r}")
            self._seeder = np.random.default_rng(int(seed))
            self.episode_seed = int(seed)
        else:
            if self._seeder is None:
                self._seeder = np.random.default_rng()
            self.episode_seed = int(self._seeder.integers(2**31))
        obs = self.core.reset(self.episode_seed)[0]
        self.agents = self.possible_agents[:]
        self.trajectory = [self.core.pos[0].copy()]
        infos = self._infos(self.agents)
        if self.render_mode == "human":
            self.render()
        return {a: obs[i] for a, i in self._index.items()}, infos

    # ------------------------------------------------------------------------------------------ step
    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("the episode is over: call reset() first")
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict {{agent: action}}, got {type(actions).__name__}")
        if not self._index.keys() >= actions.keys():
            unknown = sorted(set(actions) - set(self.possible_agents))
            raise ValueError(f"actions for unknown agents {unknown}; agents are {self.possible_agents}")
        running = self.core.active[0].tolist()
        missing = [a for a in self.agents if a not in actions and running[self._index[a]]]
        if missing:
            raise ValueError(f"missing actions for running agents {missing}")
        full = np.zeros((1, self.config.n_robots, self.config.action_size))
        acting = {a: action for a, action in actions.items() if running[self._index[a]]}  # others are ignored
        if acting:
            full[0, [self._index[a] for a in acting]] = self._checked_actions(acting)
        obs, reward, terminated, truncated = self.core.step(full)
        obs, reward, terminated, truncated = obs[0], reward[0], terminated[0], truncated[0]
        self.trajectory.append(self.core.pos[0].copy())
        over = not self.core.active[0].any()
        if self.config.frozen_agents:  # everyone stays until the episode is over, then all leave
            status = self.core.status[0]
            terminated = np.full_like(terminated, over) & (status != TRUNCATED)
            truncated = np.full_like(truncated, over and bool((status == TRUNCATED).any()))
        elif truncated.any():  # the step limit: a robot that found a source now leaves truncated too
            truncated = truncated | terminated
        out_obs, out_rew, out_term, out_trunc = {}, {}, {}, {}
        out_info = self._infos(self.agents)
        reward, terminated, truncated = reward.tolist(), terminated.tolist(), truncated.tolist()
        for agent in self.agents:
            i = self._index[agent]
            out_obs[agent] = obs[i]
            out_rew[agent] = reward[i]
            out_term[agent] = terminated[i]
            out_trunc[agent] = truncated[i]
        self.agents = [a for a in self.agents if not (out_term[a] or out_trunc[a])]
        if self.render_mode == "human":
            self.render()
        return out_obs, out_rew, out_term, out_trunc, out_info

    def _checked_actions(self, acting: dict[str, Any]) -> np.ndarray:
        """(n, A) floats of the running robots' actions ``acting``; anything but real, finite arrays of shape (A,)
        is refused naming its robot (the per-robot checks run only when the stacked one fails)."""
        size = self.config.action_size
        try:
            stacked = np.asarray(list(acting.values()))
        except ValueError:  # shapes that do not stack
            stacked = np.empty(0, dtype=object)
        if stacked.dtype.kind in "biuf" and stacked.shape == (len(acting), size) and np.isfinite(stacked).all():
            return stacked
        for agent, action in acting.items():
            if np.iscomplexobj(action):
                raise ValueError(f"action of {agent} must be real numbers, got complex {action}")
            a = np.asarray(action, dtype=float)
            if a.shape != (size,):
                raise ValueError(f"action of {agent} must have shape ({size},), got {a.shape}")
            if not np.isfinite(a).all():
                raise ValueError(f"action of {agent} is not finite: {a}")
        raise ValueError(f"actions must be real numbers of shape ({size},), got {acting}")

    def _infos(self, agents: list[str]) -> dict[str, dict[str, Any]]:
        infos = robot_infos(self.core, 0, [self._index[a] for a in agents])
        return dict(zip(agents, infos, strict=True))

    def state(self) -> np.ndarray:
        return self.core.state()[0]

    # ------------------------------------------------------------------------------------- render
    def render(self, mode: str | None = None) -> np.ndarray | None:
        """A frame (``rgb_array``) or a window (``human``) in the constructor's ``render_mode``; ``mode``, if
        given (RLlib passes one), must be that mode."""
        if mode is not None and mode != self.render_mode:
            raise ValueError(f"render mode {mode!r} differs from the env's render_mode {self.render_mode!r}")
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode to the constructor")
            return None
        from odor_marl.envs.rendering import render_frame, show_frame

        frame = render_frame(self.core, np.array(self.trajectory))
        if self.render_mode == "human":
            self._figure = show_frame(frame, self._figure)
            return None
        return frame

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None


def robot_infos(core: SearchCore, row: int, robots: list[int]) -> list[dict[str, Any]]:
    """The info dicts (``INFO_KEYS``, finite numbers only) of ``robots`` in world ``row`` of ``core``.

    The straight line and the overhead are ``SearchCore.distance_overhead``'s expressions in Python floats (the
    same IEEE operations, so the same numbers), the overhead 1 before the robot has moved."""
    position = core.pos[row].astype(np.float32)
    xy, start, heading, path, steps, status, found, reading = (
        a.tolist() for a in (core.pos[row], core.start[row], core.heading[row], core.path[row], core.steps[row],
                             core.status[row], core.found_source[row], core.reading[row]))  # fmt: skip
    infos = []
    for i in robots:
        dx, dy = xy[i][0] - start[i][0], xy[i][1] - start[i][1]
        straight = math.sqrt(dx * dx + dy * dy)
        infos.append({"position": position[i], "heading": heading[i], "path_length": path[i], "steps": steps[i],
                      "status": status[i], "found_source": found[i], "reading": reading[i],
                      "straight_line_distance": straight,
                      "distance_overhead": path[i] / straight if straight > 0 else 1.0})  # fmt: skip
    return infos


def parallel_env(config: str | Path | SearchConfig | dict = "paper", render_mode: str | None = None,
                 **overrides: Any) -> OdorSearchEnv:  # fmt: skip
    """The N-robot, K-source search as a native PettingZoo ``ParallelEnv``.

    ``config`` is a preset name (``odor_marl.world.config.PRESETS``), a ``SearchConfig``, a dict, or a path to a
    YAML/JSON file; ``overrides`` replace single fields of ``SearchConfig`` or ``PlumeConfig``.
    """
    return OdorSearchEnv(config, render_mode=render_mode, **overrides)


def aec_env(config: str | Path | SearchConfig | dict = "paper", render_mode: str | None = None,
            **overrides: Any):  # fmt: skip
    """The same search as a PettingZoo AEC env, robots acting in turn (PettingZoo's ``parallel_to_aec``)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(config, render_mode=render_mode, **overrides))
