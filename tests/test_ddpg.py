"""DDPG pieces against exact answers, and short seeded training runs."""

from __future__ import annotations

import dataclasses
import math
import shutil

import numpy as np
import pytest
import torch

from mcofis.algorithms.ddpg import DDPG, Critic, DDPGConfig, actor_objective, soft_update, td_target
from mcofis.algorithms.replay import ReplayBuffer
from mcofis.model import MCOTSK, MCOTSKConfig
from mcofis.trainer import TrainConfig, Trainer, train
from odor_marl import make_config

PAPER_OBS = ("concentration", "concentration_change")


def test_soft_update_moves_targets_by_exactly_one_minus_rho():
    torch.manual_seed(0)
    source, target = Critic(2, 3), Critic(2, 3)
    before = [p.detach().clone() for p in target.parameters()]
    soft_update(target, source, rho=0.9)
    for t, b, s in zip(target.parameters(), before, source.parameters(), strict=True):
        torch.testing.assert_close(t, 0.9 * b + 0.1 * s, rtol=0, atol=1e-7)


def test_terminal_transitions_do_not_bootstrap_and_truncations_do():
    r, q = torch.tensor([1.0, 1.0]), torch.tensor([5.0, 5.0])
    y = td_target(r, q, terminated=torch.tensor([1.0, 0.0]), gamma=0.9)
    assert y.tolist() == [1.0, 1.0 + 0.9 * 5.0]
    # The env reports a step-limit end as truncated, not terminated, so it bootstraps.
    core = __import__("odor_marl").SearchCore(make_config("paper", max_steps=1))
    core.reset(seed=0)
    _, _, terminated, truncated = core.step(np.zeros((1, 1, 3)))
    assert truncated[0, 0] and not terminated[0, 0]


def test_critic_td_loss_falls_on_a_fixed_buffer(grid_actor):
    rng = np.random.default_rng(0)
    agent = DDPG(grid_actor(), DDPGConfig(critic_lr=2e-3, buffer_size=500), seed=0)
    s = rng.normal(size=(500, 2)).astype(np.float32)
    a = rng.uniform(-1, 1, (500, 3)).astype(np.float32)
    agent.buffer.add(s, a, (s[:, 0] - a[:, 1]).astype(np.float32), rng.normal(size=(500, 2)).astype(np.float32),
                     np.ones(500, np.float32))  # fmt: skip
    losses = [agent.update()["critic_loss"] for _ in range(600)]
    assert np.mean(losses[-50:]) < 0.3 * np.mean(losses[:50])


def test_the_anchored_actor_loss_and_its_gradient_by_hand():
    """q = (-2, -4), pi = (0.5, 0), the clone's actions 0, anchor 0.4: -mean q / mean|q| = 3 / 3 = 1, plus
    0.4 * mean(0.25, 0) = 0.05; d/dq = -1 / (2 * 3) each (mean|q| held constant), d/dpi = 0.4 * 2 * 0.5 / 2 = 0.2
    and 0. With anchor 0 it is Eq. 8, -mean q = 3, d/dq = -1/2."""
    q = torch.tensor([[-2.0, -4.0]], requires_grad=True)
    pi = torch.tensor([[[0.5], [0.0]]], requires_grad=True)
    loss = actor_objective(q, pi, torch.zeros(1, 2, 1), 0.4, lambda x: x.mean(-1))
    assert loss.tolist() == pytest.approx([1.05])
    dq, dpi = torch.autograd.grad(loss.sum(), [q, pi])
    assert dq.flatten().tolist() == pytest.approx([-1 / 6, -1 / 6])
    assert dpi.flatten().tolist() == pytest.approx([0.2, 0.0])
    paper = actor_objective(q, pi, None, 0.0, lambda x: x.mean(-1))
    assert paper.tolist() == [3.0]
    assert torch.autograd.grad(paper.sum(), q)[0].tolist() == [[-0.5, -0.5]]


