"""PPO from the clone (Schulman et al. 2017): the MCOTSK as the mean of a Gaussian policy, a learner beside DDPG.

The policy is N(mean, diag(std^2)) on the env's action space [-1, 1] (the env clips a sample to it), with
mean = the MCOTSK's output and a learned, state-independent log-std per output. The value network sees the
same observation, standardised by the actor's stored input statistics (``MCOTSK.input_mean`` / ``input_std``).
The trainer rolls out a batch of ``worlds`` whole episodes (``mcofis.trainer``); after it, ``end_episodes``
computes GAE(lambda) advantages (Schulman et al. 2016, ``gae``) and takes ``epochs`` passes of ``minibatches``
minibatches of the clipped surrogate loss (``clipped_loss``), the value loss and an entropy bonus, CleanRL's
recipe (advantages normalised per minibatch, gradients clipped to ``max_grad_norm``).

From the clone rather than from scratch: the loss adds ``anchor * anchor_decay ** iteration`` times the mean
squared distance between the policy's mean and the starting actor's on the batch's observations (at equal
standard deviations, proportional to the KL divergence of the two Gaussians), so fine-tuning starts from the
clone instead of forgetting it while the value network is still wrong, and is free of it later. The actor runs
without DropRule (eval mode), so that its distribution is a function of its parameters alone and the ratio is
exactly 1 before the first step of a batch. With ``sharing="shared"`` the robots of a run share one actor and
one value network (parameter sharing, as IPPO/MAPPO do); ``"per_agent"`` gives each robot its own. The
multi-robot variant ``value_input="central"`` (MAPPO's agent-specific global state, Yu et al. 2022) feeds the
value network the robot's observation and the global state (``SearchCore.state``: every robot's pose, reading
and status, the sources found), while the actor still sees its own observation only.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from mcofis.algorithms.learner import Members, robot_groups
from mcofis.config import PPOConfig, TrainConfig
from mcofis.model import MCOTSK
from odor_marl.evaluation.rollout import Step
from odor_marl.world.config import SearchConfig
from odor_marl.world.core import state_bounds


def gae(reward: torch.Tensor, value: torch.Tensor, next_value: torch.Tensor, terminated: torch.Tensor,
        done: torch.Tensor, gamma: float, lam: float) -> tuple[torch.Tensor, torch.Tensor]:  # fmt: skip
    """GAE(lambda) advantages and value targets of trajectories (T, ...), time first:

        delta_t = r_t + gamma * V(s_{t+1}) * (1 - terminated_t) - V(s_t)
        A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1}

    ``terminated``: the episode ended in a terminal state (found the source, left the area: no value beyond);
    ``done``: it ended at t for any reason, a time limit included (truncation bootstraps through
    ``next_value`` but the recursion stops). Steps after a robot finished must carry zeros. Returns (A, A + V)."""
    delta = reward + gamma * next_value * (1.0 - terminated.float()) - value
    advantage = torch.zeros_like(delta)
    running = torch.zeros_like(delta[0])
    for t in range(len(delta) - 1, -1, -1):
        running = delta[t] + gamma * lam * (1.0 - done[t].float()) * running
        advantage[t] = running
    return advantage, advantage + value


def clipped_loss(logp: torch.Tensor, logp_old: torch.Tensor, advantage: torch.Tensor, clip: float) -> torch.Tensor:
    """The clipped surrogate objective as a loss: -mean(min(r A, clip(r, 1 - clip, 1 + clip) A)), r = pi / pi_old."""
    ratio = torch.exp(logp - logp_old)
    return -torch.min(ratio * advantage, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantage).mean()


class ValueNet(nn.Module):
    """V(s): an MLP (two Tanh layers of ``hidden``) on standardised observations (..., D) -> (...)."""

    def __init__(self, n_inputs: int, hidden: int, input_mean: torch.Tensor, input_std: torch.Tensor) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(n_inputs, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(),
                                 nn.Linear(hidden, 1))  # fmt: skip
        self.register_buffer("input_mean", input_mean.clone())
        self.register_buffer("input_std", input_std.clone())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net((obs - self.input_mean) / self.input_std).squeeze(-1)


class PPOMember:
    """One actor's PPO: its actor, log-std, value network, optimiser, anchor (the starting actor, frozen), its
    random streams (numpy for the actions' noise, torch for the minibatches) and the batch being collected."""

    STATS = ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "std", "anchor")

    def __init__(self, actor: MCOTSK, config: PPOConfig, seed: int,
                 state_bounds: tuple[np.ndarray, np.ndarray] | None = None) -> None:  # fmt: skip
        self.config, self.central = config, state_bounds is not None
        self.actor = copy.deepcopy(actor).eval()
        self.start = copy.deepcopy(actor).eval().requires_grad_(False)
        mean, std = actor.input_mean, actor.input_std
        if self.central:  # the global state standardised by its bounds: centre and half-range
            low, high = (torch.from_numpy(b) for b in state_bounds)
            mean, std = torch.cat([mean, (low + high) / 2]), torch.cat([std, (high - low) / 2])
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            self.value = ValueNet(len(mean), config.hidden, mean, std)
        self.log_std = nn.Parameter(torch.full((actor.config.n_outputs,), float(config.log_std)))
        self.opt = torch.optim.Adam([{"params": [*self.actor.parameters(), self.log_std], "lr": config.lr},
                                     {"params": self.value.parameters(), "lr": config.value_lr}], eps=1e-5)  # fmt: skip
        self.rng = np.random.default_rng(seed)
        self.gen = torch.Generator().manual_seed(seed)
        self.iteration = 0
        self.batch: list[tuple[np.ndarray, ...]] = []

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.actor(obs), self.log_std.exp())

    def _noise(self, shape: tuple[int, ...]) -> np.ndarray:
        return self.log_std.detach().exp().double().numpy() * self.rng.standard_normal(shape)

    def observe(self, step: Step, robots: np.ndarray) -> None:
        done = step.terminated | step.truncated
        value_obs, value_next = step.obs, step.next_obs
        if self.central:  # each robot's observation beside the global state
            n = step.obs.shape[1]
            value_obs = np.concatenate([step.obs, np.repeat(step.state[:, None], n, 1)], -1)
            value_next = np.concatenate([step.next_obs, np.repeat(step.next_state[:, None], n, 1)], -1)
        self.batch.append(tuple(a[:, robots] for a in (step.obs, step.action, step.reward, value_obs, value_next,
                                                       step.terminated, done, step.running)))  # fmt: skip

    def learn(self) -> dict[str, float]:
        """GAE over the collected episodes, then the minibatch epochs; clears the batch."""
        cfg = self.config
        obs, action, reward, value_obs, value_next, terminated, done, running = (
            torch.from_numpy(np.stack(x)) for x in zip(*self.batch, strict=True))  # fmt: skip
        self.batch = []
        obs, action, value_obs, value_next = obs.float(), action.float(), value_obs.float(), value_next.float()
        mask = running
        with torch.no_grad():
            value, next_value = self.value(value_obs) * mask, self.value(value_next) * mask
            advantage, target = gae(reward.float() * mask, value, next_value, terminated, done, cfg.gamma,
                                    cfg.gae_lambda)  # fmt: skip
            obs, action, advantage, target = obs[mask], action[mask], advantage[mask], target[mask]
            value_obs = value_obs[mask]
            logp_old = self.distribution(obs).log_prob(action).sum(-1)
            start_mean = self.start(obs)
        anchor = cfg.anchor * cfg.anchor_decay**self.iteration
        n, size = len(obs), max(1, len(obs) // cfg.minibatches)
        sums = dict.fromkeys(self.STATS[:-1], 0.0)
        count = 0
        for _ in range(cfg.epochs):
            order = torch.randperm(n, generator=self.gen)
            for start in range(0, n - size + 1, size):
                idx = order[start : start + size]
                stats = self._step(obs[idx], value_obs[idx], action[idx], advantage[idx], target[idx],
                                   logp_old[idx], start_mean[idx], anchor)  # fmt: skip
                for k, v in stats.items():
                    sums[k] += v
                count += 1
        self.iteration += 1
        return {**{k: v / max(count, 1) for k, v in sums.items()}, "anchor": anchor}

    def _step(self, obs, value_obs, action, advantage, target, logp_old, start_mean,
              anchor: float) -> dict[str, float]:  # fmt: skip
        cfg = self.config
        dist = self.distribution(obs)
        logp = dist.log_prob(action).sum(-1)
        adv = (advantage - advantage.mean()) / (advantage.std(unbiased=False) + 1e-8)
        policy_loss = clipped_loss(logp, logp_old, adv, cfg.clip)
        value_loss = 0.5 * ((self.value(value_obs) - target) ** 2).mean()
        entropy = dist.entropy().sum(-1).mean()
        anchor_loss = ((dist.mean - start_mean) ** 2).sum(-1).mean()
        loss = policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * entropy + anchor * anchor_loss
        self.opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_([*self.actor.parameters(), self.log_std, *self.value.parameters()],
                                 cfg.max_grad_norm)  # fmt: skip
        self.opt.step()
        with torch.no_grad():
            log_ratio = logp - logp_old
            kl = ((log_ratio.exp() - 1) - log_ratio).mean()  # the k3 estimator, non-negative
            clipped = ((log_ratio.exp() - 1).abs() > cfg.clip).float().mean()
        return {"policy_loss": policy_loss.item(), "value_loss": value_loss.item(), "entropy": entropy.item(),
                "approx_kl": kl.item(), "clip_fraction": clipped.item(),
                "std": float(self.log_std.detach().exp().mean())}  # fmt: skip

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "value": self.value.state_dict(), "log_std": self.log_std.data,
                "opt": self.opt.state_dict(), "rng": self.rng.bit_generator.state, "gen": self.gen.get_state(),
                "iteration": self.iteration}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.value.load_state_dict(state["value"])
        self.log_std.data.copy_(state["log_std"])
        self.opt.load_state_dict(state["opt"])
        self.rng.bit_generator.state = state["rng"]
        self.gen.set_state(state["gen"])
        self.iteration = state["iteration"]


