"""MCOTSK (Eqs. 1-5) against hand computations, its options, recovery, save/load and the rule printout."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from experiments.figures import plot_memberships
from mcofis.model import MCOTSK, MCOTSKConfig
from mcofis.rules import format_rules, rule_table
from mcofis.supervised import SupervisedConfig, error, train_supervised

PLAIN = dict(drop_rule=0.0, layer_norm=False, relu=False)


def _plain(n_inputs=2, n_rules=2, n_outputs=3, **kw) -> MCOTSK:
    bounds = tuple((0.0, 1.0) for _ in range(n_outputs))
    names = tuple(f"y{p}" for p in range(n_outputs))
    inputs = tuple(f"x{m}" for m in range(n_inputs))
    cfg = MCOTSKConfig(n_inputs=n_inputs, n_rules=n_rules, n_outputs=n_outputs, output_bounds=bounds,
                       output_names=names, input_names=inputs, **{**PLAIN, **kw})  # fmt: skip
    return MCOTSK(cfg).eval()


def test_forward_equals_a_hand_computation():
    m = _plain()
    c = np.array([[0.0, 1.0], [2.0, -1.0]])
    a = np.array([[1.0, 0.5], [2.0, 1.5]])
    b = np.array([[0.1, 0.2, -0.3], [-0.4, 0.5, 0.6]])  # b_{n,0}, b_{n,1}, b_{n,2}
    w = np.array([[1.0, -1.0], [0.5, 0.5], [-0.2, 0.3]])  # omega_{p,n}
    with torch.no_grad():
        m.centres.copy_(torch.tensor(c))
        m.widths.copy_(torch.tensor(a))
        m.consequent.copy_(torch.tensor(b))
        m.omega.copy_(torch.tensor(w))
    x = np.array([0.7, 0.2])
    mu = np.exp(-((x - c) ** 2) / (2 * a**2))  # Eq. 1
    theta2 = mu.prod(axis=1)  # Eq. 2
    theta3 = theta2 / theta2.sum()  # Eq. 3
    theta4 = theta3 * (b[:, 0] + b[:, 1:] @ x)  # Eq. 4
    theta5 = w @ theta4  # Eq. 5
    got = m(torch.tensor(x, dtype=torch.float32)).detach().numpy()
    np.testing.assert_allclose(got, np.tanh(theta5), rtol=1e-5)
    np.testing.assert_allclose(m.physical(torch.tensor(x, dtype=torch.float32)).detach().numpy(),
                               0.5 * (np.tanh(theta5) + 1), rtol=1e-5)  # fmt: skip


def test_log_domain_firing_equals_the_product_and_never_underflows():
    m = _plain(n_rules=5)
    torch.manual_seed(0)
    with torch.no_grad():
        m.centres.normal_()
        m.widths.uniform_(0.5, 2.0)
    z = torch.randn(64, 2)
    with torch.no_grad():
        direct = torch.exp(m.log_memberships(z)).prod(-1)
        np.testing.assert_allclose(m.firing(z).numpy(), (direct / direct.sum(-1, keepdim=True)).numpy(), rtol=1e-5)
    far = torch.tensor([[1e6, -1e6], [-1e6, 1e6], [1e6, 1e6]], requires_grad=True)
    assert (torch.exp(m.log_memberships(far.detach())).prod(-1) == 0).all()  # the product would give 0 / 0
    out = m(far)
    out.sum().backward()
    assert torch.isfinite(out).all() and torch.isfinite(far.grad).all()
    assert all(torch.isfinite(p.grad).all() for p in m.parameters() if p.grad is not None)


def test_drop_rule_only_in_training_and_at_its_rate():
    m = MCOTSK(MCOTSKConfig(drop_rule=0.2))
    z = torch.zeros(20000, 2)
    m.train()
    with torch.no_grad():
        dropped = (m.firing(z) == 0).float().mean().item()
    assert abs(dropped - 0.2) < 0.01  # whole rules, at rate p (all-dropped samples keep all: ~1e-7)
    m.eval()
    assert (m.firing(z) > 0).all()
    a, b = m(z[:5]), m(z[:5])
    assert torch.equal(a, b)


def test_layer_norm_and_relu_options():
    torch.manual_seed(1)
    x = torch.randn(32, 2)
    plain = MCOTSK(MCOTSKConfig(**PLAIN)).eval()
    with torch.no_grad():
        plain.centres.normal_()
    ln = MCOTSK(MCOTSKConfig(drop_rule=0.0, layer_norm=True, relu=False)).eval()
    both = MCOTSK(MCOTSKConfig(drop_rule=0.0, layer_norm=True, relu=True)).eval()
    ln.load_state_dict(plain.state_dict(), strict=False)
    both.load_state_dict(ln.state_dict())
    with torch.no_grad():
        theta3 = plain.firing(plain.standardise(x))
        normed = ln.norm(theta3)
    np.testing.assert_allclose(normed.mean(-1).detach().numpy(), 0.0, atol=1e-5)  # LayerNorm over the rules
    assert (normed < 0).any()  # so the ReLU has something to cut
    assert not torch.allclose(plain(x), ln(x)) and not torch.allclose(ln(x), both(x))


def test_mimo_consequent_shape_and_plain_config():
    m = MCOTSK(MCOTSKConfig(consequent="mimo", **PLAIN))
    assert m.omega is None and m.consequent.shape == (10, 3, 3)
    assert m(torch.randn(7, 4, 2)).shape == (7, 4, 3)  # any batch shape
    with pytest.raises(ValueError, match="consequent"):
        MCOTSKConfig(consequent="tsk")
    with pytest.raises(ValueError, match="drop_rule"):
        MCOTSKConfig(drop_rule=1.0)


@pytest.mark.slow
def test_recovers_a_known_mcotsk_from_its_data():
    torch.manual_seed(3)
    truth = _plain(n_rules=4, n_outputs=2)
    with torch.no_grad():
        truth.centres.copy_(torch.tensor([[-1.5, -1.0], [1.5, -1.0], [-1.0, 1.5], [1.0, 1.0]]))
        truth.consequent.normal_(std=0.8)
        truth.omega.normal_()
    x = np.random.default_rng(0).uniform(-2.5, 2.5, (3000, 2)).astype(np.float32)
    with torch.no_grad():
        y = truth(torch.from_numpy(x)).numpy()
    student_cfg = truth.config
    model, history = train_supervised(x, y, student_cfg, SupervisedConfig(lr=0.01, patience=30, max_epochs=400))
    best = min(history["validation"])
    assert best < 0.02 * y.var(axis=0).mean(), (best, y.var(axis=0).mean())


def test_save_load_round_trip_and_shape_check(tmp_path):
    m = MCOTSK(MCOTSKConfig(n_rules=6))
    m.init_grid()
    path = m.save(tmp_path / "actor.pt")
    back = MCOTSK.load(path)
    x = torch.randn(5, 2)
    assert not back.training and torch.equal(back(x), m.eval()(x)) and back.config == m.config
    with pytest.raises(ValueError, match="n_rules=6"):
        MCOTSK.load(path, MCOTSKConfig(n_rules=10))


def test_grid_initialisation_spans_the_state_bounds():
    m = MCOTSK(MCOTSKConfig(n_rules=5))
    m.init_grid(((0.0, 20.0), (-20.0, 20.0)))
    raw = m.centres.detach().numpy() * m.input_std.numpy() + m.input_mean.numpy()
    np.testing.assert_allclose(raw[:, 0], [0, 5, 10, 15, 20], atol=1e-5)
    np.testing.assert_allclose(raw[:, 1], [-20, -10, 0, 10, 20], atol=1e-5)


def test_rule_printout_is_in_physical_units(tmp_path):
    m = MCOTSK(MCOTSKConfig(**PLAIN)).eval()
    data = np.random.default_rng(0).normal([2.0, 0.0], [3.0, 5.0], (500, 2))
    m.init_kmeans(data, seed=0)
    table = rule_table(m)
    x = np.array([3.0, -2.0])
    # The consequent rewritten in raw units gives the model's own y_n.
    z = m.standardise(torch.tensor(x, dtype=torch.float32))
    internal = (torch.cat([torch.ones(1), z]) @ m.consequent.T).detach().numpy()
    raw = [r["consequent"]["const"] + r["consequent"]["C_t"] * x[0] + r["consequent"]["dC_t"] * x[1] for r in table]
    np.testing.assert_allclose(raw, internal, rtol=1e-4, atol=1e-5)
    m.train()
    text = format_rules(m)
    assert text == format_rules(m) and m.training  # DropRule off while reading, mode restored
    assert text.count("IF C_t is about") == 10 and "weights mu" in text
    assert plot_memberships(m, tmp_path / "mf.png").stat().st_size > 1000


@pytest.mark.slow
def test_behaviour_cloning_the_real_teacher():
    """BC on teacher data: validation MSE far below a constant predictor, and a Monte Carlo success rate on
    paper_test within a few points of the teacher's (same trials)."""
    from baselines import FuzzyLevyTaxis
    from mcofis.controller import ActorController
    from odor_marl import make_config
    from odor_marl.evaluation.datasets import collect_pairs
    from odor_marl.evaluation.monte_carlo import evaluate

    pairs = collect_pairs(FuzzyLevyTaxis(), make_config("paper"), trials=50, seed=0)
    actor, history = train_supervised(pairs["state"], pairs["action"])
    constant = ((pairs["action"] - pairs["action"].mean(0)) ** 2).mean()
    assert min(history["validation"]) < 0.2 * constant
    results, _ = evaluate({"teacher": FuzzyLevyTaxis(), "clone": ActorController(actor)}, "paper_test", trials=200,
                          seed=0, progress=False)  # fmt: skip
    assert abs(results["clone"]["success_rate"] - results["teacher"]["success_rate"]) <= 0.06


