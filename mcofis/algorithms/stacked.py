"""Many DDPG learners trained as one: their networks stacked along a leading run dimension, every learning step
one batched pass for all of them.

Each member is a whole ``DDPG`` (``mcofis.algorithms.ddpg``): its own actor, critics, targets, replay buffer,
numpy generator (exploration noise, replay batches, target noise) and learning-step counter, plus a torch
generator for its actor's DropRule. Only the storage is shared: each network's parameters of all S members
are one flat (S, n) tensor, each Adam moment another, and the members' modules and optimiser states are views
into them. So ``members[k]`` acts, snapshots and checkpoints exactly as a lone ``DDPG`` (its ``state_dict`` is
a lone learner's), while ``update`` costs one pass for all.

``update(active)`` takes a learning step (Eqs. 7-10, as ``DDPG.update``) for the members in ``active`` and
leaves the others untouched, their Adam steps included (a masked Adam, the same arithmetic as torch's): a run
whose episode has ended waits without learning, so every member takes the same sequence of steps as its
lone run.

The batched pass (``stacked_mcotsk``, ``stacked_critic``) is the modules' arithmetic with a run dimension in
front: batched matrix products and an unfused layer norm. ``torch.func.vmap`` over the modules was tried
first: its per-operation overhead on these tiny networks (one actor pass at S = 5: 0.34 ms against 0.06 ms
for one lone pass) ate most of what the stack exists to save.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.func import functional_call

from mcofis.algorithms.ddpg import DDPG, td_target
from mcofis.model import MCOTSKConfig


class FlatNet:
    """One network of S members as a flat (S, n) float32 tensor; the members' parameters become views of its
    rows. ``params()``: the parameters by name, (S, ...) views of the flat tensor (autograd reaches it)."""

    def __init__(self, modules: list[nn.Module]) -> None:
        self.names = [name for name, _ in modules[0].named_parameters()]
        self.shapes = [p.shape for p in modules[0].parameters()]
        self.sizes = [p.numel() for p in modules[0].parameters()]
        self.flat = torch.stack([torch.cat([p.detach().reshape(-1) for p in m.parameters()]) for m in modules])
        for k, module in enumerate(modules):
            for p, view in zip(module.parameters(), self.split(self.flat.detach()[k]), strict=True):
                p.data = view
        self.buffers = {name: torch.stack([dict(m.named_buffers())[name] for m in modules])
                        for name, _ in modules[0].named_buffers()}  # fmt: skip

    def split(self, row: torch.Tensor) -> list[torch.Tensor]:
        """A flat (..., n) tensor as the parameters' shapes (views)."""
        lead = row.shape[:-1]
        return [t.view(*lead, *shape) for t, shape in zip(row.split(self.sizes, -1), self.shapes, strict=True)]

    def params(self, prefix: str = "") -> dict[str, torch.Tensor]:
        """Parameters and buffers by name (those under ``prefix``, with it stripped)."""
        named = {**dict(zip(self.names, self.split(self.flat), strict=True)), **self.buffers}
        return {name[len(prefix):]: t for name, t in named.items() if name.startswith(prefix)}


def stacked_mcotsk(p: dict[str, torch.Tensor], x: torch.Tensor, config: MCOTSKConfig,
                   drop_u: torch.Tensor | None = None) -> torch.Tensor:  # fmt: skip
    """``MCOTSK.forward`` (Eqs. 1-5, Tanh) of S actors at once: parameters ``p`` (S, ...), raw inputs x (S, ...,
    M) -> actions (S, ..., P); DropRule where ``drop_u`` (S, ..., N) is given. The same operations as the
    module with a run dimension in front (matrix products become batched ones)."""
    lead, m = x.shape[:-1], x.shape[-1]
    x = x.reshape(len(x), -1, m)  # (S, B, M)
    z = (x - p["input_mean"][:, None]) / p["input_std"][:, None]
    logm = -((z[:, :, None, :] - p["centres"][:, None]) ** 2) / (2 * p["widths"][:, None] ** 2)  # Eq. 1
    log_fire = logm.sum(-1) if config.firing == "product" else logm.mean(-1)  # Eq. 2
    if drop_u is not None and config.drop_rule > 0:
        keep = drop_u.reshape(log_fire.shape) >= config.drop_rule
        keep = keep | ~keep.any(-1, keepdim=True)
        log_fire = log_fire.masked_fill(~keep, float("-inf"))
    theta3 = torch.softmax(log_fire, dim=-1)  # Eq. 3
    if config.layer_norm:
        theta3 = F.layer_norm(theta3, theta3.shape[-1:]) * p["norm.weight"][:, None] + p["norm.bias"][:, None]
    if config.relu:
        theta3 = torch.relu(theta3)
    z1 = torch.cat([torch.ones_like(z[..., :1]), z], dim=-1)
    if config.consequent == "mcotsk":
        out = (theta3 * (z1 @ p["consequent"].mT)) @ p["omega"].mT  # Eqs. 4-5
    else:
        out = (theta3[..., None] * torch.einsum("sbm,snpm->sbnp", z1, p["consequent"])).sum(-2)
    return torch.tanh(out).reshape(*lead, -1)


