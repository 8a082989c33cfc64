"""DDPG with an MCOTSK actor: the paper's reinforced stage (Section 2.3, Eqs. 7-10), as a ``Learner``.

Reads top to bottom like a reference implementation:

- ``Critic``: the authors' small critic (state -> 30 and action -> 30, summed, ReLU, -> 1) or an MLP;
- ``td_target``: r + gamma (1 - terminated) q_targ(s', actor_targ(s')); terminal transitions (source
  reached, area left) cut the bootstrap, step-limit truncations do not;
- ``soft_update``: phi_targ <- rho phi_targ + (1 - rho) phi (Eqs. 9-10);
- ``DDPG``: actor, critic, targets, optimisers, a replay buffer and Gaussian exploration noise with the
  authors' decay; ``update`` takes one critic step on Eq. 7 and one actor step on Eq. 8.

Beyond the paper, each off by default (so the defaults are the paper's DDPG): a critic warm-up
(``actor_delay`` learning steps before the actor's first step), TD3's remedies for DDPG's overestimation
and instability (Fujimoto et al. 2018: ``twin_critics``, the smaller of two critics' targets;
``policy_delay``, actor and target steps every k critic steps; ``target_noise``, smoothing noise on the
target action), and ``critic_input="standardised"``, the critic reading the state through the actor's
input standardisation instead of raw readings of O(1-1000).
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from mcofis.algorithms.learner import Resumable
from mcofis.algorithms.replay import ReplayBuffer
from mcofis.config import DDPGConfig
from mcofis.model import MCOTSK
from odor_marl.rollout import Step


class Critic(nn.Module):
    """q(s, a). ``authors``: relu(W_s s + W_a a) -> linear; ``mlp``: [s, a] -> hidden -> hidden -> 1."""

    def __init__(self, state_size: int, action_size: int, kind: str = "authors", hidden: int = 30) -> None:
        super().__init__()
        self.kind = kind
        if kind == "authors":
            self.state = nn.Linear(state_size, hidden)
            self.action = nn.Linear(action_size, hidden)
            self.out = nn.Linear(hidden, 1)
        else:
            self.net = nn.Sequential(nn.Linear(state_size + action_size, hidden), nn.ReLU(),
                                     nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))  # fmt: skip

    def forward(self, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        if self.kind == "authors":
            return self.out(torch.relu(self.state(s) + self.action(a)))[..., 0]
        return self.net(torch.cat([s, a], dim=-1))[..., 0]


def td_target(r: torch.Tensor, q_next: torch.Tensor, terminated: torch.Tensor, gamma: float) -> torch.Tensor:
    """The target of Eq. 7: r + gamma q_targ(s', a'), without the bootstrap for terminal transitions."""
    return r + gamma * (1.0 - terminated) * q_next


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, rho: float) -> None:
    """Eqs. 9-10: every target parameter <- rho * target + (1 - rho) * source."""
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.mul_(rho).add_(s, alpha=1.0 - rho)


class DDPG(Resumable):
    """One actor (an MCOTSK), its critic, both targets, optimisers, a replay buffer and exploration noise.

    ``seed`` drives the critic's initialisation (global torch generator, as the authors' code) and a
    numpy generator for the exploration noise and the replay batches.
    """

    def __init__(self, actor: MCOTSK, config: DDPGConfig | None = None, seed: int = 0) -> None:
        self.config = config = config or DDPGConfig()
        torch.manual_seed(seed)
        self.actor = actor
        m, p = actor.config.n_inputs, actor.config.n_outputs
        self.critics = nn.ModuleList(Critic(m, p, config.critic, config.hidden)
                                     for _ in range(2 if config.twin_critics else 1))  # fmt: skip
        self.actor_targ = copy.deepcopy(actor).eval()
        self.critics_targ = copy.deepcopy(self.critics)
        self.actor_opt = torch.optim.AdamW(actor.parameter_groups(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr)
        self.buffer = ReplayBuffer(config.buffer_size, m, p)
        self.rng = np.random.default_rng(seed)
        self.learn_steps = 0

    def q(self, critics: nn.ModuleList, s: torch.Tensor, a: torch.Tensor) -> list[torch.Tensor]:
        """Every critic's estimate q(s, a) (the state standardised first with ``critic_input="standardised"``)."""
        if self.config.critic_input == "standardised":
            s = self.actor.standardise(s)
        return [critic(s, a) for critic in critics]

    @property
    def actors(self) -> list[MCOTSK]:
        return [self.actor]

    @property
    def noise_std(self) -> float:
        """Current exploration std: linear decay per learning step down to the floor."""
        c = self.config
        return max(c.noise_min, c.noise_std - c.noise_decay * self.learn_steps)

    def act(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.actor(torch.from_numpy(np.asarray(obs, np.float32))).numpy()

    def explore(self, actions: np.ndarray) -> np.ndarray:
        return np.clip(actions + self.noise_std * self.rng.standard_normal(actions.shape), -1.0, 1.0)

    def observe(self, step: Step, robots: np.ndarray) -> None:
        """Add the transitions of the running robots among ``robots``."""
        rows = np.zeros(step.running.shape, bool)
        rows[:, robots] = step.running[:, robots]
        self.buffer.add(step.obs[rows], step.action[rows], step.reward[rows], step.next_obs[rows],
                        step.terminated[rows].astype(np.float32))  # fmt: skip

    def update(self) -> dict[str, float]:
        """One critic step (Eq. 7), one actor step (Eq. 8), soft target updates (Eqs. 9-10), once the
        buffer holds ``learning_starts`` (and at least a batch of) transitions."""
        c = self.config
        if self.buffer.count < max(c.learning_starts, c.batch_size):
            return {}
        s, a, r, s2, term = self.buffer.sample(c.batch_size, self.rng)
        with torch.no_grad():
            a2 = self.actor_targ(s2)
            if c.target_noise > 0:
                noise = np.clip(c.target_noise * self.rng.standard_normal(a2.shape), -c.target_noise_clip,
                                c.target_noise_clip)  # fmt: skip
                a2 = (a2 + torch.from_numpy(noise.astype(np.float32))).clamp(-1.0, 1.0)
            q_next = self.q(self.critics_targ, s2, a2)
            y = td_target(r, q_next[0] if len(q_next) == 1 else torch.minimum(*q_next), term, c.gamma)
        qs = self.q(self.critics, s, a)
        critic_loss = sum(torch.mean((q - y) ** 2) for q in qs)
        if not torch.isfinite(critic_loss):
            raise FloatingPointError(f"DDPG diverged: the critic loss is not finite at learning step "
                                     f"{self.learn_steps}")  # fmt: skip
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        stats = {"critic_loss": critic_loss.item(), "q": qs[0].mean().item()}
        policy_step = self.learn_steps >= c.actor_delay and self.learn_steps % c.policy_delay == 0
        if policy_step:
            self.actor.train()
            actor_loss = -self.q(self.critics[:1], s, self.actor(s))[0].mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            self.actor.eval()
        soft_update(self.critics_targ, self.critics, c.rho)
        if policy_step:
            soft_update(self.actor_targ, self.actor, c.rho)
        self.learn_steps += 1
        return stats

    _NETS = ("actor", "critics", "actor_targ", "critics_targ", "actor_opt", "critic_opt")
