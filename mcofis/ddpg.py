"""DDPG with an MCOTSK actor: the paper's reinforced stage (Section 2.3, Eqs. 7-10).

Reads top to bottom like a reference implementation:

- ``Critic``: the authors' small critic (state -> 30 and action -> 30, summed, ReLU, -> 1) or an MLP;
- ``ReplayBuffer``: a ring buffer of transitions (s, a, r, s', terminated);
- ``td_target``: r + gamma (1 - terminated) q_targ(s', actor_targ(s')); terminal transitions (source
  reached, area left) cut the bootstrap, step-limit truncations do not;
- ``soft_update``: phi_targ <- rho phi_targ + (1 - rho) phi (Eqs. 9-10);
- ``DDPG.update``: one critic step on Eq. 7 and one actor step on Eq. 8;
- ``Trainer``: episodes on the rule book (one world, N robots; one shared actor and critic, or one pair
  per robot), Gaussian exploration noise with the authors' decay, actor snapshots every few episodes.

``Trainer`` runs it, resumable at episode boundaries; ``train`` is the one-call version.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, replace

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


class Trainer:
    """The training loop, resumable at episode boundaries.

    ``sharing="shared"``: one actor and critic fed by every robot's transitions (parameter sharing);
    ``"per_agent"``: one actor / critic / buffer per robot, each robot treating the others as part of the
    environment (independent DDPG). The single-robot paper run is N = 1 of either.
    Everything random (exploration noise, batches, DropRule) comes from ``config.seed``; ``state_dict``
    holds all of it, so a resumed run continues exactly as an uninterrupted one.
    """

    def __init__(self, actor: MCOTSK, search: SearchConfig, config: DDPGConfig | None = None,
                 sharing: str = "shared") -> None:  # fmt: skip
        self.config = config = config or DDPGConfig()
        check_choice("sharing", sharing, ("shared", "per_agent"))
        if search.observations != ("concentration", "concentration_change"):
            raise ValueError("DDPG with an MCOTSK actor needs observations=('concentration', 'concentration_change')")
        self.search, self.sharing = search, sharing
        n_agents = 1 if sharing == "shared" else search.n_robots
        self.agents = [
            DDPG(copy.deepcopy(actor).eval(), replace(config, seed=config.seed + k)) for k in range(n_agents)
        ]
        m, p = actor.config.n_inputs, actor.config.n_outputs
        self.buffers = [ReplayBuffer(config.buffer_size, m, p) for _ in range(n_agents)]
        self.rng = np.random.default_rng(config.seed)
        torch.manual_seed(config.seed)
        plume = (RecordedPlume(search.plume, 1, config.seed + search.seed_offset, search.max_steps,
                               search.step_duration) if config.reuse_plume else None)  # fmt: skip
        self.core = SearchCore(search, batch_size=1, plume=plume)
        self.episode = 0
        self.learn_steps = 0
        self.history: dict = {"episode_reward": [], "critic_loss": []}
        self.snapshots: dict[int, list[dict]] = {0: self._actor_states()}

    @property
    def actors(self) -> list[MCOTSK]:
        return [a.actor for a in self.agents]

    def _actor_states(self) -> list[dict]:
        return [copy.deepcopy(a.state_dict()) for a in self.actors]

    def _act(self, obs: np.ndarray) -> np.ndarray:
        """(N, P) noisy actions of the robots from their actor(s)."""
        with torch.no_grad():
            if self.sharing == "shared":
                action = self.actors[0](torch.from_numpy(obs)).numpy()
            else:
                action = np.stack([a(torch.from_numpy(obs[i])).numpy() for i, a in enumerate(self.actors)])
        cfg = self.config
        std = max(cfg.noise_min, cfg.noise_std - cfg.noise_decay * self.learn_steps)
        return np.clip(action + std * self.rng.standard_normal(action.shape), -1.0, 1.0)

    def run_episode(self) -> float:
        """One training episode; returns its total reward (mean over robots)."""
        cfg = self.config
        seed = cfg.seed * 1_000_003 + self.episode
        obs = self.core.reset(seed=seed, plume_seed=cfg.seed if cfg.reuse_plume else None)[0]
        total = np.zeros(self.search.n_robots)
        while self.core.active.any():
            running = self.core.active[0]
            action = self._act(obs)
            next_obs, reward, terminated, _ = self.core.step(action[None])
            next_obs, reward, terminated = next_obs[0], reward[0], terminated[0].astype(np.float32)
            for k, buffer in enumerate(self.buffers):
                rows = running if self.sharing == "shared" else running & (np.arange(len(running)) == k)
                buffer.add(obs[rows], action[rows], reward[rows], next_obs[rows], terminated[rows])
            total += reward
            obs = next_obs
            losses = [agent.update(*buffer.sample(cfg.batch_size, self.rng))[0]
                      for agent, buffer in zip(self.agents, self.buffers, strict=True)
                      if buffer.count >= max(cfg.learning_starts, cfg.batch_size)]  # fmt: skip
            if losses:
                self.history["critic_loss"].append(float(np.mean(losses)))
                self.learn_steps += 1
        self.episode += 1
        self.history["episode_reward"].append(float(total.mean()))
        if self.episode % cfg.snapshot_every == 0:
            self.snapshots[self.episode] = self._actor_states()
        return float(total.mean())

    def state_dict(self) -> dict:
        """Everything needed to resume: networks, optimisers, buffers, random states, counters, history."""
        return {
            "agents": [{"actor": a.actor.state_dict(), "critic": a.critic.state_dict(), "actor_targ":
                        a.actor_targ.state_dict(), "critic_targ": a.critic_targ.state_dict(), "actor_opt":
                        a.actor_opt.state_dict(), "critic_opt": a.critic_opt.state_dict()} for a in self.agents],
            "buffers": [vars(b).copy() for b in self.buffers],
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "episode": self.episode,
            "learn_steps": self.learn_steps,
            "history": copy.deepcopy(self.history),
            "snapshots": copy.deepcopy(self.snapshots),
        }  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        for agent, s in zip(self.agents, state["agents"], strict=True):
            for name in ("actor", "critic", "actor_targ", "critic_targ", "actor_opt", "critic_opt"):
                getattr(agent, name).load_state_dict(s[name])
        for buffer, s in zip(self.buffers, state["buffers"], strict=True):
            vars(buffer).update({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in s.items()})
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        self.episode, self.learn_steps = state["episode"], state["learn_steps"]
        self.history = copy.deepcopy(state["history"])
        self.snapshots = copy.deepcopy(state["snapshots"])


def train(actor: MCOTSK, search: SearchConfig, config: DDPGConfig | None = None, sharing: str = "shared") -> dict:
    """Train for ``config.episodes`` episodes; returns the history, the snapshots and the trained actors."""
    trainer = Trainer(actor, search, config, sharing)
    while trainer.episode < trainer.config.episodes:
        trainer.run_episode()
    actor.load_state_dict(trainer.actors[0].state_dict())
    return {**trainer.history, "snapshots": {e: s[0] for e, s in trainer.snapshots.items()},
            "actors": trainer.actors, "config": asdict(trainer.config)}  # fmt: skip
