"""DDPG with an MCOTSK actor: the paper's reinforced stage (Section 2.3, Eqs. 7-10).

Reads top to bottom like a reference implementation:

- ``Critic``: the authors' small critic (state -> 30 and action -> 30, summed, ReLU, -> 1) or an MLP;
- ``ReplayBuffer``: a ring buffer of transitions (s, a, r, s', terminated);
- ``td_target``: r + gamma (1 - terminated) q_targ(s', actor_targ(s')); terminal transitions (source
  reached, area left) cut the bootstrap, step-limit truncations do not;
- ``soft_update``: phi_targ <- rho phi_targ + (1 - rho) phi (Eqs. 9-10);
- ``DDPG.update``: one critic step on Eq. 7 and one actor step on Eq. 8;
- ``train``: episodes on the batched rule book (B = 1 world, N robots feeding one shared actor and
  critic), Gaussian exploration noise with the authors' decay, actor snapshots every few episodes.

Status: the algorithm and the single-world training loop; per-agent actors, the CLI, checkpoint /
resume and the figures are not built yet.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from mcofis.model import MCOTSK
from odor_marl.checks import check_choice, check_int, check_number
from odor_marl.config import SearchConfig
from odor_marl.core import SearchCore
from odor_marl.plume.recorded import RecordedPlume


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters; defaults from the paper and the authors' code (REFERENCE.md section 2)."""

    episodes: int = 360
    buffer_size: int = 5000
    batch_size: int = 32
    actor_lr: float = 1e-4
    critic_lr: float = 2e-3
    gamma: float = 0.9
    rho: float = 0.9  # the paper; the authors' code uses 0.99 (tau = 0.01)
    noise_std: float = 1.0
    noise_decay: float = 1e-4  # per learning step
    noise_min: float = 0.1
    learning_starts: int = 96  # 3 x batch
    snapshot_every: int = 20
    critic: str = "authors"
    hidden: int = 30
    reuse_plume: bool = True  # one pre-generated plume for every training episode, as the authors did
    seed: int = 0

    def __post_init__(self) -> None:
        check_int("episodes", self.episodes, 1, 10**7)
        check_int("buffer_size", self.buffer_size, 1, 10**8)
        check_int("batch_size", self.batch_size, 1, 10**6)
        check_number("actor_lr", self.actor_lr, 0.0, 1.0, low_open=True)
        check_number("critic_lr", self.critic_lr, 0.0, 1.0, low_open=True)
        check_number("gamma", self.gamma, 0.0, 1.0)
        check_number("rho", self.rho, 0.0, 1.0)
        check_number("noise_std", self.noise_std, 0.0)
        check_number("noise_decay", self.noise_decay, 0.0)
        check_number("noise_min", self.noise_min, 0.0)
        check_int("learning_starts", self.learning_starts, 0, 10**9)
        check_int("snapshot_every", self.snapshot_every, 1, 10**7)
        check_choice("critic", self.critic, ("authors", "mlp"))
        check_int("hidden", self.hidden, 1, 10**5)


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


class ReplayBuffer:
    """Fixed-size ring buffer of (s, a, r, s', terminated) as float32 arrays."""

    def __init__(self, size: int, state_size: int, action_size: int) -> None:
        self.s = np.zeros((size, state_size), np.float32)
        self.a = np.zeros((size, action_size), np.float32)
        self.r = np.zeros(size, np.float32)
        self.s2 = np.zeros((size, state_size), np.float32)
        self.term = np.zeros(size, np.float32)
        self.size, self.count, self.next = size, 0, 0

    def add(self, s: np.ndarray, a: np.ndarray, r: np.ndarray, s2: np.ndarray, term: np.ndarray) -> None:
        """Add a batch of transitions (n, ...) at once."""
        idx = (self.next + np.arange(len(r))) % self.size
        self.s[idx], self.a[idx], self.r[idx], self.s2[idx], self.term[idx] = s, a, r, s2, term
        self.next = int((self.next + len(r)) % self.size)
        self.count = min(self.count + len(r), self.size)

    def sample(self, batch: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        idx = rng.integers(0, self.count, batch)
        return tuple(torch.from_numpy(x[idx]) for x in (self.s, self.a, self.r, self.s2, self.term))


def td_target(r: torch.Tensor, q_next: torch.Tensor, terminated: torch.Tensor, gamma: float) -> torch.Tensor:
    """The target of Eq. 7: r + gamma q_targ(s', a'), without the bootstrap for terminal transitions."""
    return r + gamma * (1.0 - terminated) * q_next


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, rho: float) -> None:
    """Eqs. 9-10: every target parameter <- rho * target + (1 - rho) * source."""
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.mul_(rho).add_(s, alpha=1.0 - rho)


