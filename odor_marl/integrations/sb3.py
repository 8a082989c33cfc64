"""A natively batched Stable-Baselines3 ``VecEnv``: B worlds x N robots, one sub-env per robot.

    >>> from stable_baselines3 import PPO
    >>> from stable_baselines3.common.vec_env import VecMonitor
    >>> from odor_marl.integrations.sb3 import make_sb3_vec_env
    >>> venv = VecMonitor(make_sb3_vec_env("multi_4x2", num_worlds=8, seed=0))  # 8 x 4 = 32 sub-envs
    >>> model = PPO("MlpPolicy", venv, n_steps=128).learn(10_000)

Sub-env ``i`` is robot ``n = i % N`` of world ``b = i // N``; all robots share one policy (parameter
sharing, as SuperSuit's ``pettingzoo_env_to_vec_env_v1`` gives). The semantics are those of
``parallel_env(config, frozen_agents=True)``: a robot that has finished keeps its last observation and gets
reward 0 until every robot of its world has finished; then all N robots of that world report done, each
with its last observation in ``infos[i]["terminal_observation"]`` (SB3's auto-reset convention) and
``infos[i]["TimeLimit.truncated"]`` True where the step limit ended that robot, and the world starts its
next episode at once: the observation returned is the new episode's first. The done step's info also
holds the robot's end-of-episode figures (``odor_marl.envs.search_env.INFO_KEYS``, as the ParallelEnv's last
infos).

Seeds, as SB3's ``DummyVecEnv`` and SuperSuit's ``concat_vec_envs_v1`` give them: after ``seed(s)`` the next
``reset()`` starts world b with world seed ``s + b``, and its later episodes draw their seeds from
``numpy.random.default_rng(s + b)``, exactly as ``parallel_env(config, frozen_agents=True)`` does after
``reset(seed=s + b)``. So world b replays that ParallelEnv step for step, and the whole VecEnv replays
SuperSuit's ``concat_vec_envs_v1(pettingzoo_env_to_vec_env_v1(env), B)`` after ``reset(seed=s)``.

Batching: one ``SearchCore`` of B worlds; a world whose episode ends restarts alone (a partial reset,
each world on its own clock), the others going on.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium.spaces import Box
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from odor_marl.envs.search_env import robot_infos
from odor_marl.seeds import EpisodeSeeds
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.core import TRUNCATED, SearchCore
from odor_marl.world.observations import feature_bounds


class SearchVecEnv(VecEnv):
    """B worlds x N robots of ``config`` as an SB3 ``VecEnv`` of ``num_envs = B * N`` sub-envs (one per robot).

    Observations (B * N, D) float32, actions (B * N, A) in [-1, 1] (clipped; those of finished robots are
    ignored), rewards (B * N,) float32, dones (B * N,) bool. ``episode_seeds`` (B,) holds the world seed of
    each world's current episode.

    The sub-envs are robots of shared worlds, not separate objects: ``get_attr`` reads the per-robot
    attributes ``world``, ``robot``, ``agent`` and ``episode_seed``, and otherwise the VecEnv's own attribute
    (the same for every index); ``set_attr`` and ``env_method`` act on the VecEnv itself, once, and need every
    index (``indices=None``); ``env_is_wrapped`` is False (no Gymnasium wrappers).
    """

    def __init__(self, config: str | Path | SearchConfig | dict = "multi_4x2", num_worlds: int = 1,
                 **overrides: Any) -> None:  # fmt: skip
        if isinstance(num_worlds, bool) or not isinstance(num_worlds, int | np.integer) or num_worlds < 1:
            raise ValueError(f"num_worlds = {num_worlds!r} must be an integer >= 1")
        self.config = make_config(config, **overrides)
        self.num_worlds, self.n_robots = int(num_worlds), self.config.n_robots
        self.render_mode = None
        self.episode_seeds = np.full(self.num_worlds, -1, dtype=np.int64)
        low, high = feature_bounds(self.config)
        action_space = Box(-1.0, 1.0, (self.config.action_size,), dtype=np.float32)
        super().__init__(self.num_worlds * self.n_robots, Box(low, high, dtype=np.float32), action_space)
        self.core = SearchCore(self.config, self.num_worlds)
        self._episodes: EpisodeSeeds | None = None
        self._started = False
        self._actions: np.ndarray | None = None

    # ----------------------------------------------------------------------------------------- seeds
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """World b's next episode (at the next ``reset()``) uses world seed ``seed + b``; returns the seed of
        every sub-env (its world's). ``None`` draws ``seed`` at random, as SB3 does."""
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._seeds = [int(seed) + i // self.n_robots for i in range(self.num_envs)]
        return self._seeds

    # ----------------------------------------------------------------------------------------- reset
    def reset(self) -> VecEnvObs:
        """Start every world (with the seeds of ``seed()``, if called since; else seeds from fresh entropy);
        returns observations (B * N, D)."""
        first = self._seeds[0] if self._seeds[0] is not None else int(np.random.default_rng().integers(2**31))
        if self._seeds[0] is not None or self._episodes is None:
            self._episodes = EpisodeSeeds(int(first), self.num_worlds)
        self.episode_seeds[:] = self._episodes.next(np.arange(self.num_worlds))
        self.core.reset(self.episode_seeds)
        self._started = True
        self._reset_seeds()
        self._reset_options()  # the env takes no reset options
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self.core.obs.reshape(self.num_envs, -1).copy()

    # ------------------------------------------------------------------------------------------ step
    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        """One step of every world; returns observations (B * N, D), rewards, dones (B * N,) and infos."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        size = self.config.action_size
        actions = np.asarray(self._actions, dtype=float)
        if actions.shape != (self.num_envs, size):
            raise ValueError(f"actions must have shape {(self.num_envs, size)}, got {actions.shape}")
        core = self.core
        running = core.active.any(axis=1)
        obs, reward, _, _ = core.step(actions.reshape(self.num_worlds, self.n_robots, size))
        over = np.flatnonzero(running & ~core.active.any(axis=1))
        dones = np.zeros((self.num_worlds, self.n_robots), dtype=bool)
        dones[over] = True
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for world in over:
            for n, info in enumerate(_final_infos(core, world)):
                info["terminal_observation"] = obs[world, n].copy()
                info["TimeLimit.truncated"] = bool(core.status[world, n] == TRUNCATED)
                infos[world * self.n_robots + n] = info
        if over.size:
            self.episode_seeds[over] = self._episodes.next(over)
            core.reset(self.episode_seeds[over], worlds=over)
        rewards = reward.astype(np.float32).ravel()
        return core.obs.reshape(self.num_envs, -1).copy(), rewards, dones.ravel(), infos

    def close(self) -> None:
        self._started = False

    # -------------------------------------------------------------------------- sub-env attributes
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Per robot ``world``, ``robot``, ``agent`` and ``episode_seed``; else the VecEnv's ``attr_name``."""
        out = []
        for i in self._get_indices(indices):
            b, n = divmod(int(i), self.n_robots)
            own = {"world": b, "robot": n, "agent": f"robot_{n}", "episode_seed": int(self.episode_seeds[b])}
            out.append(own[attr_name] if attr_name in own else getattr(self, attr_name))
        return out

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._check_all(indices, "set_attr")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        self._check_all(indices, "env_method")
        return [getattr(self, method_name)(*method_args, **method_kwargs)] * self.num_envs

    def env_is_wrapped(self, wrapper_class: type[gymnasium.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def _check_all(self, indices: VecEnvIndices, what: str) -> None:
        if sorted(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ValueError(f"{what}: the robots share their worlds, so it acts on all sub-envs at once; "
                             f"pass indices=None, not {indices!r}")  # fmt: skip


def _final_infos(core: SearchCore, row: int) -> list[dict[str, Any]]:
    """The end-of-episode infos of world ``row``'s robots, as ``OdorSearchEnv`` gives them on the last step."""
    return robot_infos(core, row, list(range(core.n_robots)))


def make_sb3_vec_env(config: str | Path | SearchConfig | dict = "multi_4x2", num_worlds: int = 1,
                     seed: int | None = None, **overrides: Any) -> SearchVecEnv:  # fmt: skip
    """``SearchVecEnv`` of ``num_worlds`` worlds of ``config`` (a preset name, ``SearchConfig``, dict or
    YAML/JSON path, with ``overrides`` of single fields); ``seed`` seeds it for the first ``reset()``."""
    venv = SearchVecEnv(config, num_worlds, **overrides)
    if seed is not None:
        venv.seed(seed)
    return venv


class CheckFiniteLosses(BaseCallback):
    """Raises ``FloatingPointError`` as soon as a value SB3 logs under ``train/`` (the losses, entropy, KL,
    ...) is not finite; checked after every update. ``losses`` holds the last value of each."""

    def __init__(self) -> None:
        super().__init__()
        self.losses: dict[str, float] = {}

    def _check(self) -> None:
        for key, value in self.logger.name_to_value.items():
            if key.startswith("train/"):
                if not np.isfinite(value):
                    raise FloatingPointError(f"{key} = {value} after {self.num_timesteps} steps")
                self.losses[key] = float(value)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:  # the previous update's values are still logged here
        self._check()

    def _on_training_end(self) -> None:
        self._check()


def learn_checked(model, timesteps: int, no_loss_hint: str = "train for more steps") -> int:
    """``model.learn(timesteps)`` with ``CheckFiniteLosses``, then the mean episode reward (SB3's monitor) and
    the last losses printed; closes the model's env. Returns 0 if an episode finished and SB3 logged finite
    losses, else 1 (the examples' exit code)."""
    check = CheckFiniteLosses()
    try:
        model.learn(timesteps, callback=check)
    except FloatingPointError as err:
        print(f"FAILED: non-finite loss: {err}")
        return 1
    finally:
        model.get_env().close()
    returns = [ep["r"] for ep in model.ep_info_buffer]
    print(f"trained {model.num_timesteps} steps on {model.n_envs} sub-env(s) (a robot each in the multi-robot envs)")
    if returns:
        print(f"mean episode reward per sub-env: {np.mean(returns):.3f} (last {len(returns)} episodes)")
    print("last losses: " + ", ".join(f"{k.removeprefix('train/')}={v:.4g}" for k, v in sorted(check.losses.items())))
    if not returns:
        print("FAILED: no episode finished; train for more steps")
        return 1
    if not check.losses:
        print(f"FAILED: SB3 logged no loss; {no_loss_hint}")
        return 1
    return 0



class SB3Policy:
    """A Stable-Baselines3 model (``model.predict``) as a batched ``Controller``, to score it on the benchmark
    (``odor_marl.benchmark.score``): every robot of every world in one ``predict`` call, deterministic by default.
    ``action_model``: the one it was trained for (the task's, "levy" on the v0 tasks)."""

    def __init__(self, model, action_model: str = "levy", deterministic: bool = True) -> None:
        self.model, self.action_model, self.deterministic = model, action_model, deterministic

    def reset(self, batch_size: int, n_robots: int) -> None:
        pass

    def act(self, obs: np.ndarray, sensed) -> np.ndarray:
        b, n, d = obs.shape
        actions, _ = self.model.predict(obs.reshape(b * n, d), deterministic=self.deterministic)
        return np.asarray(actions, dtype=float).reshape(b, n, -1)
