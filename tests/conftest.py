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
