"""Test-wide settings and helpers: odor_marl is imported first, so the suite runs the pinned numeric code
paths of every run (``odor_marl.numerics``); torch runs its small models on one thread (on 2 cores, two intra-op
threads per process oversubscribe the machine as soon as anything else runs; the CLI's ``--threads`` defaults to 1
for the same reason); Ray uses the suite's own token; ``load_example`` imports a script of ``examples/`` for the
smoke trainings. Tiers (markers in pyproject.toml): ``-m "not slow"`` is the development loop."""

import importlib.util
import os
import secrets
from pathlib import Path

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths, odor_marl.numerics)
import pytest
import torch

torch.set_num_threads(1)
# Ray (the studies' backend; tests/test_ray_cluster.py starts a cluster): one token for the suite's drivers, nodes
# and workers, so that no test reads or writes ~/.ray/auth_token (scripts/test.sh sets one for all its steps).
os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(32))

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture
def grid_actor():
    """A function: (seed, **MCOTSKConfig fields) -> an MCOTSK on its grid initialisation (``init_grid``), torch's
    global generator seeded with ``seed`` first (the paper's RL-only start)."""
    from mcofis.model import MCOTSK, MCOTSKConfig

    def make(seed: int = 0, **model) -> MCOTSK:
        torch.manual_seed(seed)
        actor = MCOTSK(MCOTSKConfig(**model))
        actor.init_grid()
        return actor

    return make


@pytest.fixture
def load_example():
    """A function: an example's name -> the module of ``examples/<name>.py``, imported from its file."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load


@pytest.fixture(scope="session")
def memory_teacher():
    """A memory surge-cast teacher on ``search_lateral_v0``'s memory-actor env (``experiments.studies.memory``)."""
    from experiments.studies.memory import memory_envs, teacher_of

    env, _ = memory_envs("search_lateral_v0", 0.1, 75.0)
    return teacher_of(env, {"surge_time": 2.0, "amplitude": 4.0, "growth": 0.25, "cast_angle": 75.0})


@pytest.fixture(scope="session")
def memory_clone(memory_teacher):
    """(a small MCOTSK cloned from ``memory_teacher`` on 10 episodes, its training env)."""
    from experiments.studies.memory import actor_config, memory_envs
    from mcofis.config import SupervisedConfig
    from mcofis.supervised import train_supervised
    from odor_marl.evaluation.datasets import collect_pairs

    env, _ = memory_envs("search_lateral_v0", 0.1, 75.0)
    pairs = collect_pairs(memory_teacher, env, 10, 0)
    clone, _ = train_supervised(pairs["state"], pairs["action"], actor_config(env, 6),
                                SupervisedConfig(seed=0, max_epochs=30))  # fmt: skip
    return clone, env