class PPO(Members):
    """The trainer's PPO ``Learner`` of S runs x G groups (members run-major, ``mcofis.algorithms.learner``):
    it acts through ``act`` / ``explore``, collects in ``observe`` and learns once per batch of episodes in
    ``end_episodes``."""

    EPISODE_STATS = PPOMember.STATS

    def __init__(self, members: list[PPOMember], groups: list[np.ndarray]) -> None:
        super().__init__(members, groups)
        self.needs_state = members[0].central

    def explore(self, member: int, actions: np.ndarray) -> np.ndarray:
        return actions + self.members[member]._noise(actions.shape)

    def distribution(self, member: int, obs: torch.Tensor) -> torch.distributions.Distribution:
        return self.members[member].distribution(obs)

    def observe(self, member: int, step: Step, robots: np.ndarray) -> None:
        self.members[member].observe(step, robots)

    def end_episodes(self, active: np.ndarray) -> list[dict[str, float]]:
        return super().end_episodes(active & np.array([bool(m.batch) for m in self.members]))


def make_learner(actors: list[MCOTSK], search: SearchConfig, config: PPOConfig, runs: list[TrainConfig],
                 vectorised: bool | None = None) -> PPO:  # fmt: skip
    """The trainer's PPO (registry entry ``"ppo"``): per run one member per group of robots (one group with
    ``sharing="shared"``, else one per robot), member j of run k seeded ``runs[k].seed + j``."""
    groups = robot_groups(search.n_robots, runs[0].sharing)
    bounds = state_bounds(search) if config.value_input == "central" else None
    members = [PPOMember(actor, config, run.seed + j, bounds) for actor, run in zip(actors, runs, strict=True)
               for j in range(len(groups))]  # fmt: skip
    return PPO(members, groups)
