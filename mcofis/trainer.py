"""The training loop: S >= 1 runs x B worlds x N robots on the batched core, one ``Learner`` for all of them.

A run is a batch dimension (one arithmetic for one or many runs): the single-robot paper run is S = N = 1 on one
world (``worlds=1``), one update per step, the authors' loop; ``worlds`` > 1 runs that many episodes at once.
The learner is ``TrainConfig.algorithm`` from the registry ``mcofis.config.LEARNERS``. ``sharing="shared"``: the
robots of a run share one actor (parameter sharing); ``"per_agent"``: one actor per robot, each learner treating
the others as part of the environment (independent DDPG).

Training episodes replay one plume realisation (plume seed = ``seed``), as the authors replayed one
pre-generated plume, unless ``reuse_plume`` is off; starts and Levy steps differ per episode. Episode
seeds come from their own block (``odor_marl.seeds``), disjoint from every test and calibration trial. Everything
random comes from each run's ``seed``; ``run_state_dict`` holds all of it, so a resumed run continues exactly.
"""

from __future__ import annotations

import copy
import importlib
from dataclasses import asdict, replace

import numpy as np

from mcofis.algorithms.learner import Learner
from mcofis.algorithms.stacking import own_tensors as _own
from mcofis.config import LEARNERS, SHARING, TrainConfig
from mcofis.model import MCOTSK
from odor_marl.evaluation.rollout import Step, rollout
from odor_marl.plume import RecordedPlume
from odor_marl.seeds import training_seeds
from odor_marl.world.config import SearchConfig
from odor_marl.world.core import SearchCore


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
        plume = RecordedPlume(search.plume_domain, worlds, search.max_steps, search.step_duration)
    core = SearchCore(search, batch_size=worlds, plume=plume)
    if core.obs_size != actor.config.n_inputs:
        raise ValueError(f"the actor takes {actor.config.n_inputs} inputs but the observation has "
                         f"{core.obs_size} ({', '.join(search.observations)})")  # fmt: skip
    return core


def _new_history(learner: Learner) -> dict[str, list]:
    return {"episode_reward": [], **{n: [] for n in learner.STEP_STATS}, "action_mean": [],
            **{n: [] for n in learner.EPISODE_STATS}}  # fmt: skip


def _mean_stats(stats: list[dict[str, float]], names: tuple[str, ...]) -> dict[str, float]:
    """The mean of each statistic over the members that report it ({} when none does)."""
    done = [s for s in stats if s]
    return {n: float(np.mean([s[n] for s in done])) for n in names} if done else {}


