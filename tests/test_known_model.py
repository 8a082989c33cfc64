"""Known answers for the MCOTSK (mcofis/model.py), written to kill the mutants that survived the other tests
(scripts/mutation.py): the config's checks and their messages, the initialisations, DropRule's guard,
the input scaling, ``physical``, loading (legacy files and the error messages) and the optimiser groups."""

from __future__ import annotations

import re
from dataclasses import asdict

import numpy as np
import pytest
import torch
from scipy.cluster.vq import kmeans2

from mcofis.model import MCOTSK, MCOTSKConfig, save_actor
from odor_marl.world.actions import LEVY_BOUNDS


def _raises(message: str, **kw) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        MCOTSKConfig(**kw)


def _shape(n_inputs: int = 2, n_outputs: int = 3) -> dict:
    return {
        "n_inputs": n_inputs,
        "n_outputs": n_outputs,
        "input_names": tuple(f"x{m}" for m in range(n_inputs)),
        "output_bounds": ((0.0, 1.0),) * n_outputs,
        "output_names": tuple(f"y{p}" for p in range(n_outputs)),
    }


# ---------------------------------------------------------------------------------------------- config
def test_config_stores_tuples_of_floats():
    """Lists become tuples, bounds become floats, so equal configs compare equal whatever was passed."""
    cfg = MCOTSKConfig(output_bounds=[[1, 3], [0, 1], [0, 1]], output_names=["a", "b", "c"], input_names=["u", "v"])
    assert cfg.output_bounds == ((1.0, 3.0), (0.0, 1.0), (0.0, 1.0))
    assert all(type(v) is float for b in cfg.output_bounds for v in b)
    assert cfg.output_names == ("a", "b", "c") and cfg.input_names == ("u", "v")
    assert cfg == MCOTSKConfig(output_bounds=((1.0, 3.0), (0.0, 1.0), (0.0, 1.0)), output_names=("a", "b", "c"),
                               input_names=("u", "v"))  # fmt: skip


@pytest.mark.parametrize("field, high", [("n_inputs", 1000), ("n_rules", 100_000), ("n_outputs", 1000)])
def test_config_integer_ranges_are_1_to_high(field, high):
    """1 and ``high`` are accepted; 0 and high + 1 raise naming the field and the range [1, high]."""

    def kw(v):
        return {**(_shape(n_inputs=v) if field == "n_inputs" else _shape(n_outputs=v) if field == "n_outputs"
                   else {}), field: v}  # fmt: skip

    assert getattr(MCOTSKConfig(**kw(1)), field) == 1
    assert getattr(MCOTSKConfig(**kw(high)), field) == high
    _raises(f"{field} = 0 is outside the allowed range [1, {high}]", **kw(0))
    _raises(f"{field} = {high + 1} is outside the allowed range [1, {high}]", **kw(high + 1))


def test_config_choice_and_drop_rule_messages():
    """Unknown consequent / firing and drop_rule outside [0, 1) raise naming the field."""
    _raises("consequent = 'tsk' is not one of ['mcotsk', 'mimo']", consequent="tsk")
    _raises("firing = 'min' is not one of ['product', 'htsk']", firing="min")
    _raises("drop_rule = -0.1 is outside the allowed range [0.0, 1.0)", drop_rule=-0.1)
    _raises("drop_rule = 1.0 is outside the allowed range [0.0, 1.0)", drop_rule=1.0)
    assert MCOTSKConfig(drop_rule=0.0).drop_rule == 0.0


def test_config_length_and_bound_messages():
    """Too few output bounds (names right) or input names raise; each upper bound must exceed its lower one."""
    _raises("output_bounds and output_names need 3 entries (n_outputs)", output_bounds=LEVY_BOUNDS[:2])
    _raises("output_bounds and output_names need 3 entries (n_outputs)", output_names=("mu", "alpha"))
    _raises("input_names needs 2 entries (n_inputs)", input_names=("C_t",))
    _raises("output_bounds[1][1] = 1.0 is outside the allowed range (1.0, inf]",
            output_bounds=((1.02, 3.0), (1.0, 1.0), (0.0, 1.0)))  # fmt: skip
    _raises("output_bounds[2][1] = -1.0 is outside the allowed range (0.0, inf]",
            output_bounds=((1.02, 3.0), (0.0, 1.0), (0.0, -1.0)))  # fmt: skip


