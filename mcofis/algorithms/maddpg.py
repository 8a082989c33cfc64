"""A centralised critic for decentralised MCOTSK actors (MADDPG, Lowe et al. 2017), as a ``Learner``.

Every robot keeps its own actor mu_i(o_i) (or all share one); the critic sees what no robot can: the
global state s (``SearchCore.state``) and every robot's action. With parameter sharing in the critic, it
also sees which robot it scores (a one-hot index), so one network gives every robot's Q_i(s, a_1..a_N):

    y_i = r_i + gamma (1 - terminated_i) Q_i'(s', mu_1'(o_1'), ..., mu_N'(o_N'))          (cf. Eq. 7)
    actor i: maximise Q_i(s, a_1, .., mu_i(o_i), .., a_N), the other actions from the buffer  (cf. Eq. 8)

Only robots that acted in a step contribute to the losses (finished robots' actions do not matter).
Targets are soft-updated (Eqs. 9-10); exploration, hyperparameters and the seeding follow ``DDPGConfig``.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn

from mcofis.algorithms.ddpg import DDPGConfig, soft_update, td_target
from mcofis.algorithms.learner import OneRun, Resumable
from mcofis.config import TrainConfig
from mcofis.model import MCOTSK
from odor_marl.evaluation.rollout import Step
from odor_marl.world.config import SearchConfig
from odor_marl.world.core import state_bounds


class CentralCritic(nn.Module):
    """Q_i(s, a_1..a_N): [state, all actions, one-hot i] -> hidden -> hidden -> 1, for every robot i at once."""

    def __init__(self, state_size: int, n_robots: int, action_size: int, hidden: int) -> None:
        super().__init__()
        self.n = n_robots
        self.net = nn.Sequential(nn.Linear(state_size + n_robots * action_size + n_robots, hidden), nn.ReLU(),
                                 nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))  # fmt: skip

    def forward(self, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """s (M, S), a (M, N, A) -> (M, N): every robot's Q."""
        m = s.shape[0]
        joint = torch.cat([s, a.reshape(m, -1)], dim=-1)[:, None].expand(m, self.n, -1)
        onehot = torch.eye(self.n).expand(m, -1, -1)
        return self.net(torch.cat([joint, onehot], dim=-1))[..., 0]


