"""Many networks of one shape trained as one: their parameters stacked along a leading run dimension.

``FlatNet``: each network's parameters of S members as one flat (S, n) tensor, the members' modules views into
its rows, so that each member acts, snapshots and checkpoints as a lone module while a batched pass reads all
of them at once. ``MaskedAdam``: Adam on such a tensor that steps only the members that are active (a run
whose episode has ended waits without learning), its moments views in each member's own optimiser state.
The stacked learners (``mcofis.algorithms.ddpg.StackedDDPG``) are built from these two pieces; ``own_tensors``
copies a member's state out of the shared storage.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn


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


class MaskedAdam:
    """Adam (Kingma & Ba 2015) on a ``FlatNet``, stepping only the members in ``active``; each member's moments
    and step count are views in its own ``torch.optim.Adam``/``AdamW`` state, so that optimiser's
    ``state_dict`` is what a lone run saves. The arithmetic is torch's single-tensor Adam, element for element
    (no weight decay, no amsgrad: what ``DDPG`` uses)."""

    def __init__(self, net: FlatNet, owners: list[nn.Module], optimisers: list[torch.optim.Optimizer]) -> None:
        for opt in optimisers:
            for group in opt.param_groups:
                if group["weight_decay"] or group["amsgrad"] or group["maximize"]:
                    raise ValueError("stacked DDPG runs need Adam without weight decay, amsgrad or maximize")
        self.net, self.lr = net, optimisers[0].param_groups[0]["lr"]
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


def own_tensors(tree):
    """A copy of a nested state whose tensors own their memory: stacked members' tensors are views into storage
    that all members share, which ``torch.save`` and ``deepcopy`` would take whole."""
    if isinstance(tree, dict):
        return type(tree)((k, own_tensors(v)) for k, v in tree.items())
    if isinstance(tree, list | tuple):
        return type(tree)(own_tensors(v) for v in tree)
    return tree.clone() if isinstance(tree, torch.Tensor) else copy.deepcopy(tree)