def test_bc_and_rules_commands(tmp_path, capsys):
    from baselines import FuzzyLevyTaxis
    from experiments.cli import main
    from odor_marl import make_config
    from odor_marl.evaluation.datasets import collect_pairs, save_pairs

    cfg = make_config("paper")
    data = save_pairs(tmp_path / "teacher", collect_pairs(FuzzyLevyTaxis(), cfg, trials=10, seed=1), cfg)
    assert main(["bc", "--data", str(data), "--out", str(tmp_path / "bc"), "--rules", "6"]) == 0
    assert "best validation MSE" in capsys.readouterr().out
    lines = (tmp_path / "bc" / "loss.csv").read_text().splitlines()
    assert lines[0] == "epoch,train_mse,validation_mse" and len(lines) > 41  # at least patience + 1 epochs
    assert (tmp_path / "bc" / "fig3_loss.png").stat().st_size > 1000
    assert MCOTSK.load(tmp_path / "bc" / "actor.pt").config.n_rules == 6
    assert main(["rules", str(tmp_path / "bc" / "actor.pt"), "--plot", str(tmp_path / "mf.png")]) == 0
    out = capsys.readouterr().out
    assert out.count("IF C_t is about") == 6 and (tmp_path / "mf.png").exists()


def test_supervised_training_is_seeded():
    x = np.random.default_rng(0).normal(size=(300, 2)).astype(np.float32)
    y = np.tanh(x @ np.array([[0.5, -0.2, 0.1], [0.3, 0.4, -0.6]], np.float32))
    cfg = SupervisedConfig(patience=5, max_epochs=30, seed=4)
    a, ha = train_supervised(x, y, config=cfg)
    b, hb = train_supervised(x, y, config=cfg)
    c, hc = train_supervised(x, y, config=SupervisedConfig(patience=5, max_epochs=30, seed=5))
    assert ha["validation"] == hb["validation"] and ha["validation"] != hc["validation"]
    assert all(torch.equal(p, q) for p, q in zip(a.state_dict().values(), b.state_dict().values(), strict=True))


