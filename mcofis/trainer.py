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
from dataclasses import asdict, replace

import numpy as np
import torch

from mcofis.algorithms.ddpg import DDPG
from mcofis.algorithms.learner import Learner
from mcofis.algorithms.maddpg import MADDPG
from mcofis.algorithms.stacked import StackedDDPG
from mcofis.config import SHARING, DDPGConfig, TrainConfig
from mcofis.model import MCOTSK
from odor_marl.checks import check_choice
from odor_marl.config import SearchConfig
from odor_marl.core import SearchCore, state_bounds
from odor_marl.plume import RecordedPlume
from odor_marl.rollout import Step, rollout
from odor_marl.seeds import training_seeds

ALGORITHMS = ("ddpg", "maddpg")


def _check_actor(actor: MCOTSK, search: SearchConfig) -> None:
    if search.action_model != actor.config.action_model or actor.config.n_outputs != search.action_size:
        raise ValueError(f"the actor's {actor.config.n_outputs} outputs for action_model "
                         f"{actor.config.action_model!r} must match the env's action_model "
                         f"{search.action_model!r} ({search.action_size} numbers)")  # fmt: skip


def _training_core(search: SearchConfig, cfg: TrainConfig, worlds: int, actor: MCOTSK) -> SearchCore:
    """The batched core of ``worlds`` training worlds (with one recorded plume realisation per seed when
    ``reuse_plume``)."""
    plume = None
    if cfg.reuse_plume and search.plume.model == "filament":  # one realisation: record it once
        plume = RecordedPlume(search.plume, worlds, search.max_steps, search.step_duration)
    core = SearchCore(search, batch_size=worlds, plume=plume)
    if core.obs_size != actor.config.n_inputs:
        raise ValueError(f"the actor takes {actor.config.n_inputs} inputs but the observation has "
                         f"{core.obs_size} ({', '.join(search.observations)})")  # fmt: skip
    return core


def _new_history() -> dict[str, list]:
    return {"episode_reward": [], "critic_loss": [], "q": [], "action_mean": [], "noise_std": []}


class Trainer:
    """Runs ``TrainConfig`` on a ``SearchConfig``; resumable between batches of episodes (``state_dict`` /
    ``load_state_dict``). ``algorithm="ddpg"``: one DDPG learner per group of robots that share an actor
    (independent DDPG, or one learner for all with parameter sharing); ``"maddpg"``: one learner with a
    centralised critic on the global state and every action, its actors shared or one per robot."""

    def __init__(self, actor: MCOTSK, search: SearchConfig, ddpg: DDPGConfig | None = None,
                 config: TrainConfig | None = None, algorithm: str = "ddpg") -> None:  # fmt: skip
        self.ddpg, self.config = ddpg or DDPGConfig(), config or TrainConfig()
        cfg, n = self.config, search.n_robots
        _check_actor(actor, search)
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
        self.core = _training_core(search, cfg, cfg.worlds, actor)
        self.episode = 0
        self.history = _new_history()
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