class DDPG:
    """Actor, critic, their targets and optimisers; ``update`` takes one learning step."""

    def __init__(self, actor: MCOTSK, config: DDPGConfig) -> None:
        self.config = config
        torch.manual_seed(config.seed)
        self.actor = actor
        m, p = actor.config.n_inputs, actor.config.n_outputs
        self.critic = Critic(m, p, config.critic, config.hidden)
        self.actor_targ = copy.deepcopy(actor).eval()
        self.critic_targ = copy.deepcopy(self.critic)
        self.actor_opt = torch.optim.AdamW(actor.parameter_groups(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)

    def update(self, s, a, r, s2, term) -> tuple[float, float]:
        """One critic step (Eq. 7), one actor step (Eq. 8), soft target updates (Eqs. 9-10)."""
        with torch.no_grad():
            y = td_target(r, self.critic_targ(s2, self.actor_targ(s2)), term, self.config.gamma)
        critic_loss = torch.mean((self.critic(s, a) - y) ** 2)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        self.actor.train()
        actor_loss = -self.critic(s, self.actor(s)).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        self.actor.eval()
        soft_update(self.critic_targ, self.critic, self.config.rho)
        soft_update(self.actor_targ, self.actor, self.config.rho)
        return critic_loss.item(), actor_loss.item()


def train(actor: MCOTSK, search: SearchConfig, config: DDPGConfig | None = None) -> dict:
    """Train ``actor`` (in place) for ``config.episodes`` episodes of ``search`` (one world, N robots, one
    shared actor and critic). Returns per-episode total rewards (mean over robots), the critic losses, and
    actor snapshots (state dicts) at episode 0 and every ``snapshot_every`` episodes.

    Observations must be the paper's [C_t, dC_t] (the actor's inputs); actions are in [-1, 1].
    """
    config = config or DDPGConfig()
    if search.observations != ("concentration", "concentration_change"):
        raise ValueError("DDPG with an MCOTSK actor needs observations=('concentration', 'concentration_change')")
    rng = np.random.default_rng(config.seed)
    agent = DDPG(actor.eval(), config)
    plume = (RecordedPlume(search.plume, 1, config.seed + search.seed_offset, search.max_steps, search.step_duration)
             if config.reuse_plume else None)  # fmt: skip
    core = SearchCore(search, batch_size=1, plume=plume)
    buffer = ReplayBuffer(config.buffer_size, actor.config.n_inputs, actor.config.n_outputs)
    history: dict = {"episode_reward": [], "critic_loss": [], "snapshots": {0: copy.deepcopy(actor.state_dict())}}
    learn_steps = 0
    for episode in range(config.episodes):
        seed = config.seed * 1_000_003 + episode
        obs = core.reset(seed=seed, plume_seed=config.seed if config.reuse_plume else None)
        total = np.zeros(search.n_robots)
        while core.active.any():
            running = core.active[0]
            with torch.no_grad():
                action = actor(torch.from_numpy(obs[0])).numpy()
            std = max(config.noise_min, config.noise_std - config.noise_decay * learn_steps)
            action = np.clip(action + std * rng.standard_normal(action.shape), -1.0, 1.0)
            next_obs, reward, terminated, _ = core.step(action[None])
            buffer.add(obs[0][running], action[running], reward[0][running], next_obs[0][running],
                       terminated[0][running].astype(np.float32))  # fmt: skip
            total += reward[0]
            obs = next_obs
            if buffer.count >= max(config.learning_starts, config.batch_size):
                loss, _ = agent.update(*buffer.sample(config.batch_size, rng))
                history["critic_loss"].append(loss)
                learn_steps += 1
        history["episode_reward"].append(float(total.mean()))
        if (episode + 1) % config.snapshot_every == 0:
            history["snapshots"][episode + 1] = copy.deepcopy(actor.state_dict())
    history["config"] = asdict(config)
    return history
