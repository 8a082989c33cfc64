"""The seam between the trainer and a learning algorithm.

A ``Learner`` trains the actors of S >= 1 runs at once. Each run's robots fall in G groups (``groups``: robot
indices, one actor per group); a run's group is a *member*, numbered run-major (run k's members are
k * G, ..., k * G + G - 1), and everything a member owns (actor, critics, replay, random streams, counters) is
its own. The trainer (``mcofis.trainer``) rolls out every run's B worlds x N robots on one batched core and, per
robot step and per batch of episodes:

    clean = learner.act(obs)                         # (M, B, n, D) -> (M, B, n, A) in [-1, 1], no exploration
    noisy = learner.explore(k, clean[k])             # what member k's robots do while training
    ... env step ...
    learner.observe(k, step, robots)                 # run k // G's worlds of the ``odor_marl.evaluation.rollout.Step``
    stats = learner.update(active)                   # (M,) bool -> per member {name: value} or {} (``STEP_STATS``)
    ...
    stats = learner.end_episodes(active)             # after a batch of episodes (``EPISODE_STATS``); an on-policy
                                                     # learner (PPO) or a search (ES) learns here

``distribution(k, obs)`` is member k's exploration policy as a ``torch.distributions.Distribution`` (what PPO's
ratio, a score of the policy's own actions or DAgger's mixture read). A learner made for one run only wraps its lone
algorithm in ``OneRun``. A learner may choose its runs' episodes with ``world_seeds(seed, episode, worlds)``
(default ``odor_marl.seeds.training_seeds``): ES gives every perturbation the same ones. The registry
``mcofis.config.LEARNERS`` names each learner's config and factory (``make_learner(actors, search, config, runs,
vectorised)``): a new learner is its module and its entry there.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
from torch import nn

from odor_marl.evaluation.rollout import Step


class Resumable:
    """``state_dict`` / ``load_state_dict`` for a learner whose state is the modules and optimisers named in
    ``_NETS``, a ``buffer`` with its own state dict, a numpy generator ``rng`` and a ``learn_steps`` counter."""

    _NETS: tuple[str, ...] = ()

    def state_dict(self) -> dict:
        return {**{n: getattr(self, n).state_dict() for n in self._NETS}, "buffer": self.buffer.state_dict(),
                "rng": self.rng.bit_generator.state, "learn_steps": self.learn_steps}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        for name in self._NETS:
            getattr(self, name).load_state_dict(state[name])
        self.buffer.load_state_dict(state["buffer"])
        self.rng.bit_generator.state = state["rng"]
        self.learn_steps = state["learn_steps"]


class Learner(Protocol):
    #: Robot indices of each group (one actor each), the same in every run.
    groups: list[np.ndarray]
    #: Names of the statistics ``update`` and ``end_episodes`` report, in the order the history keeps them.
    STEP_STATS: tuple[str, ...]
    EPISODE_STATS: tuple[str, ...]
    #: Whether ``observe`` reads the global state (``Step.state``).
    needs_state: bool

    def actors(self, run: int) -> list[nn.Module]:
        """Run ``run``'s actors, one per group (what snapshots save)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions (M, ..., A) in [-1, 1] for every member's observations (M, ..., D)."""

    def explore(self, member: int, actions: np.ndarray) -> np.ndarray:
        """Member ``member``'s exploratory version of its ``actions`` (same shape), as its robots act in training."""

    def distribution(self, member: int, obs: torch.Tensor) -> torch.distributions.Distribution:
        """Member ``member``'s exploration policy for observations (..., D): a distribution of actions (..., A)."""

    def observe(self, member: int, step: Step, robots: np.ndarray) -> None:
        """Store what ``step`` (its run's worlds) holds for the robots with indices ``robots``."""

    def update(self, active: np.ndarray) -> list[dict[str, float]]:
        """One learning step of every member where ``active`` (M,) holds and it has enough data: per member its
        statistics (``STEP_STATS``) or {}."""

    def end_episodes(self, active: np.ndarray) -> list[dict[str, float]]:
        """After each batch of episodes: per member where ``active`` its statistics (``EPISODE_STATS``)."""

    def run_state_dict(self, run: int) -> dict:
        """Everything of run ``run`` to resume exactly: ``{"learners": [per member], "torch_rng": ...}``."""

    def load_run_state_dict(self, run: int, state: dict) -> None: ...