def stacked_critic(p: dict[str, torch.Tensor], s: torch.Tensor, a: torch.Tensor, kind: str) -> torch.Tensor:
    """``Critic.forward`` of S critics at once: parameters ``p`` (S, ...), s (S, B, M), a (S, B, P) -> q (S, B)."""

    def linear(x: torch.Tensor, name: str) -> torch.Tensor:
        return torch.baddbmm(p[f"{name}.bias"][:, None], x, p[f"{name}.weight"].mT)

    if kind == "authors":
        return linear(torch.relu(linear(s, "state") + linear(a, "action")), "out")[..., 0]
    h = torch.relu(linear(torch.cat([s, a], dim=-1), "net.0"))
    return linear(torch.relu(linear(h, "net.2")), "net.4")[..., 0]


class MaskedAdam:
    """Adam (Kingma & Ba 2015) on a ``FlatNet``, stepping only the members in ``active``; each member's moments
    and step count are views in its own ``torch.optim.Adam``/``AdamW`` state, so that optimiser's
    ``state_dict`` is what a lone run saves. The arithmetic is torch's single-tensor Adam, element for element
    (no weight decay, no amsgrad: what ``DDPG`` uses)."""

    def __init__(self, net: FlatNet, owners: list[nn.Module], optimisers: list[torch.optim.Optimizer],
                 lr: float) -> None:  # fmt: skip
        for opt in optimisers:
            for group in opt.param_groups:
                if group["weight_decay"] or group["amsgrad"] or group["maximize"]:
                    raise ValueError("stacked DDPG runs need Adam without weight decay, amsgrad or maximize")
        self.net, self.lr = net, lr
        self.beta1, self.beta2 = optimisers[0].defaults["betas"]
        self.eps = optimisers[0].defaults["eps"]
        s = len(optimisers)
        self.exp_avg = torch.zeros_like(net.flat, requires_grad=False)
        self.exp_avg_sq = torch.zeros_like(net.flat, requires_grad=False)
        self.steps = torch.zeros(s)
        for k, opt in enumerate(optimisers):
            params = [p for group in opt.param_groups for p in group["params"]]
            old = [opt.state.get(p, {}) for p in params]
            if old[0]:
                self.steps[k] = float(old[0]["step"])
            moments = zip(net.split(self.exp_avg[k]), net.split(self.exp_avg_sq[k]), strict=True)
            views = dict(zip(map(id, owners[k].parameters()), moments, strict=True))
            for p, state in zip(params, old, strict=True):
                m, v = views[id(p)]
                if state:
                    m.copy_(state["exp_avg"])
                    v.copy_(state["exp_avg_sq"])
                opt.state[p] = {"step": self.steps[k], "exp_avg": m, "exp_avg_sq": v}

    @torch.no_grad()
    def step(self, grad: torch.Tensor, active: np.ndarray) -> None:
        """One Adam step with ``grad`` (S, n) for the members where ``active`` (S,) is true."""
        self.steps[torch.from_numpy(active)] += 1
        b1, b2 = self.beta1, self.beta2
        steps = [max(float(t), 1.0) for t in self.steps]
        step_size = torch.tensor([-self.lr / (1 - b1**t) for t in steps], dtype=torch.float32)[:, None]
        bc2_sqrt = torch.tensor([(1 - b2**t) ** 0.5 for t in steps], dtype=torch.float32)[:, None]
        m = self.exp_avg.lerp(grad, 1 - b1)
        v = self.exp_avg_sq.mul(b2).addcmul(grad, grad, value=1 - b2)
        denom = (v.sqrt() / bc2_sqrt).add(self.eps)
        p = self.net.flat + step_size * m / denom
        mask = torch.from_numpy(active)[:, None]
        self.exp_avg.copy_(torch.where(mask, m, self.exp_avg))
        self.exp_avg_sq.copy_(torch.where(mask, v, self.exp_avg_sq))
        self.net.flat.copy_(torch.where(mask, p, self.net.flat))


