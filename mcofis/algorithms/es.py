"""Evolution strategies from the clone: OpenAI-ES (Salimans et al. 2017) over every parameter of the MCOTSK.

A generation draws ``pairs`` antithetic pairs of perturbations theta +- sigma * eps_i (eps_i ~ N(0, I)) of the
actor's parameters theta; the trainer's ``worlds`` worlds are split evenly among the 2 * pairs perturbations,
and every perturbation meets the same episodes (common random numbers: ``world_seeds`` repeats one set of
training seeds for each), so the pair's difference measures the perturbation and not the plume. A world's
fitness is its episode return (mean over its robots) or whether a robot of it found a source; a perturbation's
is the mean over its worlds. The fitnesses become centred ranks in [-0.5, 0.5] (``centred_ranks``), the
gradient estimate is ``es_gradient`` and Adam ascends it. The perturbed actors act in one stacked pass
(``mcofis.model.mcotsk_pass``), without DropRule, so a generation's batch costs one actor evaluation per step.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from mcofis.algorithms.learner import Members, robot_groups
from mcofis.config import ESConfig, TrainConfig
from mcofis.model import MCOTSK, mcotsk_pass
from odor_marl.evaluation.rollout import Step
from odor_marl.seeds import training_seeds
from odor_marl.world.config import SearchConfig


def centred_ranks(fitness: np.ndarray) -> np.ndarray:
    """Fitnesses (n,) as their ranks scaled to [-0.5, 0.5] (ties broken by order), OpenAI-ES's fitness shaping."""
    ranks = np.empty(len(fitness))
    ranks[np.argsort(fitness, kind="stable")] = np.arange(len(fitness))
    return ranks / max(len(fitness) - 1, 1) - 0.5


def es_gradient(eps: np.ndarray, positive: np.ndarray, negative: np.ndarray, sigma: float) -> np.ndarray:
    """The antithetic estimate of the gradient of E[F(theta + sigma eps)]: sum_i (F+_i - F-_i) eps_i / (2 n sigma)
    for perturbations eps (n, D) and the (shaped) fitnesses F+ (n,) at theta + sigma eps and F- at theta - sigma eps."""
    return (positive - negative) @ eps / (2 * len(eps) * sigma)


class ESMember:
    """One actor's search: its mean actor, Adam on its flat parameters, its random stream and the generation's
    perturbations and fitness sums."""

    STATS = ("fitness_mean", "fitness_best")

    def __init__(self, actor: MCOTSK, config: ESConfig, seed: int, worlds: int) -> None:
        if worlds % (2 * config.pairs):
            raise ValueError(f"worlds = {worlds} must be a multiple of 2 x es.pairs = {2 * config.pairs} (every "
                             "perturbation meets the same episodes)")  # fmt: skip
        self.config, self.episodes = config, worlds // (2 * config.pairs)
        self.actor = copy.deepcopy(actor).eval()
        self.names = [n for n, _ in self.actor.named_parameters()]
        self.shapes = [p.shape for p in self.actor.parameters()]
        self.theta = nn.Parameter(nn.utils.parameters_to_vector(self.actor.parameters()).detach().clone())
        self.opt = torch.optim.Adam([self.theta], lr=config.lr)
        self.rng = np.random.default_rng(seed)
        self._new_generation()

    def _new_generation(self) -> None:
        half = self.rng.standard_normal((self.config.pairs, self.theta.numel()))
        self.eps = np.concatenate([half, -half])  # (2 pairs, D): the antithetic pairs
        self.fitness = np.zeros(len(self.eps) * self.episodes)  # per world

    def _population(self) -> dict[str, torch.Tensor]:
        """The perturbed actors' parameters and buffers by name, each (2 pairs, ...)."""
        flat = self.theta.detach()[None] + self.config.sigma * torch.from_numpy(self.eps).float()
        sizes = [int(np.prod(s)) for s in self.shapes]
        p = {n: t.reshape(len(flat), *s) for n, t, s in zip(self.names, flat.split(sizes, -1), self.shapes,
                                                                strict=True)}  # fmt: skip
        return {**p, **{n: b.expand(len(flat), *b.shape) for n, b in self.actor.named_buffers()}}

    def explore(self, obs: np.ndarray) -> np.ndarray:
        """The perturbed actors' actions (B, n, A) for observations (B, n, D): world b is perturbation b // E."""
        b, n, d = obs.shape
        x = torch.from_numpy(np.asarray(obs, np.float32)).reshape(len(self.eps), self.episodes * n, d)
        with torch.no_grad():
            out = mcotsk_pass(self._population(), x, self.actor.config, stacked=True)
        return out.reshape(b, n, -1).numpy().astype(np.float64)

    def observe(self, step: Step, robots: np.ndarray, success_reward: float) -> None:
        if self.config.fitness == "return":
            self.fitness += step.reward[:, robots].mean(-1)
        else:
            found = (step.terminated[:, robots] & (step.reward[:, robots] >= success_reward)).any(-1)
            self.fitness = np.maximum(self.fitness, found.astype(float))

    def learn(self) -> dict[str, float]:
        """The generation's Adam step on the centred-rank gradient; draws the next generation."""
        per = self.fitness.reshape(len(self.eps), self.episodes).mean(1)
        shaped = centred_ranks(per)
        pairs = self.config.pairs
        grad = es_gradient(self.eps[:pairs], shaped[:pairs], shaped[pairs:], self.config.sigma)
        self.theta.grad = -torch.from_numpy(grad).float()  # Adam descends: ascend the fitness
        self.opt.step()
        with torch.no_grad():
            nn.utils.vector_to_parameters(self.theta.detach().clone(), self.actor.parameters())
        stats = {"fitness_mean": float(per.mean()), "fitness_best": float(per.max())}
        self._new_generation()
        return stats

    def state_dict(self) -> dict:
        return {"theta": self.theta.data, "opt": self.opt.state_dict(), "rng": self.rng.bit_generator.state,
                "eps": torch.from_numpy(self.eps)}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.theta.data.copy_(state["theta"])
        self.opt.load_state_dict(state["opt"])
        self.rng.bit_generator.state = state["rng"]
        self.eps = state["eps"].numpy().copy()
        self.fitness = np.zeros(len(self.eps) * self.episodes)
        with torch.no_grad():
            nn.utils.vector_to_parameters(self.theta.detach().clone(), self.actor.parameters())