def robot_groups(n_robots: int, sharing: str) -> list[np.ndarray]:
    """The robot indices of each group that shares an actor: all robots one group with ``sharing="shared"``,
    else one group per robot."""
    return [np.arange(n_robots)] if sharing == "shared" else [np.array([k]) for k in range(n_robots)]


class Members:
    """The bookkeeping of a ``Learner`` made of one member object per run and group (run-major, ``members``),
    each with an ``actor``, ``learn()`` (after a batch of episodes) and ``state_dict`` / ``load_state_dict``:
    ``actors``, the mean actions ``act``, ``update`` (nothing per step), ``end_episodes`` and the run states."""

    STEP_STATS: tuple[str, ...] = ()

    def __init__(self, members: list, groups: list[np.ndarray]) -> None:
        self.members, self.groups = members, groups

    def _of_run(self, run: int) -> list:
        g = len(self.groups)
        return self.members[run * g : (run + 1) * g]

    def actors(self, run: int) -> list[nn.Module]:
        return [m.actor for m in self._of_run(run)]

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = torch.from_numpy(np.asarray(obs, np.float32))
        with torch.no_grad():
            return np.stack([m.actor(x[k]).numpy() for k, m in enumerate(self.members)]).astype(np.float64)

    def update(self, active: np.ndarray) -> list[dict[str, float]]:
        return [{} for _ in self.members]

    def end_episodes(self, active: np.ndarray) -> list[dict[str, float]]:
        return [m.learn() if a else {} for m, a in zip(self.members, active, strict=True)]

    def run_state_dict(self, run: int) -> dict:
        return {"learners": [m.state_dict() for m in self._of_run(run)]}

    def load_run_state_dict(self, run: int, state: dict) -> None:
        for m, s in zip(self._of_run(run), state["learners"], strict=True):
            m.load_state_dict(s)


class OneRun:
    """A ``Learner`` of one run from a lone algorithm that owns all N robots as one group (``act`` on (B, N, D),
    ``explore``, ``observe(step, robots)``, ``update()``, ``state_dict``, a ``noise_std``): MADDPG's centralised
    critic. Its DropRule draws from torch's global generator (seeded by the trainer), part of the run's state."""

    STEP_STATS, EPISODE_STATS = ("critic_loss", "q"), ("noise_std",)

    def __init__(self, algorithm, n_robots: int, seed: int) -> None:
        self.algorithm, self.groups = algorithm, [np.arange(n_robots)]
        self.needs_state = getattr(algorithm, "needs_state", False)
        torch.manual_seed(seed)

    def actors(self, run: int) -> list[nn.Module]:
        return self.algorithm.actors

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.algorithm.act(obs[0])[None]

    def explore(self, member: int, actions: np.ndarray) -> np.ndarray:
        return self.algorithm.explore(actions)

    def distribution(self, member: int, obs: torch.Tensor) -> torch.distributions.Distribution:
        with torch.no_grad():
            mean = torch.from_numpy(self.algorithm.act(obs.numpy()))
        return torch.distributions.Normal(mean, self.algorithm.noise_std)

    def observe(self, member: int, step: Step, robots: np.ndarray) -> None:
        self.algorithm.observe(step, robots)

    def update(self, active: np.ndarray) -> list[dict[str, float]]:
        return [self.algorithm.update() if active[0] else {}]

    def end_episodes(self, active: np.ndarray) -> list[dict[str, float]]:
        return [{"noise_std": self.algorithm.noise_std}]

    def run_state_dict(self, run: int) -> dict:
        return {"learners": [self.algorithm.state_dict()], "torch_rng": torch.get_rng_state()}

    def load_run_state_dict(self, run: int, state: dict) -> None:
        (learner,) = state["learners"]
        self.algorithm.load_state_dict(learner)
        torch.set_rng_state(state["torch_rng"])