def test_a_strong_anchor_keeps_ddpg_at_its_clone_and_none_lets_it_go(grid_actor):
    """The same critic steps on one buffer whose reward pulls the second action up: with anchor 0 the actor's
    actions move away from the starting actor's; with anchor 100 they stay within a tenth of that distance."""
    rng = np.random.default_rng(0)
    s = rng.normal(size=(256, 2)).astype(np.float32)
    a = rng.uniform(-1, 1, (256, 3)).astype(np.float32)
    start = grid_actor()
    with torch.no_grad():
        before = start(torch.from_numpy(s))
    moved = {}
    for anchor in (0.0, 100.0):
        agent = DDPG(grid_actor(), DDPGConfig(buffer_size=256, actor_lr=1e-2, anchor=anchor), seed=0)
        agent.buffer.add(s, a, a[:, 1].copy(), s, np.ones(256, np.float32))
        for _ in range(300):
            agent.update()
        with torch.no_grad():
            moved[anchor] = (agent.actor(torch.from_numpy(s)) - before).norm(dim=-1).mean().item()
    assert moved[0.0] > 0.05 and moved[100.0] < 0.1 * moved[0.0]


def test_replay_buffer_is_a_ring():
    buf = ReplayBuffer(4, 1, 1)
    for k in range(3):
        buf.add(np.full((2, 1), k), np.zeros((2, 1)), np.full(2, k), np.zeros((2, 1)), np.zeros(2))
    assert buf.count == 4 and sorted(buf.r.tolist()) == [1.0, 1.0, 2.0, 2.0]


def test_same_seed_same_training_curves(grid_actor):
    search = make_config("paper", max_steps=20)
    ddpg, cfg = DDPGConfig(learning_starts=32), TrainConfig(episodes=4, snapshot_every=2, seed=3)
    a, b = train(grid_actor(), search, ddpg, cfg), train(grid_actor(), search, ddpg, cfg)
    assert a["episode_reward"] == b["episode_reward"] and a["critic_loss"] == b["critic_loss"]
    assert len(a["critic_loss"]) > 0 and sorted(a["snapshots"]) == [0, 2, 4]
    c = train(grid_actor(), search, ddpg, TrainConfig(episodes=4, snapshot_every=2, seed=4))
    assert c["episode_reward"] != a["episode_reward"]


def test_a_run_whose_length_is_not_a_multiple_of_the_snapshot_interval_keeps_its_last_actor(grid_actor):
    """3 episodes, a snapshot every 2: snapshots 0, 2 and 3 (``reproduce --episodes 3 --snapshot-every 2``
    once failed after training, looking for snapshot 3)."""
    history = train(grid_actor(), make_config("paper", max_steps=10), DDPGConfig(learning_starts=32),
                    TrainConfig(episodes=3, snapshot_every=2, seed=1))  # fmt: skip
    assert sorted(history["snapshots"]) == [0, 2, 3]


def test_shared_actor_learns_from_all_robots_of_a_4_robot_preset(grid_actor):
    search = make_config("multi_4x2", observations=PAPER_OBS, n_neighbours=0, max_steps=15)
    history = train(grid_actor(), search, DDPGConfig(learning_starts=32), TrainConfig(episodes=2, reuse_plume=False))
    assert len(history["episode_reward"]) == 2 and len(history["critic_loss"]) > 0


@pytest.mark.parametrize("anchor", [0.0, 0.4])
def test_resume_gives_the_same_run_as_no_interruption(grid_actor, anchor):
    """Also anchored: the starting actor the loss pulls towards is part of the saved run, so a run resumed into a
    trainer built from another actor goes on exactly."""
    search = make_config("paper", max_steps=15)
    ddpg, cfg = DDPGConfig(learning_starts=32, anchor=anchor), TrainConfig(episodes=6, snapshot_every=3, seed=1)
    whole = Trainer(grid_actor(), search, ddpg, cfg)
    for _ in range(6):
        whole.run_episodes()
    first = Trainer(grid_actor(), search, ddpg, cfg)
    for _ in range(3):
        first.run_episodes()
    saved = first.run_state_dict()
    assert ("actor_start" in saved["learners"][0]) == (anchor > 0)
    torch.manual_seed(12345)  # whatever happened in between
    np.random.default_rng(9).random(5)
    resumed = Trainer(grid_actor() if anchor == 0 else MCOTSK(grid_actor().config), search, ddpg, cfg)
    resumed.load_run_state_dicts([saved])
    for _ in range(3):
        resumed.run_episodes()
    assert resumed.histories == whole.histories
    for a, b in zip(resumed.actors()[0].state_dict().values(), whole.actors()[0].state_dict().values(), strict=True):
        assert torch.equal(a, b)


