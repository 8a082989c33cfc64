"""Known answers for the learning side: DDPG's TD loss, discount and soft updates against hand computations,
a two-step chain with a known Q*, what the trainer stores at each kind of episode end, and the MCOTSK options
against a numpy re-implementation of Eqs. 1-5 on a tiny hand-set model."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch

from mcofis.algorithms.ddpg import DDPG, Critic, DDPGConfig, soft_update
from mcofis.model import MCOTSK, MCOTSKConfig
from mcofis.trainer import TrainConfig, Trainer
from odor_marl import make_config

# ---------------------------------------------------------------------------------------------- DDPG helpers


def _agent(**ddpg) -> DDPG:
    torch.manual_seed(0)
    actor = MCOTSK(MCOTSKConfig(drop_rule=0.0))
    actor.init_grid()
    cfg = {"critic": "mlp", "hidden": 16, "batch_size": 16, "learning_starts": 16, "rho": 0.5, "critic_lr": 1e-2,
           "actor_lr": 1e-2} | ddpg  # fmt: skip
    return DDPG(actor, DDPGConfig(**cfg), seed=3)


def _fill(agent: DDPG, n: int = 64, terminated: float = 0.0, seed: int = 1) -> None:
    rng = np.random.default_rng(seed)
    s = rng.uniform([0, -20], [20, 20], (n, 2)).astype(np.float32)
    a = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
    r = (0.1 * rng.normal(size=n)).astype(np.float32)
    s2 = rng.uniform([0, -20], [20, 20], (n, 2)).astype(np.float32)
    agent.buffer.add(s, a, r, s2, np.full(n, terminated, np.float32))


def _next_batch(agent: DDPG) -> tuple[torch.Tensor, ...]:
    """The batch the agent's next ``update`` will draw (same generator, same call)."""
    idx = copy.deepcopy(agent.rng).integers(0, agent.buffer.count, agent.config.batch_size)
    b = agent.buffer
    return tuple(torch.from_numpy(x[idx]) for x in (b.s, b.a, b.r, b.s2, b.term))


@torch.no_grad()
def _hand_loss(agent: DDPG, gamma: float, online_target: bool = False) -> float:
    """Eq. 7 by hand: mean (q(s, a) - (r + gamma (1 - term) q'(s', mu'(s'))))^2 with the target nets q', mu'
    (or, for the wrong answer, the online nets)."""
    s, a, r, s2, term = _next_batch(agent)
    actor = agent.actor if online_target else agent.actor_targ
    critic = agent.critics[0] if online_target else agent.critics_targ[0]
    y = r + gamma * (1.0 - term) * critic(s2, actor(s2))
    return float(torch.mean((agent.critics[0](s, a) - y) ** 2))


def _warm(agent: DDPG, updates: int = 6) -> None:
    """A few updates with rho < 1 so that the targets differ from the online networks."""
    for _ in range(updates):
        assert agent.update()


# ------------------------------------------------------------------------------------------- DDPG: Eq. 7


def test_critic_loss_uses_the_target_networks_on_non_terminal_transitions():
    """One update's critic loss = MSE against r + gamma q_targ(s', mu_targ(s')) computed by hand; the same
    target built from the online networks gives a clearly different loss."""
    agent = _agent(gamma=0.9)
    _fill(agent, terminated=0.0)
    _warm(agent, 10)
    want = _hand_loss(agent, 0.9)
    wrong = _hand_loss(agent, 0.9, online_target=True)
    assert abs(want - wrong) > 1e-2 * want  # the two answers are distinguishable
    got = agent.update()["critic_loss"]
    assert got == pytest.approx(want, rel=1e-5)


def test_critic_loss_uses_gamma():
    """With gamma = 0.3 the loss matches the hand TD target with 0.3, not with gamma = 1 or without the discount."""
    agent = _agent(gamma=0.3)
    _fill(agent, terminated=0.0, seed=5)
    _warm(agent, 3)
    want = _hand_loss(agent, 0.3)
    undiscounted = _hand_loss(agent, 1.0)
    assert abs(want - undiscounted) > 1e-2 * want
    assert agent.update()["critic_loss"] == pytest.approx(want, rel=1e-5)