class RunsTrainer:
    """S training runs of DDPG in one process: runs k = 0, ..., S - 1 differ in their seed
    (``configs[k].seed``, all else equal) and initial actor, and each is what ``Trainer`` with that seed and
    actor runs. Their worlds share one batched core (run-major: S x ``worlds`` worlds), their learners one
    ``StackedDDPG`` (run k's are members k * G, ..., k * G + G - 1 for G groups of robots). A run whose worlds
    have all finished waits, drawing nothing and taking no learning step, for the others' episodes to end.

    ``vectorised`` (default: S > 1): with S = 1 and not vectorised the run is its ``Trainer`` bit for bit;
    vectorised, the networks of all runs go in batched passes whose arithmetic rounds differently (~1e-7 per
    step), the same for any S > 1 and any companions (a stack of one learner is neither: give it a companion).
    ``run_state_dict(k)`` is run k's ``Trainer.state_dict`` (checkpoints of either load in the other)."""

    def __init__(self, actors: list[MCOTSK], search: SearchConfig, ddpg: DDPGConfig | None = None,
                 configs: list[TrainConfig] | None = None, vectorised: bool | None = None) -> None:  # fmt: skip
        self.ddpg = ddpg or DDPGConfig()
        self.configs = configs or [TrainConfig()]
        if len(actors) != len(self.configs):
            raise ValueError(f"{len(actors)} actors for {len(self.configs)} runs")
        self.config = cfg = self.configs[0]
        if any(replace(c, seed=cfg.seed) != cfg for c in self.configs):
            raise ValueError("runs trained together may differ in their seed only")
        for actor in actors:
            _check_actor(actor, search)
        n = search.n_robots
        self.search, self.runs = search, len(self.configs)
        self.groups = [np.arange(n)] if cfg.sharing == "shared" else [np.array([k]) for k in range(n)]
        members, self.generators = [], []
        for actor, c in zip(actors, self.configs, strict=True):
            members += [DDPG(copy.deepcopy(actor).eval(), self.ddpg, seed=c.seed + k) for k in range(len(self.groups))]
            self.generators.append(torch.Generator().manual_seed(c.seed))  # DropRule, as Trainer seeds torch
        vectorised = self.runs > 1 if vectorised is None else vectorised
        self.learner = StackedDDPG(members, [g for g in self.generators for _ in self.groups], vectorised)
        self.core = _training_core(search, cfg, self.runs * cfg.worlds, actors[0])
        self.episode = 0
        self.histories = [_new_history() for _ in range(self.runs)]
        self.snapshots: list[dict[int, list[dict]]] = [{0: self._actor_states(k)} for k in range(self.runs)]

    def members(self, run: int) -> list[DDPG]:
        """Run ``run``'s learners (one per group of robots)."""
        g = len(self.groups)
        return self.learner.members[run * g : (run + 1) * g]

    def actors(self, run: int) -> list[MCOTSK]:
        return [m.actor for m in self.members(run)]

    def _actor_states(self, run: int) -> list[dict]:
        return [_own(a.state_dict()) for a in self.actors(run)]

    def run_episodes(self) -> np.ndarray:
        """``worlds`` training episodes of every run at once; returns each one's total reward (mean over robots),
        (S, worlds)."""
        cfg, b, runs, n = self.config, self.config.worlds, self.runs, self.search.n_robots
        seeds = np.concatenate([training_seeds(c.seed, self.episode, b) for c in self.configs])
        plume_seeds = np.repeat([c.seed for c in self.configs], b) if cfg.reuse_plume else None
        total = np.zeros((runs, b, n))
        clean: list[list[np.ndarray]] = [[] for _ in range(runs)]
        for step in rollout(self.core, self._policy(clean), seeds, plume_seeds):
            active = step.running.reshape(runs, b, n).any((1, 2))
            for k in np.flatnonzero(active):
                run_step = _run_slice(step, slice(k * b, (k + 1) * b))
                for member, robots in zip(self.members(k), self.groups, strict=True):
                    member.observe(run_step, robots)
            total += step.reward.reshape(runs, b, n)
            for _ in range(cfg.updates_per_step):
                stats = self.learner.update(np.repeat(active, len(self.groups)))
                for k in np.flatnonzero(active):
                    done = [s for s in stats[k * len(self.groups) : (k + 1) * len(self.groups)] if s]
                    if done:
                        self.histories[k]["critic_loss"].append(float(np.mean([s["critic_loss"] for s in done])))
                        self.histories[k]["q"].append(float(np.mean([s["q"] for s in done])))
        self.episode += b
        rewards = total.mean(axis=2)
        for k, history in enumerate(self.histories):
            history["episode_reward"].extend(rewards[k].tolist())
            actions = np.concatenate([c.reshape(-1, c.shape[-1]) for c in clean[k]])
            history["action_mean"].append(actions.mean(0).tolist())
            history["noise_std"].append(float(np.mean([m.noise_std for m in self.members(k)])))
            if self.episode % cfg.snapshot_every == 0 or self.episode == cfg.episodes:
                self.snapshots[k][self.episode] = self._actor_states(k)
        return rewards

    def _policy(self, clean: list[list[np.ndarray]]):
        """Every running run's exploratory actions, each member drawing its own noise; the noise-free ones go
        to ``clean[run]``."""
        runs, b, g = self.runs, self.config.worlds, len(self.groups)

        def act(obs: np.ndarray, _sensed) -> np.ndarray:
            active = self.core.active.reshape(runs, b, -1).any((1, 2))
            obs = obs.reshape(runs, b, *obs.shape[1:])
            mean = self.learner.act(np.stack([obs[k // g][:, self.groups[k % g]] for k in range(runs * g)]))
            action = np.zeros((runs, b, self.search.n_robots, self.search.action_size))
            for k, member in enumerate(self.learner.members):
                if active[k // g]:
                    clean[k // g].append(mean[k])
                    action[k // g][:, self.groups[k % g]] = member.explore(mean[k])
            return action.reshape(runs * b, *action.shape[2:])

        return act

    def run_state_dict(self, run: int) -> dict:
        """Run ``run``'s state, as ``Trainer.state_dict`` of that run."""
        return {"learners": [_own(m.state_dict()) for m in self.members(run)],
                "torch_rng": self.generators[run].get_state(), "episode": self.episode,
                "history": copy.deepcopy(self.histories[run]),
                "snapshots": copy.deepcopy(self.snapshots[run])}  # fmt: skip

    def load_run_state_dicts(self, states: list[dict]) -> None:
        """Every run's state (``Trainer.state_dict`` or ``run_state_dict``); the runs must be at one episode."""
        if len({s["episode"] for s in states}) != 1 or len(states) != self.runs:
            raise ValueError("runs trained together resume together: one state per run, all at one episode")
        for k, state in enumerate(states):
            for member, s in zip(self.members(k), state["learners"], strict=True):
                member.load_state_dict(s)
            self.generators[k].set_state(state["torch_rng"])
            self.histories[k] = copy.deepcopy(state["history"])
            self.snapshots[k] = copy.deepcopy(state["snapshots"])
        self.episode = states[0]["episode"]
        self.learner.bind()


def _own(tree):
    """A copy of a nested state whose tensors own their memory: the members' tensors are views into storage
    that all members share, which ``torch.save`` and ``deepcopy`` would take whole."""
    if isinstance(tree, dict):
        return type(tree)((k, _own(v)) for k, v in tree.items())
    if isinstance(tree, list | tuple):
        return type(tree)(_own(v) for v in tree)
    return tree.clone() if isinstance(tree, torch.Tensor) else copy.deepcopy(tree)


def _run_slice(step: Step, worlds: slice) -> Step:
    """The worlds ``worlds`` of ``step`` (its per-world arrays; ``sensed`` and the global states, which DDPG
    does not read, are left out)."""
    arrays = ("obs", "action", "reward", "next_obs", "terminated", "truncated", "running")
    return replace(step, sensed=None, state=None, next_state=None, **{f: getattr(step, f)[worlds] for f in arrays})


def train(actor: MCOTSK, search: SearchConfig, ddpg: DDPGConfig | None = None,
          config: TrainConfig | None = None, algorithm: str = "ddpg") -> dict:  # fmt: skip
    """Train for ``config.episodes`` episodes; returns the history, the snapshots and the trained actors."""
    trainer = Trainer(actor, search, ddpg, config, algorithm)
    while trainer.episode < trainer.config.episodes:
        trainer.run_episodes()
    return {**trainer.history, "snapshots": trainer.snapshots, "actors": trainer.actors,
            "config": {"ddpg": asdict(trainer.ddpg), "train": asdict(trainer.config)}}  # fmt: skip


__all__ = ["ALGORITHMS", "SHARING", "RunsTrainer", "TrainConfig", "Trainer", "train"]