class StackedDDPG:
    """S ``DDPG`` members (one config, networks of one shape) updated together. ``generators``: one torch
    generator per member for DropRule (members of one run may share one, drawn from in member order).

    ``vectorised`` (default: S > 1): the networks of all members in one batched pass (``stacked_mcotsk``,
    ``stacked_critic``), whose matrix products and layer norm round differently from the modules' (~1e-7),
    the same for any S and any companions; off, each member's networks are called as its modules, one after
    another, and each member is its lone ``DDPG`` bit for bit."""

    def __init__(self, members: list[DDPG], generators: list[torch.Generator], vectorised: bool | None = None) -> None:
        self.members, self.generators = members, generators
        self.config = c = members[0].config
        if any(m.config != c for m in members):
            raise ValueError("stacked DDPG runs need one DDPG config")
        self.n_critics = len(members[0].critics)
        self.vectorised = len(members) > 1 if vectorised is None else vectorised
        self.actor_config = members[0].actor.config
        self.actor_base = copy.deepcopy(members[0].actor).to("meta")
        self.critic_base = copy.deepcopy(members[0].critics[0]).to("meta")
        self.bind()

    def bind(self) -> None:
        """(Re)build the stacked storage from the members' current networks and optimiser states (after a
        ``load_state_dict`` of any member)."""
        ms = self.members
        self.actor = FlatNet([m.actor for m in ms])
        self.critics = FlatNet([m.critics for m in ms])
        self.actor_targ = FlatNet([m.actor_targ for m in ms])
        self.critics_targ = FlatNet([m.critics_targ for m in ms])
        for net in (self.actor_targ, self.critics_targ):
            net.flat.requires_grad_(False)
        self.actor.flat.requires_grad_(True)
        self.critics.flat.requires_grad_(True)
        c = self.config
        self.actor_opt = MaskedAdam(self.actor, [m.actor for m in ms], [m.actor_opt for m in ms], c.actor_lr)
        self.critic_opt = MaskedAdam(self.critics, [m.critics for m in ms], [m.critic_opt for m in ms], c.critic_lr)

    # ------------------------------------------------------------------------------ the networks
    def _pi(self, p: dict[str, torch.Tensor], x: torch.Tensor, drop_u: torch.Tensor | None = None) -> torch.Tensor:
        """Every member's actor on its inputs x (S, ..., M) -> (S, ..., P), DropRule where ``drop_u``."""
        if self.vectorised:
            return stacked_mcotsk(p, x, self.actor_config, drop_u)
        self.actor_base.train(drop_u is not None)
        return torch.stack([functional_call(self.actor_base, {k: v[i] for k, v in p.items()},
                                            (x[i],) if drop_u is None else (x[i], drop_u[i])) for i in range(len(x))])

    def _q(self, critics: list[dict], s: torch.Tensor, a: torch.Tensor) -> list[torch.Tensor]:
        """Every member's critics q(s, a) (S, B), as ``DDPG.q`` (the state standardised first with
        ``critic_input="standardised"``)."""
        if self.config.critic_input == "standardised":
            s = (s - self.actor.buffers["input_mean"][:, None]) / self.actor.buffers["input_std"][:, None]
        if self.vectorised:
            return [stacked_critic(p, s, a, self.config.critic) for p in critics]
        return [torch.stack([functional_call(self.critic_base, {k: v[i] for k, v in p.items()}, (s[i], a[i]))
                             for i in range(len(s))]) for p in critics]  # fmt: skip

    def _mean(self, x: torch.Tensor) -> torch.Tensor:
        """Each member's mean over its batch (S, B) -> (S,)."""
        return x.mean(-1) if self.vectorised else torch.stack([row.mean() for row in x])

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions (S, ..., A) for every member's observations (S, ..., D)."""
        with torch.no_grad():
            return self._pi(self.actor.params(), torch.from_numpy(np.asarray(obs, np.float32))).numpy()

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
                raise FloatingPointError(f"DDPG diverged: the critic loss of run {k} is not finite at learning "
                                         f"step {ms[k].learn_steps}")  # fmt: skip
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
            actor_loss = -self._mean(self._q([critic], s, self._pi(self.actor.params(), s, drop_u))[0])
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
