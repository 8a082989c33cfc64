"""The search as a BenchMARL task: no task class to write.

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from odor_marl.integrations.benchmarl import odor_search_task

    task = odor_search_task("multi_4x2")                   # any preset, SearchConfig, dict or file, + overrides
    experiment = Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
                            model_config=MlpConfig.get_from_yaml(), seed=0, config=ExperimentConfig.get_from_yaml())
    experiment.run()

Each env BenchMARL builds is TorchRL's own ``PettingZooWrapper`` around ``odor_marl.parallel_env(config,
**overrides)`` with ``use_mask=True`` (robots that have finished are masked, their actions ignored),
``done_on_any=False`` (an episode lasts until every robot has finished) and ``return_state=True`` (the global
state MAPPO's critic reads). Actions are continuous only. Keys (N robots, D observation size, A action size,
S state size; BenchMARL adds its batch dimensions in front):

``("robot", "observation")`` (N, D)   float32, the task's ``observation_spec``
``("robot", "action")``      (N, A)   float32 in [-1, 1], the ``action_spec``
``("robot", "reward")``      (N, 1)   0 for robots that have finished
``("robot", "done" | "terminated" | "truncated")`` (N, 1)   each robot's outcome, kept once it has finished
``("robot", "mask")``        (N,)     robots still running (BenchMARL's losses do not read it)
``("robot", "info", KEY)``   (N, ...) ``odor_marl.envs.search_env.INFO_KEYS``, the ``info_spec``
``"state"``                  (S,)     ``OdorSearchEnv.state()``, the ``state_spec``
``"done" | "terminated" | "truncated"``  (1,)   once every robot has finished

The group is ``"robot"`` (TorchRL names it after the agents ``robot_0 ... robot_{N-1}``); there is no action
mask. ``max_steps`` (the length of BenchMARL's evaluation rollouts) is the config's ``max_steps``.

Seeding: the k-th env one ``get_env_fun`` call builds (BenchMARL builds ``n_envs_per_worker`` of them, in a
``SerialEnv``) starts with world seed ``seed + k`` and then draws its seeds from ``default_rng(seed + k)``, so
the copies run different worlds. With ``parallel_collection=True`` each worker process builds its env from a copy
of the factory, so they all start from ``seed``; keep the default serial collection.

Tested with benchmarl 1.5.2, torchrl 0.11.1, tensordict 0.11.0 and torch 2.13.0 (CPU). BenchMARL needs torchrl
< 0.12 while the project's ``torchrl`` extra pins 0.15, so it lives in a venv of its own:

    pip install -e ".[benchmarl]"          # in that venv; scripts/test_benchmarl.sh makes .venv-benchmarl
"""

from __future__ import annotations

import copy
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarl.environments.common import TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase, PettingZooWrapper

from odor_marl.envs.search_env import parallel_env
from odor_marl.world.config import SearchConfig, make_config

#: the task-config keys that are not ``SearchConfig`` / ``PlumeConfig`` overrides
_CONFIG, _RENDER = "config", "render"


class OdorSearchTask(TaskClass):
    """A BenchMARL ``TaskClass`` for the search; build it with ``odor_search_task``.

    ``config`` (BenchMARL's task config, a dict) holds ``"config"`` (the preset name, ``SearchConfig``, dict or file
    that ``odor_marl.parallel_env`` takes, default ``"multi_4x2"``), ``"render"`` (whether BenchMARL's evaluation
    renders frames, default False) and any ``SearchConfig`` / ``PlumeConfig`` field to override. As with BenchMARL's
    own tasks, ``task.config.update({...})`` changes it before the experiment is built.
    """

    def search_config(self) -> SearchConfig:
        """The resolved ``SearchConfig`` of this task (the preset with the overrides)."""
        options = dict(self.config)
        base = options.pop(_CONFIG, "multi_4x2")
        options.pop(_RENDER, None)
        return make_config(base, **options)

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device: Any) -> Callable[[], EnvBase]:  # fmt: skip
        if not continuous_actions:
            raise ValueError("the odour search has continuous actions only; pick an algorithm that supports them")
        options = copy.deepcopy(self.config)
        base = options.pop(_CONFIG, "multi_4x2")
        render_mode = "rgb_array" if options.pop(_RENDER, False) else None
        make_config(base, **options)  # a bad field is refused here, not inside BenchMARL's env construction
        built = [0]

        def make_env() -> EnvBase:
            k, built[0] = built[0], built[0] + 1
            env = parallel_env(base, render_mode=render_mode, **options)
            return PettingZooWrapper(env=env, use_mask=True, done_on_any=False, return_state=True,
                                     categorical_actions=True, seed=None if seed is None else seed + k,
                                     device=device)  # fmt: skip

        return make_env

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return bool(self.config.get(_RENDER, False))

    def max_steps(self, env: EnvBase) -> int:
        return self.search_config().max_steps

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def observation_spec(self, env: EnvBase) -> Composite:
        return _group_entries(env, "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        return _group_entries(env, "info")

    def state_spec(self, env: EnvBase) -> Composite | None:
        if "state" in env.observation_spec.keys():
            return Composite({"state": env.observation_spec["state"].clone()})
        return None

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None  # continuous actions: no action mask

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec

    @staticmethod
    def env_name() -> str:
        return "odor_marl"


def _group_entries(env: EnvBase, key: str) -> Composite:
    """The observation spec with only ``(group, key)`` left under each agent group (no ``"state"``)."""
    spec = env.observation_spec.clone()
    for group in env.group_map:
        for other in list(spec[group].keys()):
            if other != key:
                del spec[group][other]
    if "state" in spec.keys():
        del spec["state"]
    return spec


def odor_search_task(config: str | Path | SearchConfig | dict = "multi_4x2", *, name: str | None = None,
                     render: bool = False, **overrides: Any) -> OdorSearchTask:  # fmt: skip
    """The BenchMARL task of ``odor_marl.parallel_env(config, **overrides)``; pass it as ``Experiment(task=...)``.

    ``name`` names the task in BenchMARL's experiment folders and logs (default: the preset's name, else
    ``"odor_search"``); ``render=True`` lets BenchMARL's evaluation render frames (slow). ``overrides`` replace
    single fields of ``SearchConfig`` or ``PlumeConfig`` (e.g. ``frozen_agents=True``, ``max_steps=50``)."""
    make_config(config, **overrides)  # refuse a bad preset or field now
    if name is None:
        name = config if isinstance(config, str) and re.fullmatch(r"\w+", config) else "odor_search"
    return OdorSearchTask(name=name, config={_CONFIG: config, _RENDER: bool(render), **overrides})