class Trainer:
    """S >= 1 training runs of ``TrainConfig`` on a ``SearchConfig`` in one process, resumable between batches of
    episodes (``run_state_dict`` / ``load_run_state_dicts``). Runs k = 0, ..., S - 1 differ in their seed
    (``configs[k].seed``, all else equal) and initial actor; their worlds share one batched core (run-major:
    S x ``worlds`` worlds) and their members one ``Learner`` (``config.algorithm``, from the registry
    ``mcofis.config.LEARNERS``). A run whose worlds have all finished waits, drawing nothing and taking no
    learning step, for the others' episodes to end, so each run is what it would be alone.

    ``algorithm="ddpg"``: one DDPG learner per group of robots that share an actor (independent DDPG, or one
    learner for all with parameter sharing), the S runs' learners one ``StackedDDPG``; ``vectorised`` (default:
    S > 1): their networks in batched passes, whose arithmetic rounds differently (~1e-7 per step), the same for
    any S > 1 and any companions; with S = 1 and not vectorised, each run is the authors' lone loop bit for bit.
    ``"maddpg"``: one learner with a centralised critic on the global state and every action, one run at a time."""

    def __init__(self, actors: MCOTSK | list[MCOTSK], search: SearchConfig, learner_config=None,
                 configs: TrainConfig | list[TrainConfig] | None = None,
                 vectorised: bool | None = None) -> None:  # fmt: skip
        actors = [actors] if isinstance(actors, MCOTSK) else list(actors)
        self.configs = [configs] if isinstance(configs, TrainConfig) else list(configs or [TrainConfig()])
        if len(actors) != len(self.configs):
            raise ValueError(f"{len(actors)} actors for {len(self.configs)} runs")
        self.config = cfg = self.configs[0]
        if any(replace(c, seed=cfg.seed) != cfg for c in self.configs):
            raise ValueError("runs trained together may differ in their seed only")
        for actor in actors:
            _check_actor(actor, search)
        config_type, factory = LEARNERS[cfg.algorithm]
        if isinstance(factory, str):  # "module:function", imported on first use
            module, name = factory.split(":")
            factory = getattr(importlib.import_module(module), name)
        self.learner_config = learner_config if learner_config is not None else config_type()
        if not isinstance(self.learner_config, config_type):
            raise ValueError(f"algorithm = {cfg.algorithm!r} takes a {config_type.__name__}, not a "
                             f"{type(self.learner_config).__name__}")  # fmt: skip
        self.search, self.runs = search, len(self.configs)
        self.learner: Learner = factory(actors, search, self.learner_config, self.configs, vectorised)
        self.groups = self.learner.groups
        self.core = _training_core(search, cfg, self.runs * cfg.worlds, actors[0])
        self.episode = 0
        self.robot_steps = np.zeros(self.runs, np.int64)  # per run: robots that acted, summed over steps
        self.histories = [_new_history(self.learner) for _ in range(self.runs)]
        self.snapshots: list[dict[int, list[dict]]] = [{0: self._actor_states(k)} for k in range(self.runs)]

    def actors(self, run: int = 0) -> list[MCOTSK]:
        """Run ``run``'s actors, one per group of robots."""
        return self.learner.actors(run)

    def _actor_states(self, run: int) -> list[dict]:
        return [_own(a.state_dict()) for a in self.actors(run)]

    def run_episodes(self) -> np.ndarray:
        """``worlds`` training episodes of every run at once; returns each one's total reward (mean over robots),
        (S, worlds)."""
        cfg, b, runs, n, g = self.config, self.config.worlds, self.runs, self.search.n_robots, len(self.groups)
        world_seeds = getattr(self.learner, "world_seeds", training_seeds)  # a learner may choose its episodes
        seeds = np.concatenate([world_seeds(c.seed, self.episode, b) for c in self.configs])
        plume_seeds = np.repeat([c.seed for c in self.configs], b) if cfg.reuse_plume else None
        total = np.zeros((runs, b, n))
        clean: list[list[np.ndarray]] = [[] for _ in range(runs)]
        for step in rollout(self.core, self._policy(clean), seeds, plume_seeds, with_state=self.learner.needs_state):
            active = step.running.reshape(runs, b, n).any((1, 2))
            for k in np.flatnonzero(active):
                run_step = _run_slice(step, slice(k * b, (k + 1) * b))
                for j, robots in enumerate(self.groups):
                    self.learner.observe(k * g + j, run_step, robots)
            total += step.reward.reshape(runs, b, n)
            self.robot_steps += step.running.reshape(runs, b * n).sum(1)
            for _ in range(cfg.updates_per_step):
                stats = self.learner.update(np.repeat(active, g))
                for k in np.flatnonzero(active):
                    for name, value in _mean_stats(stats[k * g : (k + 1) * g], self.learner.STEP_STATS).items():
                        self.histories[k][name].append(value)
        self.episode += b
        rewards = total.mean(axis=2)
        stats = self.learner.end_episodes(np.ones(runs * g, bool))
        for k, history in enumerate(self.histories):
            history["episode_reward"].extend(rewards[k].tolist())
            actions = np.concatenate([c.reshape(-1, c.shape[-1]) for c in clean[k]])
            history["action_mean"].append(actions.mean(0).tolist())
            for name, value in _mean_stats(stats[k * g : (k + 1) * g], self.learner.EPISODE_STATS).items():
                history[name].append(value)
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
            for k in range(runs * g):
                if active[k // g]:
                    clean[k // g].append(mean[k])
                    action[k // g][:, self.groups[k % g]] = self.learner.explore(k, mean[k])
            return action.reshape(runs * b, *action.shape[2:])

        return act

    def run_state_dict(self, run: int = 0) -> dict:
        """Run ``run``'s state: its learners and DropRule stream, the episode and robot-step counters, history and
        snapshots."""
        return {**self.learner.run_state_dict(run), "episode": self.episode,
                "robot_steps": int(self.robot_steps[run]),
                "history": copy.deepcopy(self.histories[run]),
                "snapshots": copy.deepcopy(self.snapshots[run])}  # fmt: skip

    def load_run_state_dicts(self, states: list[dict]) -> None:
        """Every run's state (``run_state_dict``); the runs must be at one episode."""
        if len({s["episode"] for s in states}) != 1 or len(states) != self.runs:
            raise ValueError("runs trained together resume together: one state per run, all at one episode")
        for k, state in enumerate(states):
            self.learner.load_run_state_dict(k, state)
            self.histories[k] = copy.deepcopy(state["history"])
            self.snapshots[k] = copy.deepcopy(state["snapshots"])
            self.robot_steps[k] = state.get("robot_steps", 0)  # checkpoints before the counter: 0
        self.episode = states[0]["episode"]


def _run_slice(step: Step, worlds: slice) -> Step:
    """The worlds ``worlds`` of ``step`` (its per-world arrays and global states; ``sensed`` is left out)."""
    arrays = ("obs", "action", "reward", "next_obs", "terminated", "truncated", "running")
    states = {f: None if getattr(step, f) is None else getattr(step, f)[worlds] for f in ("state", "next_state")}
    return replace(step, sensed=None, **states, **{f: getattr(step, f)[worlds] for f in arrays})


def train(actor: MCOTSK, search: SearchConfig, learner_config=None, config: TrainConfig | None = None) -> dict:
    """Train one run for ``config.episodes`` episodes; returns the history, the snapshots, the trained actors and
    the config (the learner's settings under its algorithm's name)."""
    trainer = Trainer(actor, search, learner_config, config)
    while trainer.episode < trainer.config.episodes:
        trainer.run_episodes()
    return {**trainer.histories[0], "snapshots": trainer.snapshots[0], "actors": trainer.actors(0),
            "config": {trainer.config.algorithm: asdict(trainer.learner_config), "train": asdict(trainer.config)}}


__all__ = ["LEARNERS", "SHARING", "TrainConfig", "Trainer", "train"]