# ---------------------------------------------------------------------------------------- construction
def test_default_model_and_initial_weights():
    """MCOTSK() uses the default config; omega ~ N(0, 1 / n_rules), consequents ~ N(0, 0.1^2), buffers float32."""
    assert MCOTSK().config == MCOTSKConfig()
    torch.manual_seed(0)
    m = MCOTSK(MCOTSKConfig(n_rules=2000))
    assert m.omega.std().item() == pytest.approx(1 / np.sqrt(2000), rel=0.05)
    assert m.consequent.std().item() == pytest.approx(0.1, rel=0.05)
    assert m.consequent.mean().item() == pytest.approx(0.0, abs=0.01)
    assert m.out_low.dtype == torch.float32 and m.out_low.tolist() == pytest.approx([1.02, 0.0, 0.0])


def test_physical_is_the_affine_rescale_to_the_bounds():
    """physical = low + (tanh + 1) / 2 (high - low) per output, here with bounds (1.02, 3), (-2, 4), (0.5, 0.75)."""
    bounds = ((1.02, 3.0), (-2.0, 4.0), (0.5, 0.75))
    m = MCOTSK(MCOTSKConfig(output_bounds=bounds, drop_rule=0.0)).eval()
    x = torch.tensor([[0.3, -1.2], [4.0, 2.0]])
    low, high = torch.tensor(bounds).T
    torch.testing.assert_close(m.physical(x), low + 0.5 * (m(x) + 1) * (high - low))


# --------------------------------------------------------------------------------------------- DropRule
def test_no_drop_rule_draws_no_random_numbers():
    """With drop_rule = 0 a training-mode forward draws nothing from torch's generator."""
    m = MCOTSK(MCOTSKConfig(drop_rule=0.0)).train()
    torch.manual_seed(3)
    m(torch.randn(8, 2))
    after = torch.rand(4)
    torch.manual_seed(3)
    torch.randn(8, 2)
    torch.testing.assert_close(after, torch.rand(4))


@pytest.mark.parametrize("shape", [(400, 2), (20, 20, 2)])
def test_drop_rule_never_drops_every_rule_of_a_sample(shape):
    """Two rules dropped with p = 0.9 each: 81 % of the samples lose both and get both back, 18 % lose one;
    every output is finite, also for inputs with two batch axes."""
    torch.manual_seed(1)
    m = MCOTSK(MCOTSKConfig(n_rules=2, drop_rule=0.9, layer_norm=False, relu=False)).train()
    x = torch.randn(*shape)
    out = m(x)
    assert out.shape == (*shape[:-1], 3) and torch.isfinite(out).all()
    theta = m.firing(m.standardise(x))
    assert torch.isfinite(theta).all() and ((theta == 0).sum(-1) <= 1).all()
    assert ((theta == 0).sum(-1) == 1).float().mean().item() == pytest.approx(0.18, abs=0.06)


# --------------------------------------------------------------------------------------------- scaling
def test_fit_scaling_is_per_input_in_float64():
    """Per-column mean and std (floored at 1e-8), computed in float64 also for float32 data."""
    rng = np.random.default_rng(0)
    x = (rng.normal(size=(1000, 3)) * [3.0, 0.1, 0.0] + [1000.0, 5.0, 2.0]).astype(np.float32)
    m = MCOTSK(MCOTSKConfig(**_shape(n_inputs=3)))
    m.fit_scaling(x)
    x64 = x.astype(np.float64)
    np.testing.assert_array_equal(m.input_mean.numpy(), x64.mean(0).astype(np.float32))
    np.testing.assert_array_equal(m.input_std.numpy(), np.maximum(x64.std(0), 1e-8).astype(np.float32))
    assert m.input_std[2].item() == pytest.approx(1e-8) and m.input_std[1].item() == pytest.approx(0.1, rel=0.1)


def test_init_grid_resets_the_widths():
    """init_grid puts every width back to 1."""
    m = MCOTSK(MCOTSKConfig(n_rules=4))
    with torch.no_grad():
        m.widths.fill_(3.0)
    m.init_grid()
    assert (m.widths == 1.0).all()


