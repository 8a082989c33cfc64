"""The multi-agent training loop: B worlds x N robots on the batched core, learners assigned to robots.

``sharing="shared"``: one learner (one actor and critic) fed by every robot's transitions (parameter
sharing); ``"per_agent"``: one learner per robot, each treating the others as part of the environment
(independent DDPG). The single-robot paper run is N = 1 of either, on one world (``worlds=1``), one
update per step: the authors' loop. ``worlds`` > 1 runs that many episodes at once.

Training episodes replay one plume realisation (plume seed = ``seed``), as the authors replayed one
pre-generated plume, unless ``reuse_plume`` is off; starts and Levy steps differ per episode. Episode
seeds come from their own block (``odor_marl.seeds``), disjoint from every test and calibration trial. Everything
random comes from ``seed``; ``state_dict`` holds all of it, so a resumed run continues exactly.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass

import numpy as np
import torch

from mcofis.algorithms.ddpg import DDPG, DDPGConfig
from mcofis.algorithms.learner import Learner
from mcofis.algorithms.maddpg import MADDPG
from mcofis.model import MCOTSK
from odor_marl.checks import check_choice, check_int, coerce_numbers
from odor_marl.config import SearchConfig
from odor_marl.core import SearchCore, state_bounds
from odor_marl.plume import RecordedPlume
from odor_marl.rollout import rollout
from odor_marl.seeds import training_seeds

SHARING = ("shared", "per_agent")


@dataclass(frozen=True)
class TrainConfig:
    """The loop: ``episodes`` in all, an actor snapshot every ``snapshot_every`` and at the end, ``worlds``
    episodes at once, ``updates_per_step`` learning steps per learner after every robot step."""

    episodes: int = 360
    snapshot_every: int = 20
    sharing: str = "shared"
    reuse_plume: bool = True  # one pre-generated plume for every training episode, as the authors did
    worlds: int = 1
    updates_per_step: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        coerce_numbers(self)
        check_int("episodes", self.episodes, 1, 10**7)
        check_int("snapshot_every", self.snapshot_every, 1, 10**7)
        check_choice("sharing", self.sharing, SHARING)
        check_int("worlds", self.worlds, 1, 10**5)
        check_int("updates_per_step", self.updates_per_step, 1, 10**4)
        check_int("seed", self.seed, 0, 2**31)
        for name in ("episodes", "snapshot_every"):
            if getattr(self, name) % self.worlds:
                raise ValueError(f"{name} = {getattr(self, name)} must be a multiple of worlds = {self.worlds}")


ALGORITHMS = ("ddpg", "maddpg")


class Trainer:
    """Runs ``TrainConfig`` on a ``SearchConfig``; resumable between batches of episodes (``state_dict`` /
    ``load_state_dict``). ``algorithm="ddpg"``: one DDPG learner per group of robots that share an actor
    (independent DDPG, or one learner for all with parameter sharing); ``"maddpg"``: one learner with a
    centralised critic on the global state and every action, its actors shared or one per robot."""

    def __init__(self, actor: MCOTSK, search: SearchConfig, ddpg: DDPGConfig | None = None,
                 config: TrainConfig | None = None, algorithm: str = "ddpg") -> None:  # fmt: skip
        self.ddpg, self.config = ddpg or DDPGConfig(), config or TrainConfig()
        cfg, n = self.config, search.n_robots
        if search.action_model != actor.config.action_model or actor.config.n_outputs != search.action_size:
            raise ValueError(f"the actor's {actor.config.n_outputs} outputs for action_model "
                             f"{actor.config.action_model!r} must match the env's action_model "
                             f"{search.action_model!r} ({search.action_size} numbers)")  # fmt: skip
        check_choice("algorithm", algorithm, ALGORITHMS)
        self.search, self.algorithm = search, algorithm
        if algorithm == "maddpg":
            state_size = state_bounds(search)[0].size
            self.groups = [np.arange(n)]
            self.learners: list[Learner] = [MADDPG(actor, n, state_size, self.ddpg, cfg.seed, cfg.sharing == "shared")]
        else:
            self.groups = [np.arange(n)] if cfg.sharing == "shared" else [np.array([k]) for k in range(n)]
            self.learners = [DDPG(copy.deepcopy(actor).eval(), self.ddpg, seed=cfg.seed + k)
                             for k in range(len(self.groups))]  # fmt: skip
        self.with_state = any(getattr(learner, "needs_state", False) for learner in self.learners)
        torch.manual_seed(cfg.seed)
        plume = None
        if cfg.reuse_plume and search.plume.model == "filament":  # one realisation: record it once
            plume = RecordedPlume(search.plume, cfg.worlds, search.max_steps, search.step_duration)
        self.core = SearchCore(search, batch_size=cfg.worlds, plume=plume)
        if self.core.obs_size != actor.config.n_inputs:
            raise ValueError(f"the actor takes {actor.config.n_inputs} inputs but the observation has "
                             f"{self.core.obs_size} ({', '.join(search.observations)})")  # fmt: skip
        self.episode = 0
        self.history: dict[str, list] = {"episode_reward": [], "critic_loss": [], "q": [], "action_mean": [],
                                         "noise_std": []}  # fmt: skip
        self.snapshots: dict[int, list[dict]] = {0: self._actor_states()}

    @property
    def actors(self) -> list[MCOTSK]:
        return [a for learner in self.learners for a in learner.actors]

    def _actor_states(self) -> list[dict]:
        return [copy.deepcopy(a.state_dict()) for a in self.actors]

    def _policy(self, clean: list):
        """The robots' exploratory actions; keeps the noise-free ones in ``clean`` for the statistics."""

        def act(obs: np.ndarray, _sensed) -> np.ndarray:
            action = np.zeros((*obs.shape[:2], self.search.action_size))
            for learner, robots in zip(self.learners, self.groups, strict=True):
                mean = learner.act(obs[:, robots])
                clean.append(mean)
                action[:, robots] = learner.explore(mean)
            return action

        return act

    def run_episodes(self) -> np.ndarray:
        """``worlds`` training episodes at once; returns each one's total reward (mean over robots)."""
        cfg, b = self.config, self.config.worlds
        seeds = training_seeds(cfg.seed, self.episode, b)
        plume_seeds = np.full(b, cfg.seed) if cfg.reuse_plume else None
        total = np.zeros((b, self.search.n_robots))
        clean: list[np.ndarray] = []
        for step in rollout(self.core, self._policy(clean), seeds, plume_seeds, with_state=self.with_state):
            for learner, robots in zip(self.learners, self.groups, strict=True):
                learner.observe(step, robots)
            total += step.reward
            for _ in range(cfg.updates_per_step):
                stats = [s for s in (learner.update() for learner in self.learners) if s]
                if stats:
                    self.history["critic_loss"].append(float(np.mean([s["critic_loss"] for s in stats])))
                    self.history["q"].append(float(np.mean([s["q"] for s in stats])))
        self.episode += b
        episode_reward = total.mean(axis=1)
        self.history["episode_reward"].extend(episode_reward.tolist())
        self.history["action_mean"].append(np.concatenate([c.reshape(-1, c.shape[-1]) for c in clean]).mean(0).tolist())
        self.history["noise_std"].append(float(np.mean([getattr(lr, "noise_std", 0.0) for lr in self.learners])))
        if self.episode % cfg.snapshot_every == 0 or self.episode == cfg.episodes:
            self.snapshots[self.episode] = self._actor_states()
        return episode_reward

    def state_dict(self) -> dict:
        """Everything needed to resume: learners, global torch random state, counters, history, snapshots."""
        return {"learners": [learner.state_dict() for learner in self.learners], "torch_rng": torch.get_rng_state(),
                "episode": self.episode, "history": copy.deepcopy(self.history),
                "snapshots": copy.deepcopy(self.snapshots)}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        for learner, s in zip(self.learners, state["learners"], strict=True):
            learner.load_state_dict(s)
        torch.set_rng_state(state["torch_rng"])
        self.episode = state["episode"]
        self.history = copy.deepcopy(state["history"])
        self.snapshots = copy.deepcopy(state["snapshots"])


def train(actor: MCOTSK, search: SearchConfig, ddpg: DDPGConfig | None = None,
          config: TrainConfig | None = None, algorithm: str = "ddpg") -> dict:  # fmt: skip
    """Train for ``config.episodes`` episodes; returns the history, the snapshots and the trained actors."""
    trainer = Trainer(actor, search, ddpg, config, algorithm)
    while trainer.episode < trainer.config.episodes:
        trainer.run_episodes()
    return {**trainer.history, "snapshots": trainer.snapshots, "actors": trainer.actors,
            "config": {"ddpg": asdict(trainer.ddpg), "train": asdict(trainer.config)}}  # fmt: skip


__all__ = ["ALGORITHMS", "SHARING", "TrainConfig", "Trainer", "train"]
