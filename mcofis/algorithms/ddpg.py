"""DDPG with an MCOTSK actor: the paper's reinforced stage (Section 2.3, Eqs. 7-10), as a ``Learner``.

Reads top to bottom like a reference implementation:

- ``Critic``: the authors' small critic (state -> 30 and action -> 30, summed, ReLU, -> 1) or an MLP;
- ``td_target``: r + gamma (1 - terminated) q_targ(s', actor_targ(s')); terminal transitions (source
  reached, area left) cut the bootstrap, step-limit truncations do not;
- ``soft_update``: phi_targ <- rho phi_targ + (1 - rho) phi (Eqs. 9-10);
- ``DDPG``: one run's actor, critic, targets, optimisers, a replay buffer and Gaussian exploration noise with
  the authors' decay;
- ``StackedDDPG``: S >= 1 runs' ``DDPG`` learners updated as one; ``update`` takes one critic step on Eq. 7 and
  one actor step on Eq. 8 for each. It is the one statement of the update: a lone ``DDPG.update`` is a stack of
  one. The runs are a batch dimension (``mcofis.algorithms.stacking``: their networks one flat tensor each);
  ``vectorised``, their networks go in batched passes (``mcotsk_pass``, ``critic_pass`` with ``stacked``), else
  each member's in its own passes, bit for bit a lone run.

Beyond the paper, each off by default (so the defaults are the paper's DDPG): a critic warm-up
(``actor_delay`` learning steps before the actor's first step), TD3's remedies for DDPG's overestimation
and instability (Fujimoto et al. 2018: ``twin_critics``, the smaller of two critics' targets;
``policy_delay``, actor and target steps every k critic steps; ``target_noise``, smoothing noise on the
target action), and ``critic_input="standardised"``, the critic reading the state through the actor's
input standardisation instead of raw readings of O(1-1000), and ``anchor``, TD3+BC's actor loss with the
starting actor as its anchor (``actor_objective``).
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from mcofis.algorithms.learner import Resumable, robot_groups
from mcofis.algorithms.replay import ReplayBuffer
from mcofis.algorithms.stacking import FlatNet, MaskedAdam, own_tensors
from mcofis.config import DDPGConfig, TrainConfig
from mcofis.model import MCOTSK, mcotsk_pass
from odor_marl.evaluation.rollout import Step
from odor_marl.world.config import SearchConfig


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
        return critic_pass(dict(self.named_parameters()), s, a, self.kind)


def critic_pass(p: dict[str, torch.Tensor], s: torch.Tensor, a: torch.Tensor, kind: str,
                stacked: bool = False) -> torch.Tensor:  # fmt: skip
    """``Critic``'s arithmetic for its parameters ``p`` (by their module names): s (..., M), a (..., P) -> q
    (...); with ``stacked`` S critics at once: each tensor of ``p`` (S, ...), s (S, B, M), a (S, B, P) -> (S, B)."""

    def linear(x: torch.Tensor, name: str) -> torch.Tensor:
        w, b = p[f"{name}.weight"], p[f"{name}.bias"]
        return torch.baddbmm(b[:, None], x, w.mT) if stacked else torch.nn.functional.linear(x, w, b)

    if kind == "authors":
        return linear(torch.relu(linear(s, "state") + linear(a, "action")), "out")[..., 0]
    h = torch.relu(linear(torch.cat([s, a], dim=-1), "net.0"))
    return linear(torch.relu(linear(h, "net.2")), "net.4")[..., 0]


def actor_objective(q: torch.Tensor, pi: torch.Tensor, start: torch.Tensor | None, anchor: float,
                    mean: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:  # fmt: skip
    """The actor's loss per member, q (S, B), pi (S, B, P): Eq. 8, -mean q, when ``anchor`` is 0; else TD3+BC's
    form (Fujimoto and Gu 2021) anchored to the starting actor's actions ``start`` (S, B, P),
    -mean q / mean|q| + anchor * mean |pi - start|^2, mean|q| held constant. ``mean``: (S, B) -> (S,)."""
    if anchor == 0:
        return -mean(q)
    scale = mean(q.abs()).detach().clamp_min(1e-8)
    return -mean(q) / scale + anchor * mean(((pi - start) ** 2).sum(-1))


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
        if config.anchor > 0:  # the starting actor, frozen: what the anchored actor loss pulls towards
            self.actor_start = copy.deepcopy(actor).eval().requires_grad_(False)
            self._NETS = DDPG._NETS + ("actor_start",)
        self.critics_targ = copy.deepcopy(self.critics)
        self.actor_opt = torch.optim.AdamW(actor.parameter_groups(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr)
        self.buffer = ReplayBuffer(config.buffer_size, m, p)
        self.rng = np.random.default_rng(seed)
        self.learn_steps = 0
        self._stack: StackedDDPG | None = None  # this run alone, made by its first update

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
        """Gaussian exploration (``distribution``), clipped to [-1, 1]."""
        return np.clip(actions + self.noise_std * self.rng.standard_normal(actions.shape), -1.0, 1.0)

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        """The exploration policy before its clip to [-1, 1]: N(actor(obs), ``noise_std``^2) per action (..., A)."""
        with torch.no_grad():
            return torch.distributions.Normal(self.actor(obs), self.noise_std)

    def observe(self, step: Step, robots: np.ndarray) -> None:
        """Add the transitions of the running robots among ``robots``."""
        rows = np.zeros(step.running.shape, bool)
        rows[:, robots] = step.running[:, robots]
        self.buffer.add(step.obs[rows], step.action[rows], step.reward[rows], step.next_obs[rows],
                        step.terminated[rows].astype(np.float32))  # fmt: skip

    def update(self) -> dict[str, float]:
        """One critic step (Eq. 7), one actor step (Eq. 8), soft target updates (Eqs. 9-10), once the buffer
        holds ``learning_starts`` (and at least a batch of) transitions: ``StackedDDPG.update`` of this run alone
        (DropRule from torch's global generator); {} before."""
        if self._stack is None:
            self._stack = StackedDDPG([self], [None], vectorised=False)
        return self._stack.update(np.ones(1, bool))[0]

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        if self._stack is not None:
            self._stack.bind()

    _NETS = ("actor", "critics", "actor_targ", "critics_targ", "actor_opt", "critic_opt")


class StackedDDPG:
    """S >= 1 ``DDPG`` members (one config, networks of one shape) updated together, and the trainer's ``Learner``
    of DDPG (``make_learner``: the members of S runs of G ``groups`` of robots, run-major). ``generators``: one
    torch generator per member for DropRule (members of one run share one, drawn from in member order; None:
    torch's global generator).

    ``vectorised`` (default: S > 1): the networks of all members in one batched pass (``mcotsk_pass`` and
    ``critic_pass`` with ``stacked``), whose matrix products round differently from one member's (~1e-7), the
    same for any S and any companions; off, each member's networks in passes of their own, one member after
    another, and each member is its lone run bit for bit."""

    STEP_STATS, EPISODE_STATS, needs_state = ("critic_loss", "q"), ("noise_std",), False

    def __init__(self, members: list[DDPG], generators: list[torch.Generator | None],
                 vectorised: bool | None = None, groups: list[np.ndarray] | None = None) -> None:  # fmt: skip
        self.members, self.generators = members, generators
        self.groups = groups if groups is not None else [np.arange(1)]
        self.config = c = members[0].config
        if any(m.config != c for m in members):
            raise ValueError("stacked DDPG runs need one DDPG config")
        self.n_critics = len(members[0].critics)
        self.vectorised = len(members) > 1 if vectorised is None else vectorised
        self.actor_config = members[0].actor.config
        self.bind()

    def bind(self) -> None:
        """(Re)build the stacked storage from the members' current networks and optimiser states (after a
        ``load_state_dict`` of any member)."""
        ms = self.members
        self.actor = FlatNet([m.actor for m in ms])
        self.critics = FlatNet([m.critics for m in ms])
        self.actor_targ = FlatNet([m.actor_targ for m in ms])
        self.critics_targ = FlatNet([m.critics_targ for m in ms])
        self.actor_start = FlatNet([m.actor_start for m in ms]) if self.config.anchor > 0 else None
        for net in (self.actor_targ, self.critics_targ, self.actor_start):
            if net is not None:
                net.flat.requires_grad_(False)
        self.actor.flat.requires_grad_(True)
        self.critics.flat.requires_grad_(True)
        self.actor_opt = MaskedAdam(self.actor, [m.actor for m in ms], [m.actor_opt for m in ms])
        self.critic_opt = MaskedAdam(self.critics, [m.critics for m in ms], [m.critic_opt for m in ms])

    # ------------------------------------------------------------------------------ the networks
    def _each(self, f, *xs: torch.Tensor | dict | None) -> torch.Tensor:
        """``f`` on every member's slice of ``xs`` (S, ...) in turn, stacked: the lone runs' arithmetic."""

        def row(x, i: int):
            return {k: v[i] for k, v in x.items()} if isinstance(x, dict) else None if x is None else x[i]

        return torch.stack([f(*(row(x, i) for x in xs)) for i in range(len(self.members))])

    def _pi(self, p: dict[str, torch.Tensor], x: torch.Tensor, drop_u: torch.Tensor | None = None) -> torch.Tensor:
        """Every member's actor on its inputs x (S, ..., M) -> (S, ..., P), DropRule where ``drop_u``."""
        if self.vectorised:
            return mcotsk_pass(p, x, self.actor_config, drop_u, stacked=True)
        return self._each(lambda pi, xi, ui: mcotsk_pass(pi, xi, self.actor_config, ui), p, x, drop_u)

    def _q(self, critics: list[dict], s: torch.Tensor, a: torch.Tensor) -> list[torch.Tensor]:
        """Every member's critics q(s, a) (S, B), as ``DDPG.q`` (the state standardised first with
        ``critic_input="standardised"``)."""
        if self.config.critic_input == "standardised":
            s = (s - self.actor.buffers["input_mean"][:, None]) / self.actor.buffers["input_std"][:, None]
        kind = self.config.critic
        if self.vectorised:
            return [critic_pass(p, s, a, kind, stacked=True) for p in critics]
        return [self._each(lambda pi, si, ai: critic_pass(pi, si, ai, kind), p, s, a) for p in critics]

    def _mean(self, x: torch.Tensor) -> torch.Tensor:
        """Each member's mean over its batch (S, B) -> (S,)."""
        return x.mean(-1) if self.vectorised else torch.stack([row.mean() for row in x])

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions (S, ..., A) for every member's observations (S, ..., D)."""
        with torch.no_grad():
            return self._pi(self.actor.params(), torch.from_numpy(np.asarray(obs, np.float32))).numpy()

    # ------------------------------------------------------------------------- the trainer's Learner
    def actors(self, run: int) -> list[MCOTSK]:
        g = len(self.groups)
        return [m.actor for m in self.members[run * g : (run + 1) * g]]

    def explore(self, member: int, actions: np.ndarray) -> np.ndarray:
        return self.members[member].explore(actions)

    def distribution(self, member: int, obs: torch.Tensor) -> torch.distributions.Distribution:
        return self.members[member].distribution(obs)

    def observe(self, member: int, step: Step, robots: np.ndarray) -> None:
        self.members[member].observe(step, robots)

    def end_episodes(self, active: np.ndarray) -> list[dict[str, float]]:
        return [{"noise_std": m.noise_std} if a else {} for m, a in zip(self.members, active, strict=True)]

    def run_state_dict(self, run: int) -> dict:
        """Run ``run``'s members and DropRule stream, as a lone run's (checkpoints load in either)."""
        g = len(self.groups)
        generator = self.generators[run * g]
        return {"learners": [own_tensors(m.state_dict()) for m in self.members[run * g : (run + 1) * g]],
                "torch_rng": torch.get_rng_state() if generator is None else generator.get_state()}  # fmt: skip

    def load_run_state_dict(self, run: int, state: dict) -> None:
        g = len(self.groups)
        for member, s in zip(self.members[run * g : (run + 1) * g], state["learners"], strict=True):
            member.load_state_dict(s)
        generator = self.generators[run * g]
        torch.set_rng_state(state["torch_rng"]) if generator is None else generator.set_state(state["torch_rng"])
        self.bind()

    # --------------------------------------------------------------------------- one learning step
    def update(self, active: np.ndarray) -> list[dict[str, float]]:
        """``DDPG.update`` for every member where ``active`` (S,) holds (and its buffer is full enough):
        per member, its statistics or {}."""
        c, ms = self.config, self.members
        enough = max(c.learning_starts, c.batch_size)
        ready = np.array([a and m.buffer.count >= enough for a, m in zip(active, ms, strict=True)])
        if not ready.any():
            return [{} for _ in ms]
        buf = ms[0].buffer
        blank = tuple(torch.zeros(c.batch_size, *x.shape[1:]) for x in (buf.s, buf.a, buf.r, buf.s2, buf.term))
        batches, noise = [], np.zeros((len(ms), c.batch_size, buf.a.shape[1]), np.float32)
        for k, (m, r) in enumerate(zip(ms, ready, strict=True)):
            batches.append(m.buffer.sample(c.batch_size, m.rng) if r else blank)
            if c.target_noise > 0 and r:
                draw = m.rng.standard_normal(noise.shape[1:])
                noise[k] = np.clip(c.target_noise * draw, -c.target_noise_clip, c.target_noise_clip)
        s, a, r, s2, term = (torch.stack(x) for x in zip(*batches, strict=True))
        critics = [self.critics.params(f"{j}.") for j in range(self.n_critics)]
        with torch.no_grad():
            a2 = self._pi(self.actor_targ.params(), s2)
            if c.target_noise > 0:
                a2 = (a2 + torch.from_numpy(noise)).clamp(-1.0, 1.0)
            q_next = self._q([self.critics_targ.params(f"{j}.") for j in range(self.n_critics)], s2, a2)
            y = td_target(r, q_next[0] if len(q_next) == 1 else torch.minimum(*q_next), term, c.gamma)
        qs = self._q(critics, s, a)
        critic_loss = sum(self._mean((q - y) ** 2) for q in qs)  # (S,)
        q_mean = self._mean(qs[0])
        for k in np.flatnonzero(ready):
            if not torch.isfinite(critic_loss[k]):
                run = f" (member {k})" if len(ms) > 1 else ""
                raise FloatingPointError(f"DDPG diverged: the critic loss is not finite at learning step "
                                         f"{ms[k].learn_steps}{run}")  # fmt: skip
        (grad,) = torch.autograd.grad(critic_loss[torch.from_numpy(ready)].sum(), self.critics.flat)
        self.critic_opt.step(grad, ready)
        stats = [{"critic_loss": critic_loss[k].item(), "q": q_mean[k].item()} if ready[k] else {}
                 for k in range(len(ms))]  # fmt: skip
        steps = np.array([m.learn_steps for m in ms])
        policy = ready & (steps >= c.actor_delay) & (steps % c.policy_delay == 0)
        if policy.any():
            n_rules = ms[0].actor.config.n_rules
            drop_u = torch.stack([torch.rand((c.batch_size, n_rules), generator=g) if p else torch.ones(c.batch_size,
                                  n_rules) for g, p in zip(self.generators, policy, strict=True)])  # fmt: skip
            critic = self.critics.params("0.")  # after its step
            pi = self._pi(self.actor.params(), s, drop_u)
            with torch.no_grad():
                start = None if self.actor_start is None else self._pi(self.actor_start.params(), s)
            actor_loss = actor_objective(self._q([critic], s, pi)[0], pi, start, c.anchor, self._mean)
            (grad,) = torch.autograd.grad(actor_loss[torch.from_numpy(policy)].sum(), self.actor.flat)
            self.actor_opt.step(grad, policy)
        self._soft_update(self.critics_targ, self.critics, ready)
        self._soft_update(self.actor_targ, self.actor, policy)
        for m, step in zip(ms, ready, strict=True):
            m.learn_steps += int(step)
        return stats

    @torch.no_grad()
    def _soft_update(self, target: FlatNet, source: FlatNet, active: np.ndarray) -> None:
        """Eqs. 9-10 for the members in ``active``, with ``soft_update``'s arithmetic."""
        rho = self.config.rho
        new = target.flat.mul(rho).add(source.flat, alpha=1.0 - rho)
        target.flat.copy_(torch.where(torch.from_numpy(active)[:, None], new, target.flat))


def make_learner(actors: list[MCOTSK], search: SearchConfig, config: DDPGConfig, runs: list[TrainConfig],
                 vectorised: bool | None = None) -> StackedDDPG:  # fmt: skip
    """The trainer's DDPG ``Learner`` of S runs (registry entry ``"ddpg"``): per run, one ``DDPG`` per group of
    robots (every robot one group with ``sharing="shared"``, else one each), member j of run k seeded
    ``runs[k].seed + j``, and one DropRule generator per run seeded ``runs[k].seed``."""
    groups = robot_groups(search.n_robots, runs[0].sharing)
    g = len(groups)
    members, generators = [], []
    for actor, run in zip(actors, runs, strict=True):
        members += [DDPG(copy.deepcopy(actor).eval(), config, seed=run.seed + j) for j in range(g)]
        generators += [torch.Generator().manual_seed(run.seed)] * g
    return StackedDDPG(members, generators, len(runs) > 1 if vectorised is None else vectorised, groups)