def _belief_actor() -> MCOTSK:
    """One rule on (C_t, the belief's nine numbers, t_since), direct actions: y = belief_left + 10 C_t, turn
    = pi tanh(0.1 y) rad, step = 0.5 m (omega_step = 0)."""
    from odor_marl.world.belief import BELIEF_FEATURES

    names = ("C_t", *BELIEF_FEATURES, "t_since")
    cfg = MCOTSKConfig(n_inputs=len(names), n_rules=1, n_outputs=2, output_bounds=((-np.pi, np.pi), (0.0, 1.0)),
                       output_names=("turn", "step"), input_names=names, action_model="direct", **PLAIN)  # fmt: skip
    m = MCOTSK(cfg).eval()
    with torch.no_grad():
        m.consequent.zero_()
        m.consequent[0, 1 + names.index("belief_left")] = 1.0
        m.consequent[0, 1 + names.index("C_t")] = 10.0
        m.omega.copy_(torch.tensor([[0.1], [0.0]]))
    return m


def test_belief_response_reads_the_actor_on_hand_made_beliefs(tmp_path, capsys):
    """The hand-worked actor on a belief 5 m to its left: pi tanh(0.5) = 83.2 deg with no reading, pi tanh(0.8) =
    119.5 deg with a hit of 0.3; to its right -83.2 deg and pi tanh(-0.2) = -35.5 deg; a step of 0.5 m throughout.
    Through the command: a hint without --task, the situations with it."""
    from experiments.cli import main
    from mcofis.rules import belief_response
    from odor_marl.world.belief import BELIEF_FEATURES

    left, right = np.zeros(len(BELIEF_FEATURES)), np.zeros(len(BELIEF_FEATURES))
    left[BELIEF_FEATURES.index("belief_left")], right[BELIEF_FEATURES.index("belief_left")] = 5.0, -5.0
    text = belief_response(_belief_actor(), {"left": left, "right": right}, BELIEF_FEATURES, 0.3, 10.0)
    rows = [line for line in text.splitlines() if line.startswith("| left") or line.startswith("| right")]
    assert rows[0].endswith("| +83 deg, 0.50 m | +120 deg, 0.50 m |")
    assert rows[1].endswith("| -83 deg, 0.50 m | -36 deg, 0.50 m |")
    assert belief_response(_plain(), {"left": left}, BELIEF_FEATURES, 0.3, 10.0) is None
    _belief_actor().save(tmp_path / "belief.pt")
    assert main(["rules", str(tmp_path / "belief.pt")]) == 0
    assert "add --task NAME" in capsys.readouterr().out
    assert main(["rules", str(tmp_path / "belief.pt"), "--task", "search_far_v1", "--threshold", "0.03"]) == 0
    out = capsys.readouterr().out
    assert "| concentrated 5 m to the left |" in out and "| split ahead-left and ahead-right |" in out