class JointReplay:
    """Ring buffer of world steps: s, o (N, D), a (N, A), r (N), s', o', terminated (N), acted (N)."""

    FIELDS = ("s", "o", "a", "r", "s2", "o2", "term", "acted")

    def __init__(self, size: int, state_size: int, n: int, obs_size: int, action_size: int) -> None:
        shapes = {"s": (state_size,), "o": (n, obs_size), "a": (n, action_size), "r": (n,), "s2": (state_size,),
                  "o2": (n, obs_size), "term": (n,), "acted": (n,)}  # fmt: skip
        self.data = {k: np.zeros((size, *shape), np.float32) for k, shape in shapes.items()}
        self.size, self.count, self.next = size, 0, 0

    def add(self, **batch: np.ndarray) -> None:
        n = len(batch["r"])
        idx = (self.next + np.arange(n)) % self.size
        for k in self.FIELDS:
            self.data[k][idx] = batch[k]
        self.next, self.count = int((self.next + n) % self.size), min(self.count + n, self.size)

    def sample(self, batch: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        idx = rng.integers(0, self.count, batch)
        return {k: torch.from_numpy(v[idx]) for k, v in self.data.items()}

    def state_dict(self) -> dict:
        return {"data": {k: torch.from_numpy(v.copy()) for k, v in self.data.items()}, "count": self.count,
                "next": self.next}  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.data = {k: v.numpy().copy() for k, v in state["data"].items()}
        self.count, self.next = state["count"], state["next"]


class MADDPG(Resumable):
    """Decentralised actors (``shared``: one for every robot; else one per robot), one centralised critic."""

    needs_state = True

    def __init__(self, actor: MCOTSK, n_robots: int, state_size: int, config: DDPGConfig | None = None,
                 seed: int = 0, shared: bool = True) -> None:  # fmt: skip
        self.config = config = config or DDPGConfig()
        if config.anchor > 0:
            raise ValueError(f"ddpg.anchor = {config.anchor}: MADDPG has no anchored actor loss; use 0 (or ddpg)")
        torch.manual_seed(seed)
        self.n, self.shared = n_robots, shared
        self._actors = nn.ModuleList(copy.deepcopy(actor).eval() for _ in range(1 if shared else n_robots))
        m, p = actor.config.n_inputs, actor.config.n_outputs
        self.critic = CentralCritic(state_size, n_robots, p, max(config.hidden, 64))
        self.actors_targ = copy.deepcopy(self._actors)
        self.critic_targ = copy.deepcopy(self.critic)
        self.actor_opt = torch.optim.AdamW([g for a in self._actors for g in a.parameter_groups()], lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self.buffer = JointReplay(config.buffer_size, state_size, n_robots, m, p)
        self.rng = np.random.default_rng(seed)
        self.learn_steps = 0

    @property
    def actors(self) -> list[MCOTSK]:
        return list(self._actors)

    @property
    def noise_std(self) -> float:
        c = self.config
        return max(c.noise_min, c.noise_std - c.noise_decay * self.learn_steps)

    def _policy(self, actors: nn.ModuleList, obs: torch.Tensor) -> torch.Tensor:
        """(M, N, D) -> (M, N, A): robot i's action from actor i (or the shared one)."""
        if self.shared:
            return actors[0](obs)
        return torch.stack([actors[i](obs[:, i]) for i in range(self.n)], dim=1)

    def act(self, obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self._policy(self._actors, torch.from_numpy(np.asarray(obs, np.float32))).numpy()

    def explore(self, actions: np.ndarray) -> np.ndarray:
        return np.clip(actions + self.noise_std * self.rng.standard_normal(actions.shape), -1.0, 1.0)

    def observe(self, step: Step, robots: np.ndarray) -> None:
        """Add every world with a robot that acted (the learner owns all robots)."""
        if step.state is None:
            raise ValueError("MADDPG needs the global state: roll out with with_state=True")
        worlds = step.running.any(axis=1)
        self.buffer.add(s=step.state[worlds], o=step.obs[worlds], a=step.action[worlds], r=step.reward[worlds],
                        s2=step.next_state[worlds], o2=step.next_obs[worlds], term=step.terminated[worlds],
                        acted=step.running[worlds])  # fmt: skip

    def update(self) -> dict[str, float]:
        c = self.config
        if self.buffer.count < max(c.learning_starts // self.n, c.batch_size):
            return {}
        b = self.buffer.sample(c.batch_size, self.rng)
        acted = b["acted"]
        with torch.no_grad():
            q_next = self.critic_targ(b["s2"], self._policy(self.actors_targ, b["o2"]))
            y = td_target(b["r"], q_next, b["term"], c.gamma)
        q = self.critic(b["s"], b["a"])
        critic_loss = (((q - y) ** 2) * acted).sum() / acted.sum().clamp(min=1)
        if not torch.isfinite(critic_loss):
            raise FloatingPointError(f"MADDPG diverged: the critic loss is not finite at step {self.learn_steps}")
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        for actor in self._actors:
            actor.train()
        mine = self._policy(self._actors, b["o"])  # each robot's own action from its actor, the others' from D
        eye = torch.eye(self.n)[None, :, :, None]
        joint = eye * mine[:, None] + (1 - eye) * b["a"][:, None]  # (M, i, N, A): robot i's action replaced
        q_pi = torch.stack([self.critic(b["s"], joint[:, i])[:, i] for i in range(self.n)], dim=1)
        actor_loss = -(q_pi * acted).sum() / acted.sum().clamp(min=1)
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        for actor in self._actors:
            actor.eval()
        soft_update(self.critic_targ, self.critic, c.rho)
        soft_update(self.actors_targ, self._actors, c.rho)
        self.learn_steps += 1
        return {"critic_loss": critic_loss.item(), "q": float((q.detach() * acted).sum() / acted.sum().clamp(min=1))}

    _NETS = ("_actors", "critic", "actors_targ", "critic_targ", "actor_opt", "critic_opt")


def make_learner(actors: list[MCOTSK], search: SearchConfig, config: DDPGConfig, runs: list[TrainConfig],
                 vectorised: bool | None = None) -> OneRun:  # fmt: skip
    """The trainer's MADDPG ``Learner`` (registry entry ``"maddpg"``): one run, its robots one group, the actors
    shared or one per robot (``sharing``), seeded ``runs[0].seed``."""
    if len(runs) != 1:
        raise ValueError(f"maddpg trains one run at a time, not {len(runs)}: give the trainer one seed")
    (actor,), (run,) = actors, runs
    n = search.n_robots
    algorithm = MADDPG(actor, n, state_bounds(search)[0].size, config, run.seed, run.sharing == "shared")
    return OneRun(algorithm, n, run.seed)