class ES(Members):
    """The trainer's ES ``Learner`` of S runs x G groups (``mcofis.algorithms.learner``). ``act`` gives the mean
    actors' actions (what the history records); ``explore`` replaces them with the perturbed actors' on the
    observations ``act`` last saw; a generation ends with each batch of episodes (``end_episodes``)."""

    EPISODE_STATS = ESMember.STATS
    needs_state = False

    def __init__(self, members: list[ESMember], groups: list[np.ndarray], success_reward: float) -> None:
        super().__init__(members, groups)
        self.success_reward = success_reward
        self._obs: np.ndarray | None = None

    def world_seeds(self, seed: int, episode: int, worlds: int) -> np.ndarray:
        """The training seeds of a run's worlds: one set of E episodes, the same for every perturbation."""
        e = self.members[0].episodes
        return np.tile(training_seeds(seed, episode, e), worlds // e)

    def act(self, obs: np.ndarray) -> np.ndarray:
        self._obs = obs
        return super().act(obs)

    def explore(self, member: int, actions: np.ndarray) -> np.ndarray:
        return self.members[member].explore(self._obs[member])

    def distribution(self, member: int, obs: torch.Tensor) -> torch.distributions.Distribution:
        """The search distribution's actions at ``obs``: the mean actor's, spread by nothing (a point mass is not
        a torch distribution; a Normal of std 1e-6 stands for it)."""
        with torch.no_grad():
            return torch.distributions.Normal(self.members[member].actor(obs), 1e-6)

    def observe(self, member: int, step: Step, robots: np.ndarray) -> None:
        self.members[member].observe(step, robots, self.success_reward)


def make_learner(actors: list[MCOTSK], search: SearchConfig, config: ESConfig, runs: list[TrainConfig],
                 vectorised: bool | None = None) -> ES:  # fmt: skip
    """The trainer's ES (registry entry ``"es"``): per run one member per group of robots (one group with
    ``sharing="shared"``, else one per robot), member j of run k seeded ``runs[k].seed + j``."""
    groups = robot_groups(search.n_robots, runs[0].sharing)
    members = [ESMember(actor, config, run.seed + j, run.worlds) for actor, run in zip(actors, runs, strict=True)
               for j in range(len(groups))]  # fmt: skip
    return ES(members, groups, search.success_reward)