def test_per_agent_mode_trains_one_actor_per_robot(grid_actor):
    search = make_config("multi_4x2", observations=PAPER_OBS, n_neighbours=0, max_steps=15)
    ddpg = DDPGConfig(learning_starts=8, batch_size=8)
    history = train(grid_actor(), search, ddpg, TrainConfig(episodes=3, reuse_plume=False, sharing="per_agent"))
    actors = history["actors"]
    assert len(actors) == 4
    assert not torch.equal(actors[0].omega, actors[1].omega)  # they learned from different transitions
    shared = train(grid_actor(), search, ddpg, TrainConfig(episodes=3, reuse_plume=False))
    assert len(shared["actors"]) == 1


@pytest.mark.slow
def test_ddpg_with_an_mcotsk_actor_learns_a_task_with_a_known_optimum():
    """One-step task: state s ~ U(-1, 1)^2, reward -(a - s_0)^2, terminal. The optimal action is a = s_0
    (regret 0); a random action has regret 2/3 on average."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    actor = MCOTSK(MCOTSKConfig(n_outputs=1, output_bounds=((-1.0, 1.0),), output_names=("a",), drop_rule=0.0))
    actor.init_grid(((-1.0, 1.0), (-1.0, 1.0)))
    agent = DDPG(actor, DDPGConfig(actor_lr=3e-3, critic_lr=3e-3, critic="mlp", hidden=64, rho=0.95, batch_size=64,
                                   learning_starts=64), seed=0)  # fmt: skip
    for _ in range(3000):
        s = rng.uniform(-1, 1, (1, 2)).astype(np.float32)
        with torch.no_grad():
            a = np.clip(actor(torch.from_numpy(s)).numpy() + 0.5 * rng.standard_normal((1, 1)), -1, 1)
        agent.buffer.add(s, a, -((a[:, 0] - s[:, 0]) ** 2), s, np.ones(1, np.float32))
        agent.update()
    test = rng.uniform(-1, 1, (500, 2)).astype(np.float32)
    with torch.no_grad():
        regret = ((actor(torch.from_numpy(test))[:, 0].numpy() - test[:, 0]) ** 2).mean()
    assert regret < 0.05, regret


@pytest.mark.slow
def test_train_command_interrupted_and_resumed_equals_one_run(tmp_path, monkeypatch, capsys):
    from experiments.cli import main

    args = ["train", "--episodes", "6", "--config", "paper"]
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    original = Trainer.run_episodes

    def interrupted(self):
        if self.episode == 3:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Trainer, "run_episodes", interrupted)
    assert main([*args, "--out", str(tmp_path / "cut")]) == 130
    monkeypatch.setattr(Trainer, "run_episodes", original)
    assert main([*args, "--out", str(tmp_path / "cut"), "--resume"]) == 0
    whole = (tmp_path / "whole" / "rewards.csv").read_text()
    assert whole == (tmp_path / "cut" / "rewards.csv").read_text() and len(whole.splitlines()) == 7
    assert (tmp_path / "whole" / "fig4_rewards.png").exists() and (tmp_path / "whole" / "snapshots").is_dir()
    capsys.readouterr()
    assert main([*args, "--rho", "0.99", "--out", str(tmp_path / "cut"), "--resume"]) == 2
    assert "ddpg.rho: 0.9 -> 0.99" in capsys.readouterr().err  # a changed setting is named
    assert main([*args, "--out", str(tmp_path / "cut")]) == 2  # a run is never overwritten silently
    assert "already holds a training run" in capsys.readouterr().err
    # A larger --episodes extends the run, as if it had been asked for from the start.
    assert main(["train", "--episodes", "8", "--config", "paper", "--out", str(tmp_path / "cut"), "--resume"]) == 0
    assert main(["train", "--episodes", "8", "--config", "paper", "--out", str(tmp_path / "long")]) == 0
    assert (tmp_path / "cut" / "rewards.csv").read_text() == (tmp_path / "long" / "rewards.csv").read_text()
    final = MCOTSK.load(tmp_path / "long" / "actor.pt").state_dict()  # the trained actor, under a plain name
    last = MCOTSK.load(tmp_path / "long" / "snapshots" / "actor_ep0008.pt").state_dict()
    assert all(torch.equal(final[k], last[k]) for k in last)


def test_resume_refuses_a_checkpoint_of_another_run_or_with_non_finite_numbers(tmp_path, capsys):
    from experiments.cli import main
    from experiments.training import CHECKPOINT_FILE, CHECKPOINT_VERSION
    from odor_marl.io import load_tensors, save_tensors

    args = ["train", "--episodes", "2", "--config", "paper"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--seed", "1", "--out", str(tmp_path / "b")]) == 0
    shutil.copy(tmp_path / "b" / "checkpoint.pt", tmp_path / "a" / "checkpoint.pt")  # another seed's, copied
    capsys.readouterr()
    assert main([*args, "--out", str(tmp_path / "a"), "--resume"]) == 2
    assert "train.seed: 1 -> 0" in capsys.readouterr().err
    payload = load_tensors(tmp_path / "b" / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION)
    first = next(iter(payload["trainer"]["snapshots"][0][0]))
    payload["trainer"]["snapshots"][0][0][first] = payload["trainer"]["snapshots"][0][0][first] * float("nan")
    save_tensors(tmp_path / "b" / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION, payload)
    good = (tmp_path / "b" / "snapshots" / "actor_ep0000.pt").read_bytes()
    assert main([*args, "--seed", "1", "--episodes", "4", "--out", str(tmp_path / "b"), "--resume"]) == 2
    assert "non-finite numbers (snapshots.0.0.centres)" in capsys.readouterr().err
    assert (tmp_path / "b" / "snapshots" / "actor_ep0000.pt").read_bytes() == good  # never overwritten


def _filled(actor: MCOTSK, config: DDPGConfig, n: int = 64) -> DDPG:
    rng = np.random.default_rng(1)
    agent = DDPG(actor, config, seed=0)
    s = rng.uniform(0, 5, (n, 2)).astype(np.float32)
    agent.buffer.add(s, rng.uniform(-1, 1, (n, 3)), rng.normal(size=n), s[::-1].copy(), np.zeros(n))
    return agent


def _params(module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


def test_critic_warm_up_and_policy_delay_hold_the_actor(grid_actor):
    agent = _filled(grid_actor(), DDPGConfig(learning_starts=32, actor_delay=3, policy_delay=2))
    moved = []
    for _ in range(8):
        before = _params(agent.actor)
        agent.update()
        moved.append(any(not torch.equal(a, b) for a, b in zip(before, _params(agent.actor), strict=True)))
    # No actor step during the warm-up (learning steps 0-2), then one every second step (4, 6).
    assert moved == [False, False, False, False, True, False, True, False]


def test_twin_critics_bootstrap_from_the_smaller_target_and_learn_both(grid_actor):
    agent = _filled(grid_actor(), DDPGConfig(learning_starts=32, twin_critics=True, batch_size=64))
    assert len(agent.critics) == 2 and not torch.equal(agent.critics[0].out.weight, agent.critics[1].out.weight)
    rng_state = agent.rng.bit_generator.state
    s, a, r, s2, term = agent.buffer.sample(64, agent.rng)
    agent.rng.bit_generator.state = rng_state  # update() draws the same batch
    with torch.no_grad():
        a2 = agent.actor_targ(s2)
        q1, q2 = (c(s2, a2) for c in agent.critics_targ)
        y = r + 0.9 * torch.minimum(q1, q2)
        expected = sum(torch.mean((c(s, a) - y) ** 2) for c in agent.critics).item()
    assert (q1 != q2).any()
    before = [_params(c) for c in agent.critics]
    assert agent.update()["critic_loss"] == pytest.approx(expected, rel=1e-6)
    assert all(not torch.equal(x, y) for b, c in zip(before, agent.critics, strict=True)
               for x, y in zip(b, _params(c), strict=True))  # fmt: skip


def test_standardised_critic_input_reads_the_actors_scaling(grid_actor):
    agent = _filled(grid_actor(), DDPGConfig(critic_input="standardised"))
    s, a = torch.tensor([[10.0, -20.0]]), torch.zeros(1, 3)
    z = (s - agent.actor.input_mean) / agent.actor.input_std
    assert agent.q(agent.critics, s, a)[0].item() == pytest.approx(agent.critics[0](z, a).item(), rel=1e-6)


# Every DDPGConfig field at the edges of its range: (field, accepted values, refused values). Floats are
# probed one ulp beyond each closed end (math.nextafter), integers one beyond; refusals must name the field.
_UP, _DOWN = math.inf, -math.inf
DDPG_FIELD_EDGES = [
    ("buffer_size", [1, 10**8], [0, 10**8 + 1, 2.0]),
    ("batch_size", [1, 10**6], [0, 10**6 + 1]),
    ("actor_lr", [math.nextafter(0.0, _UP), 1.0], [0.0, math.nextafter(1.0, _UP), math.nan]),
    ("critic_lr", [math.nextafter(0.0, _UP), 1.0], [0.0, math.nextafter(1.0, _UP)]),
    ("gamma", [0.0, 1.0], [math.nextafter(0.0, _DOWN), math.nextafter(1.0, _UP)]),
    ("rho", [0.0, 1.0], [math.nextafter(0.0, _DOWN), math.nextafter(1.0, _UP)]),
    ("noise_std", [0.0, 1e9], [math.nextafter(0.0, _DOWN), math.inf]),
    ("noise_decay", [0.0, 1e9], [math.nextafter(0.0, _DOWN), math.inf]),
    ("noise_min", [0.0, 1e9], [math.nextafter(0.0, _DOWN), math.inf]),
    ("learning_starts", [0, 10**9], [-1, 10**9 + 1]),
    ("critic", ["authors", "mlp"], ["MLP", ""]),
    ("hidden", [1, 10**5], [0, 10**5 + 1]),
    ("critic_input", ["raw", "standardised"], ["standardized"]),
    ("actor_delay", [0, 10**9], [-1, 10**9 + 1]),
    ("policy_delay", [1, 1000], [0, 1001]),
    ("twin_critics", [False, True], [1, "true"]),
    ("target_noise", [0.0, 10.0], [math.nextafter(0.0, _DOWN), math.nextafter(10.0, _UP)]),
    ("target_noise_clip", [0.0, 10.0], [math.nextafter(0.0, _DOWN), math.nextafter(10.0, _UP)]),
    ("anchor", [0.0, 1e6], [math.nextafter(0.0, _DOWN), math.nextafter(1e6, _UP), math.nan]),
]


def test_the_edge_table_covers_every_ddpg_field():
    assert [f for f, _, _ in DDPG_FIELD_EDGES] == [f.name for f in dataclasses.fields(DDPGConfig)]


@pytest.mark.parametrize(("name", "accepted", "refused"), DDPG_FIELD_EDGES, ids=[e[0] for e in DDPG_FIELD_EDGES])
def test_ddpg_config_accepts_its_range_and_refuses_beyond_it_naming_the_field(name, accepted, refused):
    for value in accepted:
        assert getattr(DDPGConfig(**{name: value}), name) == value
    for value in refused:
        with pytest.raises(ValueError, match=rf"^{name} (=|must)"):
            DDPGConfig(**{name: value})