def test_circular_error_wraps_a_whole_turn():
    out, target = torch.tensor([[0.9, 0.9]]), torch.tensor([[-1.0, -1.0]])
    assert torch.allclose(error(out, target), torch.tensor([[1.9, 1.9]]))
    assert torch.allclose(error(out, target, (0,)), torch.tensor([[-0.1, 1.9]]))  # +0.9 pi is 0.1 pi from -pi
    assert torch.allclose(error(torch.tensor([[0.25]]), torch.tensor([[-0.75]]), (0,)), torch.tensor([[-1.0]]))
    with pytest.raises(ValueError, match="circular"):
        train_supervised(np.zeros((4, 2), np.float32), np.zeros((4, 2), np.float32),
                         config=SupervisedConfig(circular=(2,)))  # fmt: skip
    with pytest.raises(ValueError, match=r"circular\[0\]"):
        SupervisedConfig(circular=(-1,))
    with pytest.raises(ValueError, match="circular must be a list"):
        SupervisedConfig(circular=0)
    assert SupervisedConfig(circular=[0]).circular == (0,)


def test_a_teacher_turning_either_way_round_is_fitted_as_a_u_turn():
    """Half the labels turn +135 degrees, half -135 (a turn of +-0.75 in action units), on the same inputs:
    the plain MSE fits their mean, no turn; the circular error fits a turn near +-pi, 45 degrees from each."""
    x = np.random.default_rng(0).normal(size=(400, 2)).astype(np.float32)
    y = np.where(np.arange(400)[:, None] % 2 == 0, 0.75, -0.75).astype(np.float32)
    fits = {}
    for circular in ((), (0,)):
        model, _ = train_supervised(x, y, _plain(n_rules=2, n_outputs=1).config,
                                    SupervisedConfig(patience=20, max_epochs=300, circular=circular))  # fmt: skip
        with torch.no_grad():
            fits[circular] = model(torch.from_numpy(x)).abs().mean().item()
    assert fits[()] < 0.2 and fits[(0,)] > 0.9, fits