def test_init_kmeans_is_k_means_plus_plus_on_standardised_inputs():
    """Three tight clusters in raw units: the centres are scipy's k-means++ (seed 0 by default) of the
    standardised inputs, i.e. (cluster - mean) / std; widths are reset to 1; float32 data give the same."""
    rng = np.random.default_rng(4)
    raw = np.repeat([[0.0, 0.0], [10.0, 100.0], [20.0, -100.0]], 50, axis=0) + rng.normal(0, 0.01, (150, 2))
    m = MCOTSK(MCOTSKConfig(n_rules=3))
    with torch.no_grad():
        m.widths.fill_(3.0)
    m.init_kmeans(raw)
    mean, std = raw.mean(0), raw.std(0)
    z = (raw - mean.astype(np.float32)) / std.astype(np.float32)
    expected, _ = kmeans2(z, 3, minit="++", seed=0)
    np.testing.assert_array_equal(m.centres.detach().numpy(), expected.astype(np.float32))
    found = sorted(map(tuple, np.round(m.centres.detach().numpy() * std + mean, 1)))
    assert found == [(0.0, 0.0), (10.0, 100.0), (20.0, -100.0)]
    assert (m.widths == 1.0).all()
    m32 = MCOTSK(MCOTSKConfig(n_rules=3))
    m32.init_kmeans(raw.astype(np.float32))
    m64 = MCOTSK(MCOTSKConfig(n_rules=3))
    m64.init_kmeans(raw.astype(np.float32).astype(np.float64))
    torch.testing.assert_close(m32.centres, m64.centres, rtol=0, atol=0)


# --------------------------------------------------------------------------------------------- loading
def test_load_reads_an_untagged_legacy_file(tmp_path):
    """A file of only {"config", "state_dict"} (written before the tags) loads as the same actor."""
    m = MCOTSK(MCOTSKConfig(n_rules=4)).eval()
    torch.save({"config": asdict(m.config), "state_dict": m.state_dict()}, tmp_path / "old.pt")
    back = MCOTSK.load(tmp_path / "old.pt")
    x = torch.randn(3, 2)
    assert back.config == m.config and torch.equal(back(x), m(x))


def test_load_error_messages(tmp_path):
    """A tagged file with a broken state dict names the first line of torch's error; NaN weights are refused."""
    m = MCOTSK(MCOTSKConfig(n_rules=4))
    state = m.state_dict()
    broken = {k: v for k, v in state.items() if k != "omega"}
    path = save_actor(tmp_path / "broken.pt", m.config, broken)
    with pytest.raises(ValueError, match="^" + re.escape(f"{path} holds no valid MCOTSK (Error(s) in loading "
                                                            "state_dict for MCOTSK:)") + "$"):  # fmt: skip
        MCOTSK.load(path)
    nan = {**state, "widths": torch.full_like(state["widths"], float("nan"))}
    path = save_actor(tmp_path / "nan.pt", m.config, nan)
    with pytest.raises(ValueError, match="^" + re.escape(f"{path} holds non-finite (NaN or inf) weights") + "$"):
        MCOTSK.load(path)


# ---------------------------------------------------------------------------------------------- groups
def test_parameter_groups():
    """Two groups: centres and widths without weight decay, the rest with ``weight_decay`` (default 0)."""
    m = MCOTSK()
    groups = m.parameter_groups()
    assert [sorted(g) for g in groups] == [["params", "weight_decay"], ["params", "weight_decay"]]
    assert [g["weight_decay"] for g in groups] == [0.0, 0.0]
    assert [g["weight_decay"] for g in m.parameter_groups(0.01)] == [0.0, 0.01]
    assert groups[0]["params"][0] is m.centres and groups[0]["params"][1] is m.widths
    assert len(groups[1]["params"]) == len(list(m.parameters())) - 2


def test_init_kmeans_default_seed_is_0_on_data_where_the_seed_matters():
    """Structureless data (uniform, 7 rules): k-means++ ends in a seed-dependent optimum, so the default seed
    (0) is visible: the centres are seed 0's and not seed 1's."""
    raw = np.random.default_rng(2).uniform(-1.0, 1.0, (400, 2))
    m = MCOTSK(MCOTSKConfig(n_rules=7))
    m.init_kmeans(raw)
    z = (raw - m.input_mean.numpy()) / m.input_std.numpy()
    seed0, _ = kmeans2(z, 7, minit="++", seed=0)
    seed1, _ = kmeans2(z, 7, minit="++", seed=1)
    assert not np.allclose(np.sort(seed0, axis=0), np.sort(seed1, axis=0), atol=1e-3)
    np.testing.assert_array_equal(m.centres.detach().numpy(), seed0.astype(np.float32))