def test_terminal_transitions_give_the_reward_alone():
    """With every stored transition terminal, the TD target is r: loss = mean (q(s, a) - r)^2."""
    agent = _agent(gamma=0.9)
    _fill(agent, terminated=1.0, seed=7)
    _warm(agent, 2)
    s, a, r, _, _ = _next_batch(agent)
    with torch.no_grad():
        want = float(torch.mean((agent.critics[0](s, a) - r) ** 2))
    assert agent.update()["critic_loss"] == pytest.approx(want, rel=1e-5)


# ------------------------------------------------------------------------------------- DDPG: Eqs. 9-10


def test_soft_update_k_times_has_the_closed_form():
    """soft_update applied k times towards a fixed source: target = rho^k t0 + (1 - rho^k) s."""
    torch.manual_seed(0)
    source, target = Critic(2, 3), Critic(2, 3)
    t0 = [p.detach().clone() for p in target.parameters()]
    rho, k = 0.8, 5
    for _ in range(k):
        soft_update(target, source, rho)
    w = rho**k  # 0.32768
    for t, a, s in zip(target.parameters(), t0, source.parameters(), strict=True):
        torch.testing.assert_close(t, w * a + (1 - w) * s, rtol=0, atol=1e-6)


def test_every_update_moves_both_targets_by_one_minus_rho():
    """Over several DDPG updates, each one leaves target = rho * old target + (1 - rho) * new online net,
    for the critic and (the actor stepping every update by default) the actor."""
    rho = 0.7
    agent = _agent(rho=rho)
    _fill(agent)
    for _ in range(4):
        old_c = [p.detach().clone() for p in agent.critics_targ.parameters()]
        old_a = [p.detach().clone() for p in agent.actor_targ.parameters()]
        assert agent.update()
        for t, o, s in zip(agent.critics_targ.parameters(), old_c, agent.critics.parameters(), strict=True):
            torch.testing.assert_close(t, rho * o + (1 - rho) * s, rtol=0, atol=1e-6)
        for t, o, s in zip(agent.actor_targ.parameters(), old_a, agent.actor.parameters(), strict=True):
            torch.testing.assert_close(t, rho * o + (1 - rho) * s, rtol=0, atol=1e-6)


# ------------------------------------------------------------------------------------ DDPG: a known Q*


# ------------------------------------------------------------------- DDPG: the options beyond the paper


@torch.no_grad()
def _hand_twin_loss(agent: DDPG, gamma: float, min_of_two: bool = True, clamp: bool = True) -> float:
    """TD3's critic loss by hand: both critics against r + gamma (1 - term) min_i q'_i(s', a~), a~ the target
    actor's action plus clipped Gaussian noise drawn right after the batch, clamped to [-1, 1]."""
    c = agent.config
    rng = copy.deepcopy(agent.rng)
    idx = rng.integers(0, agent.buffer.count, c.batch_size)
    b = agent.buffer
    s, a, r, s2, term = (torch.from_numpy(x[idx]) for x in (b.s, b.a, b.r, b.s2, b.term))
    a2 = agent.actor_targ(s2)
    noise = np.clip(c.target_noise * rng.standard_normal(a2.shape), -c.target_noise_clip, c.target_noise_clip)
    a2 = a2 + torch.from_numpy(noise.astype(np.float32))
    a2 = a2.clamp(-1.0, 1.0) if clamp else a2
    q_next = agent.critics_targ[0](s2, a2)
    if min_of_two:
        q_next = torch.minimum(q_next, agent.critics_targ[1](s2, a2))
    y = r + gamma * (1.0 - term) * q_next
    return float(sum(torch.mean((critic(s, a) - y) ** 2) for critic in agent.critics))


def test_twin_critics_and_target_noise_give_the_td3_loss():
    """With twin critics and target smoothing, the loss is the hand-computed TD3 loss; dropping the min (the
    first critic alone) or the noise gives different answers."""
    agent = _agent(gamma=0.9, twin_critics=True, target_noise=0.3, target_noise_clip=0.2)
    _fill(agent)
    _warm(agent, 10)
    want = _hand_twin_loss(agent, 0.9)
    no_noise = copy.deepcopy(agent)
    no_noise.config = DDPGConfig(**{**no_noise.config.__dict__, "target_noise": 0.0})
    assert abs(_hand_twin_loss(no_noise, 0.9) - want) > 1e-4 * want
    assert abs(_hand_twin_loss(agent, 0.9, min_of_two=False) - want) > 1e-4 * want
    assert agent.update()["critic_loss"] == pytest.approx(want, rel=1e-5)


