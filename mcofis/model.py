"""MCOTSK: the multi-continuous-output TSK fuzzy system of Chen et al. (2022), Eqs. 1-5, as an ``nn.Module``.

Layers, for M inputs, N rules, P outputs (inputs are first standardised with the stored ``input_mean``
and ``input_std``, so a saved model maps raw [C_t, dC_t] to actions):

1. fuzzification (Eq. 1): Gaussian memberships mu_{n,m}(x_m) = exp(-(x_m - c_{n,m})^2 / (2 a_{n,m}^2));
2. firing levels (Eq. 2): theta2_n = prod_m mu_{n,m}(x_m), computed as a sum of log-memberships;
3. normalisation (Eq. 3): theta3_n = theta2_n / sum_k theta2_k, i.e. a softmax of the log firing levels,
   so nothing underflows for inputs far from every centre;
4. consequents (Eq. 4): theta4_n = theta3_n * (b_{n,0} + sum_m b_{n,m} x_m);
5. outputs (Eq. 5): theta5_p = sum_n omega_{p,n} theta4_n;

then Tanh (outputs in [-1, 1], the env's action space) and, in ``physical``, the affine rescale to the
action bounds. Options, each off by a flag so that the plain Eqs. 1-5 model is one configuration:
``drop_rule`` (DropRule, Wu et al. 2019: whole rules dropped with probability p in training),
``layer_norm`` on the normalised firing levels and the ``relu`` the authors' code adds after it,
``firing="htsk"`` (mean instead of sum of log-memberships, Cui et al. 2021), and
``consequent="mimo"`` (the standard multi-output TSK: P polynomials per rule and no omega; an ablation).
"""

from __future__ import annotations

import copy
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from mcofis.config import MCOTSKConfig
from odor_marl.io import load_tensors, save_tensors

#: What actor files are tagged with, and their format version.
ACTOR_FILE, ACTOR_VERSION = "odor-marl MCOTSK actor", 1


def log_memberships(z: torch.Tensor, centres: torch.Tensor, widths: torch.Tensor) -> torch.Tensor:
    """Eq. 1 in the log domain: log mu_{n,m} (..., N, M) of standardised inputs z (..., M); centres and widths
    (N, M), or (S, 1, N, M) for S stacked actors."""
    return -((z[..., None, :] - centres) ** 2) / (2 * widths**2)


def firing_levels(logm: torch.Tensor, config: MCOTSKConfig, drop_u: torch.Tensor | None = None) -> torch.Tensor:
    """Eqs. 2-3: normalised firing levels theta3 (..., N) of log memberships (..., N, M); DropRule drops rule n of
    a sample where ``drop_u`` (..., N), uniform on [0, 1), is below ``drop_rule``, never every rule of a sample."""
    log_fire = logm.sum(-1) if config.firing == "product" else logm.mean(-1)  # Eq. 2 (HTSK: the mean)
    if drop_u is not None and config.drop_rule > 0:
        keep = drop_u >= config.drop_rule
        keep = keep | ~keep.any(-1, keepdim=True)
        log_fire = log_fire.masked_fill(~keep, float("-inf"))
    return torch.softmax(log_fire, dim=-1)  # Eq. 3


def mcotsk_pass(p: dict[str, torch.Tensor], x: torch.Tensor, config: MCOTSKConfig,
                drop_u: torch.Tensor | None = None, stacked: bool = False) -> torch.Tensor:  # fmt: skip
    """Eqs. 1-5 and Tanh: raw inputs x (..., M) -> actions (..., P) in [-1, 1], for the parameters and buffers
    ``p`` of one MCOTSK (by their module names), or with ``stacked`` of S actors at once: each tensor of ``p``
    (S, ...) and x (S, ..., M) -> (S, ..., P), the matrix products batched. DropRule where ``drop_u`` (..., N)
    is given. The one statement of the actor's arithmetic: ``MCOTSK.forward`` and the stacked learners call it."""
    lead = x.shape[:-1]
    if stacked:  # (S, B, M), and every parameter gets a broadcast dimension for the samples
        x = x.reshape(len(x), -1, x.shape[-1])
        p = {k: v[:, None] for k, v in p.items()}
        if drop_u is not None:
            drop_u = drop_u.reshape(*x.shape[:2], -1)
    z = (x - p["input_mean"]) / p["input_std"]
    theta3 = firing_levels(log_memberships(z, p["centres"], p["widths"]), config, drop_u)
    if config.layer_norm and stacked:  # unfused: per-actor weights (S, 1, N) do not fit the fused kernel
        theta3 = F.layer_norm(theta3, theta3.shape[-1:]) * p["norm.weight"] + p["norm.bias"]
    elif config.layer_norm:  # fused, as nn.LayerNorm (its backward rounds differently from the unfused one)
        theta3 = F.layer_norm(theta3, theta3.shape[-1:], p["norm.weight"], p["norm.bias"])
    if config.relu:
        theta3 = torch.relu(theta3)
    z1 = torch.cat([torch.ones_like(z[..., :1]), z], dim=-1)  # (1, x_1, ..., x_M)
    consequent = p["consequent"][:, 0] if stacked else p["consequent"]  # no broadcast dimension in products
    if config.consequent == "mcotsk":
        y = z1 @ consequent.mT  # (..., N): y_n (Eq. 4)
        out = (theta3 * y) @ (p["omega"][:, 0] if stacked else p["omega"]).mT  # (..., P) (Eq. 5)
    else:
        y = torch.einsum("sbm,snpm->sbnp" if stacked else "...m,npm->...np", z1, consequent)
        out = (theta3[..., None] * y).sum(-2)
    return torch.tanh(out).reshape(*lead, -1)


class MCOTSK(nn.Module):
    """The fuzzy actor. ``forward(x)``: raw inputs (..., M) -> actions (..., P) in [-1, 1]."""

    def __init__(self, config: MCOTSKConfig | None = None) -> None:
        super().__init__()
        self.config = config = config if config is not None else MCOTSKConfig()
        m, n, p = config.n_inputs, config.n_rules, config.n_outputs
        self.centres = nn.Parameter(torch.zeros(n, m))  # c_{n,m} (standardised units)
        self.widths = nn.Parameter(torch.ones(n, m))  # a_{n,m}
        if config.consequent == "mcotsk":
            self.consequent = nn.Parameter(torch.zeros(n, m + 1))  # b_{n,0}, b_{n,m}  (Eq. 4)
            self.omega = nn.Parameter(torch.randn(p, n) / np.sqrt(n))  # omega_{p,n}       (Eq. 5)
        else:
            self.consequent = nn.Parameter(torch.zeros(n, p, m + 1))
            self.register_parameter("omega", None)
        nn.init.normal_(self.consequent, std=0.1)
        self.norm = nn.LayerNorm(n) if config.layer_norm else None
        self.register_buffer("input_mean", torch.zeros(m))
        self.register_buffer("input_std", torch.ones(m))
        bounds = torch.tensor(config.output_bounds, dtype=torch.float32)
        self.register_buffer("out_low", bounds[:, 0])
        self.register_buffer("out_high", bounds[:, 1])

    # ------------------------------------------------------------------------------- the layers
    def standardise(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.input_mean) / self.input_std

    def log_memberships(self, z: torch.Tensor) -> torch.Tensor:
        """Eq. 1 in the log domain: (..., N, M) log mu_{n,m} of standardised inputs z (..., M)."""
        return log_memberships(z, self.centres, self.widths)

    def _drop_u(self, lead: torch.Size, drop_u: torch.Tensor | None) -> torch.Tensor | None:
        """DropRule's uniforms (*lead, N) in training, ``drop_u`` or drawn from torch's global generator; None in
        evaluation or without DropRule."""
        if not self.training or self.config.drop_rule == 0:
            return None
        return torch.rand(*lead, self.config.n_rules) if drop_u is None else drop_u

    def firing(self, z: torch.Tensor, drop_u: torch.Tensor | None = None) -> torch.Tensor:
        """Eqs. 2-3 (``firing_levels``) of standardised inputs z (..., M) -> theta3 (..., N), with DropRule in
        training (``_drop_u``)."""
        return firing_levels(self.log_memberships(z), self.config, self._drop_u(z.shape[:-1], drop_u))

    def forward(self, x: torch.Tensor, drop_u: torch.Tensor | None = None) -> torch.Tensor:
        """Raw inputs (..., M) -> actions (..., P) in [-1, 1]. In training, DropRule drops rule n of a sample
        where ``drop_u`` (..., N), uniform on [0, 1), is below ``drop_rule`` (drawn from torch's global generator
        when not given)."""
        params = {**dict(self.named_parameters()), **dict(self.named_buffers())}
        return mcotsk_pass(params, x, self.config, self._drop_u(x.shape[:-1], drop_u))

    def physical(self, x: torch.Tensor) -> torch.Tensor:
        """Actions rescaled from [-1, 1] to ``output_bounds`` (e.g. mu, alpha, beta)."""
        return self.out_low + 0.5 * (self(x) + 1) * (self.out_high - self.out_low)

    # ------------------------------------------------------------------------- initialisation
    def fit_scaling(self, inputs: np.ndarray) -> None:
        """Store the mean and std of the training inputs (N, M) as the input standardisation."""
        inputs = np.asarray(inputs, dtype=np.float64)
        self.input_mean.copy_(torch.as_tensor(inputs.mean(0), dtype=torch.float32))
        self.input_std.copy_(torch.as_tensor(np.maximum(inputs.std(0), 1e-8), dtype=torch.float32))

    def init_kmeans(self, inputs: np.ndarray, seed: int = 0) -> None:
        """The paper's initialisation: scaling from the data, centres by k-means (scipy), widths 1."""
        from scipy.cluster.vq import kmeans2

        self.fit_scaling(inputs)
        z = (np.asarray(inputs, np.float64) - self.input_mean.numpy()) / self.input_std.numpy()
        distinct = len(np.unique(z, axis=0))
        if self.config.n_rules > distinct:  # k-means would leave rules without data (and take minutes to say so)
            raise ValueError(f"n_rules = {self.config.n_rules} is more than the {distinct} distinct inputs of the "
                             "training data can place: fewer rules or more data")  # fmt: skip
        centres, _ = kmeans2(z, self.config.n_rules, minit="++", seed=seed)
        with torch.no_grad():
            self.centres.copy_(torch.as_tensor(centres, dtype=torch.float32))
            self.widths.fill_(1.0)

    def init_grid(self, bounds: tuple[tuple[float, float], ...] = ((0.0, 20.0), (-20.0, 20.0))) -> None:
        """The authors' RL-only initialisation: centres evenly spread over the state bounds (raw units),
        inputs scaled so the bounds map to [-1, 1], widths 1."""
        b = np.asarray(bounds, dtype=np.float64)
        with torch.no_grad():
            self.input_mean.copy_(torch.as_tensor(b.mean(1), dtype=torch.float32))
            self.input_std.copy_(torch.as_tensor((b[:, 1] - b[:, 0]) / 2, dtype=torch.float32))
            grid = np.linspace(-1.0, 1.0, self.config.n_rules)
            self.centres.copy_(torch.as_tensor(np.repeat(grid[:, None], self.config.n_inputs, 1), dtype=torch.float32))
            self.widths.fill_(1.0)

    # ---------------------------------------------------------------------------- save / load
    def save(self, path: str | Path) -> Path:
        """Weights and config in one file (atomically)."""
        return save_actor(path, self.config, self.state_dict())

    @classmethod
    def load(cls, path: str | Path, config: MCOTSKConfig | None = None) -> MCOTSK:
        """Load a saved actor (in eval mode) as data only: no code in the file runs. A file that is not an
        actor, of another shape than ``config`` (when given), or with non-finite weights raises ``ValueError``."""
        data = load_tensors(path, ACTOR_FILE, ACTOR_VERSION, legacy=("config", "state_dict"))
        try:
            saved = MCOTSKConfig(**data["config"])
            model = cls(saved)
            model.load_state_dict(data["state_dict"])
        except (KeyError, TypeError, RuntimeError) as err:
            raise ValueError(f"{path} holds no valid MCOTSK ({str(err).splitlines()[0]})") from None
        if config is not None and config != saved:
            raise ValueError(f"{path} holds an MCOTSK with config {saved}, not the requested {config}")
        if not all(torch.isfinite(t).all() for t in model.state_dict().values()):
            raise ValueError(f"{path} holds non-finite (NaN or inf) weights")
        return model.eval()

    def parameter_groups(self, weight_decay: float = 0.0) -> list[dict]:
        """Optimiser groups: no weight decay on the membership centres and widths."""
        mf = [self.centres, self.widths]
        rest = [p for p in self.parameters() if all(p is not q for q in mf)]
        return [{"params": mf, "weight_decay": 0.0}, {"params": rest, "weight_decay": weight_decay}]


def save_actor(path: str | Path, config: MCOTSKConfig, state_dict: dict) -> Path:
    """Write an actor file (what ``MCOTSK.load`` reads) from a config and weights, atomically, without
    building a model (so no random number is drawn). A tensor on storage that holds more than this actor's tensors
    on it is written as a copy: a trainer's actors are views into storage that all its runs share
    (``mcofis.algorithms.stacking``), which would go in whole."""
    mine: dict[int, int] = {}
    for tensor in state_dict.values():
        key = tensor.untyped_storage().data_ptr()
        mine[key] = mine.get(key, 0) + tensor.numel() * tensor.element_size()
    own = copy.copy(state_dict)  # the same mapping type, with a state dict's metadata
    for name, tensor in own.items():
        if tensor.untyped_storage().nbytes() > mine[tensor.untyped_storage().data_ptr()]:
            own[name] = tensor.detach().clone()
    return save_tensors(path, ACTOR_FILE, ACTOR_VERSION, {"config": asdict(config), "state_dict": own})