def _params(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def _moved(before: list[torch.Tensor], module: torch.nn.Module) -> bool:
    return any(not torch.equal(b, p) for b, p in zip(before, module.parameters(), strict=True))


def test_actor_delay_keeps_the_actor_and_its_target_still_while_the_critic_learns():
    """``actor_delay = 3``: learning steps 0-2 move the critic only; step 3 moves the actor and its target."""
    agent = _agent(actor_delay=3)
    _fill(agent)
    actor, target, critic = _params(agent.actor), _params(agent.actor_targ), _params(agent.critics)
    for _ in range(3):
        agent.update()
    assert not _moved(actor, agent.actor) and not _moved(target, agent.actor_targ) and _moved(critic, agent.critics)
    agent.update()
    assert _moved(actor, agent.actor) and _moved(target, agent.actor_targ)


def test_policy_delay_steps_the_actor_every_kth_learning_step():
    """``policy_delay = 2``: the actor moves at learning steps 0, 2, 4 and not at 1, 3."""
    agent = _agent(policy_delay=2)
    _fill(agent)
    moved = []
    for _ in range(5):
        before = _params(agent.actor)
        agent.update()
        moved.append(_moved(before, agent.actor))
    assert moved == [True, False, True, False, True]


def test_standardised_critic_input_reads_the_state_through_the_actor_standardisation():
    """``critic_input = "standardised"``: q(s, a) = critic(standardise(s), a); raw: critic(s, a)."""
    agent = _agent(critic_input="standardised")
    agent.actor.input_mean.copy_(torch.tensor([3.0, -2.0]))
    agent.actor.input_std.copy_(torch.tensor([2.0, 5.0]))
    s, a = torch.tensor([[5.0, 8.0]]), torch.tensor([[0.1, -0.2, 0.3]])
    with torch.no_grad():
        want = agent.critics[0](torch.tensor([[1.0, 2.0]]), a)
        assert torch.allclose(agent.q(agent.critics, s, a)[0], want)
        raw = _agent()
        assert torch.allclose(raw.q(raw.critics, s, a)[0], raw.critics[0](s, a))


@pytest.mark.slow
def test_two_step_chain_learns_q_star():
    """s0 -> s1 (r = 0, not terminal), s1 -> end (r = 1, terminal), actions irrelevant: Q*(s1, .) = 1 and
    Q*(s0, .) = gamma = 0.5; the MLP critic trained by DDPG.update on this fixed buffer gets both."""
    gamma = 0.5
    agent = _agent(gamma=gamma, rho=0.9, critic_lr=3e-3, actor_lr=1e-8, hidden=32, batch_size=32, learning_starts=32)
    rng = np.random.default_rng(0)
    n = 64
    s0, s1, end = np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([-1.0, -1.0])
    s = np.array([s0, s1] * (n // 2), np.float32)
    s2 = np.array([s1, end] * (n // 2), np.float32)
    r = np.array([0.0, 1.0] * (n // 2), np.float32)
    term = np.array([0.0, 1.0] * (n // 2), np.float32)
    agent.buffer.add(s, rng.uniform(-1, 1, (n, 3)).astype(np.float32), r, s2, term)
    for _ in range(1500):
        agent.update()
    a = torch.from_numpy(rng.uniform(-1, 1, (20, 3)).astype(np.float32))
    with torch.no_grad():
        q0 = agent.critics[0](torch.tensor(s0, dtype=torch.float32).expand(20, 2), a)
        q1 = agent.critics[0](torch.tensor(s1, dtype=torch.float32).expand(20, 2), a)
    assert q1.mean().item() == pytest.approx(1.0, abs=0.03) and q0.mean().item() == pytest.approx(gamma, abs=0.03)
    np.testing.assert_allclose(q1.numpy(), 1.0, atol=0.08)  # (Adam's steps leave a jitter of ~0.03)
    np.testing.assert_allclose(q0.numpy(), gamma, atol=0.08)


# ------------------------------------------------------------------------- the trainer's stored flags


def _trainer(**search) -> Trainer:
    """One robot on the Gaussian plume (source (5, 0), area x in [0, 40], y in [-10, 10]), no exploration
    noise, no learning; the policy is fixed below: alpha = 1 (no turn noise), beta = 0 (no upwind bias), so
    the robot keeps its start heading, and mu = 1.02 (steps of 1 m but for the rare rnd > 2^(-1/50))."""
    cfg = make_config("paper", model="gaussian", **search)
    actor = MCOTSK(MCOTSKConfig(drop_rule=0.0))
    ddpg = DDPGConfig(noise_std=0.0, noise_min=0.0, learning_starts=10**6)
    trainer = Trainer(actor, cfg, ddpg, TrainConfig(episodes=1, snapshot_every=1, seed=0))
    action = np.array([-1.0, 1.0, -1.0])
    trainer.learner.act = lambda obs: np.broadcast_to(action, (*obs.shape[:-1], 3)).copy()
    return trainer


def test_trainer_stores_terminated_at_a_source():
    """Heading from (9, 0) straight at the source at (5, 0): the last stored transition (reward 20) has
    terminated = 1, every earlier one 0."""
    trainer = _trainer(start_x=(9.0, 9.0), start_y=(0.0, 0.0), start_heading=math.pi, max_steps=20)
    trainer.run_episodes()
    buf = trainer.learner.members[0].buffer
    n = buf.count
    assert 2 <= n <= 4 and trainer.core.status[0, 0] == 1  # found_source
    assert buf.term[:n].tolist() == [0.0] * (n - 1) + [1.0]
    assert buf.r[n - 1] == 20.0


def test_trainer_stores_terminated_on_leaving_the_area():
    """Heading from (38, 0) along +x out of the area (x_max = 40): the last transition (reward -10) has
    terminated = 1."""
    trainer = _trainer(start_x=(38.0, 38.0), start_y=(0.0, 0.0), start_heading=0.0, max_steps=20)
    trainer.run_episodes()
    buf = trainer.learner.members[0].buffer
    n = buf.count
    assert 2 <= n <= 5 and trainer.core.status[0, 0] == 2  # left_area
    assert buf.term[:n].tolist() == [0.0] * (n - 1) + [1.0]
    assert buf.r[n - 1] == -10.0


def test_trainer_stores_not_terminated_at_the_step_limit():
    """Heading from (25, 0) along +y for max_steps = 5 steps (at most 5 m of the 10 m to the edge): the
    episode is truncated and all 5 stored transitions have terminated = 0 (they bootstrap)."""
    trainer = _trainer(start_x=(25.0, 25.0), start_y=(0.0, 0.0), start_heading=math.pi / 2, max_steps=5)
    trainer.run_episodes()
    buf = trainer.learner.members[0].buffer
    assert buf.count == 5 and trainer.core.status[0, 0] == 3  # truncated
    assert buf.term[:5].tolist() == [0.0] * 5
    assert np.all(buf.r[:5] < 0)  # shaping rewards, neither 20 nor -10
    assert np.all(buf.r[:5] > -1.5)
    np.testing.assert_array_equal(buf.s2[:4], buf.s[1:5])  # each next state is the following transition's state


# ------------------------------------------------------------------------------------ MCOTSK options

X = np.array([[3.0, -4.0], [12.0, 6.0], [-5.0, 30.0]])
MEAN, STD = np.array([5.0, 0.0]), np.array([4.0, 10.0])
CENTRES = np.array([[0.0, 0.0], [1.0, -1.0], [-0.5, 2.0]])
WIDTHS = np.array([[1.0, 0.5], [2.0, 1.0], [0.7, 1.5]])
B = np.array([[0.2, -0.4, 0.1], [-0.3, 0.5, 0.25], [0.6, 0.1, -0.2]])  # b_{n,0}, b_{n,1}, b_{n,2}
OMEGA = np.array([[1.0, -0.5, 0.3], [0.2, 0.8, -1.1], [-0.7, 0.4, 0.9]])  # omega_{p,n}
B_MIMO = np.arange(27, dtype=float).reshape(3, 3, 3) / 20 - 0.6  # b_{n,p,m}, asymmetric in p and m
LN_W, LN_B = np.array([1.5, 0.5, -1.0]), np.array([0.1, -0.2, 0.3])


def _model(**options) -> MCOTSK:
    cfg = MCOTSKConfig(n_rules=3, drop_rule=0.0, **options)
    model = MCOTSK(cfg).eval()
    with torch.no_grad():
        model.input_mean.copy_(torch.tensor(MEAN))
        model.input_std.copy_(torch.tensor(STD))
        model.centres.copy_(torch.tensor(CENTRES))
        model.widths.copy_(torch.tensor(WIDTHS))
        if cfg.consequent == "mcotsk":
            model.consequent.copy_(torch.tensor(B))
            model.omega.copy_(torch.tensor(OMEGA))
        else:
            model.consequent.copy_(torch.tensor(B_MIMO))
        if model.norm is not None:
            model.norm.weight.copy_(torch.tensor(LN_W))
            model.norm.bias.copy_(torch.tensor(LN_B))
    return model


def _hand(firing="product", consequent="mcotsk", layer_norm=False, relu=False) -> np.ndarray:
    """Eqs. 1-5 in numpy, one sample at a time, with plain loops."""
    out = []
    for x in X:
        z = (x - MEAN) / STD
        logf = []
        for n in range(3):
            logm = [-((z[m] - CENTRES[n, m]) ** 2) / (2 * WIDTHS[n, m] ** 2) for m in range(2)]
            logf.append(sum(logm) if firing == "product" else sum(logm) / 2)
        f = np.exp(np.array(logf))
        th = f / f.sum()
        if layer_norm:
            th = (th - th.mean()) / np.sqrt(th.var() + 1e-5) * LN_W + LN_B
        if relu:
            th = np.maximum(th, 0.0)
        z1 = np.array([1.0, *z])
        if consequent == "mcotsk":
            y = np.array([B[n] @ z1 for n in range(3)])
            o = np.array([sum(OMEGA[p, n] * th[n] * y[n] for n in range(3)) for p in range(3)])
        else:
            o = np.array([sum(th[n] * (B_MIMO[n, p] @ z1) for n in range(3)) for p in range(3)])
        out.append(np.tanh(o))
    return np.array(out)


@pytest.mark.parametrize("firing", ["product", "htsk"])
@pytest.mark.parametrize("consequent", ["mcotsk", "mimo"])
@pytest.mark.parametrize(("layer_norm", "relu"), [(False, False), (True, False), (True, True), (False, True)])
def test_mcotsk_options_match_a_hand_computation(firing, consequent, layer_norm, relu):
    """Every combination of HTSK firing (mean of log-memberships), the MIMO consequent, LayerNorm and the
    ReLU after it gives the hand computation's actions on three inputs."""
    model = _model(firing=firing, consequent=consequent, layer_norm=layer_norm, relu=relu)
    with torch.no_grad():
        got = model(torch.tensor(X, dtype=torch.float32)).double().numpy()
    np.testing.assert_allclose(got, _hand(firing, consequent, layer_norm, relu), rtol=0, atol=2e-5)


def test_mcotsk_options_change_the_answer():
    """The hand answers of the options differ from each other, so the test above can tell them apart."""
    base = _hand()
    for other in (_hand(firing="htsk"), _hand(consequent="mimo"), _hand(layer_norm=True),
                  _hand(layer_norm=True, relu=True)):  # fmt: skip
        assert np.abs(other - base).max() > 1e-2
    assert np.abs(_hand(layer_norm=True, relu=True) - _hand(layer_norm=True)).max() > 1e-2
    assert np.abs(_hand(firing="htsk", consequent="mimo") - _hand(consequent="mimo")).max() > 1e-2


# ------------------------------------------------------------------- DDPG: the networks, noise and actor step


def test_both_critic_forms_by_hand():
    """``authors``: out(relu(W_s s + b_s + W_a a + b_a)); ``mlp``: Linear-ReLU-Linear-ReLU-Linear on [s, a], one
    output; both against numpy with the critics' own weights. Defaults: the authors' form, 30 hidden units."""
    default = Critic(2, 3)
    assert default.kind == "authors" and default.state.weight.shape == (30, 2) and default.out.weight.shape == (1, 30)
    rng = np.random.default_rng(0)
    s, a = rng.normal(size=(5, 2)).astype(np.float32), rng.normal(size=(5, 3)).astype(np.float32)
    relu = lambda x: np.maximum(x, 0.0)  # noqa: E731
    w = {k: v.detach().numpy() for k, v in default.named_parameters()}
    hidden = relu(s @ w["state.weight"].T + w["state.bias"] + a @ w["action.weight"].T + w["action.bias"])
    want = (hidden @ w["out.weight"].T + w["out.bias"])[:, 0]
    np.testing.assert_allclose(default(torch.from_numpy(s), torch.from_numpy(a)).detach().numpy(), want, rtol=1e-5)
    mlp = Critic(2, 3, "mlp", hidden=7)
    assert [type(m).__name__ for m in mlp.net] == ["Linear", "ReLU", "Linear", "ReLU", "Linear"]
    w = [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in mlp.net if isinstance(m, torch.nn.Linear)]
    assert [x.shape for x, _ in w] == [(7, 5), (7, 7), (1, 7)]
    h = relu(np.concatenate([s, a], axis=1) @ w[0][0].T + w[0][1])
    want = (relu(h @ w[1][0].T + w[1][1]) @ w[2][0].T + w[2][1])[:, 0]
    np.testing.assert_allclose(mlp(torch.from_numpy(s), torch.from_numpy(a)).detach().numpy(), want, rtol=1e-5)


def test_ddpg_builds_what_its_config_says():
    """Critic size and optimiser learning rates from the config; seed 0 by default; float64 observations act
    as their float32 values."""
    torch.manual_seed(0)
    actor = MCOTSK(MCOTSKConfig(drop_rule=0.0))
    cfg = DDPGConfig(hidden=7, actor_lr=3e-3, critic_lr=4e-3, critic="mlp")
    agent = DDPG(actor, cfg)
    assert agent.critics[0].net[0].weight.shape == (7, 5)
    assert {g["lr"] for g in agent.actor_opt.param_groups} == {3e-3}
    assert {g["lr"] for g in agent.critic_opt.param_groups} == {4e-3}
    seeded = DDPG(actor, cfg, seed=0)
    assert all(torch.equal(p, q) for p, q in zip(agent.critics.parameters(), seeded.critics.parameters(), strict=True))
    obs = np.array([[3.3, -1.7], [0.25, 12.0]])
    np.testing.assert_array_equal(agent.act(obs), agent.act(obs.astype(np.float32)))


def test_exploration_adds_gaussian_noise_of_the_current_std_and_clips_to_the_action_range():
    """explore(a) = clip(a + sigma n, -1, 1), n the agent's next standard normals; sigma = 2 makes both clips bind."""
    agent = _agent(noise_std=2.0, noise_decay=0.0)
    actions = np.random.default_rng(0).uniform(-1, 1, (50, 3))
    n = copy.deepcopy(agent.rng).standard_normal(actions.shape)
    got = agent.explore(actions)
    np.testing.assert_array_equal(got, np.clip(actions + 2.0 * n, -1.0, 1.0))
    assert (got == 1.0).any() and (got == -1.0).any() and (np.abs(got) < 1.0).any()


def test_target_smoothing_clamps_the_noisy_target_action_to_the_action_range():
    """Large target noise (std 5, clip 10): the TD3 loss equals the hand loss, which clamps a~ to [-1, 1]; without
    the clamp the answer differs."""
    agent = _agent(gamma=0.9, twin_critics=True, target_noise=5.0, target_noise_clip=10.0)
    _fill(agent)
    _warm(agent, 4)
    want = _hand_twin_loss(agent, 0.9)
    assert abs(_hand_twin_loss(agent, 0.9, clamp=False) - want) > 1e-4 * want
    assert agent.update()["critic_loss"] == pytest.approx(want, rel=1e-5)


def test_without_target_noise_an_update_draws_only_its_batch():
    """``target_noise = 0``: the update's random draws are the batch indices alone (the generator then stands
    where drawing the indices leaves it), so later batches are the ones the seed implies."""
    agent = _agent()
    _fill(agent)
    rng = copy.deepcopy(agent.rng)
    rng.integers(0, agent.buffer.count, agent.config.batch_size)
    agent.update()
    assert agent.rng.bit_generator.state == rng.bit_generator.state


def test_a_non_finite_critic_loss_stops_with_a_message():
    agent = _agent()
    _fill(agent)
    agent.buffer.r[:] = np.nan
    with pytest.raises(FloatingPointError, match="critic loss is not finite at learning step 0"):
        agent.update()


def test_the_actor_step_climbs_the_critic():
    """Eq. 8 maximises q(s, mu(s)): after one update, the updated critic rates the new actor's actions on the
    batch higher than the old actor's (gradient ascent; a sign error descends)."""
    for seed in range(3):
        agent = _agent()
        _fill(agent, seed=seed)
        _warm(agent, 3)
        s = _next_batch(agent)[0]
        before = copy.deepcopy(agent.actor)
        agent.update()
        with torch.no_grad():
            critic = agent.critics[0]
            assert critic(s, agent.actor(s)).mean() > critic(s, before(s)).mean()
