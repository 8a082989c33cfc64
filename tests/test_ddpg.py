"""DDPG pieces against exact answers, and short seeded training runs."""

from __future__ import annotations

import numpy as np
import torch

from mcofis.ddpg import DDPG, Critic, DDPGConfig, ReplayBuffer, soft_update, td_target, train
from mcofis.model import MCOTSK, MCOTSKConfig
from odor_marl import make_config

PAPER_OBS = ("concentration", "concentration_change")


def _actor() -> MCOTSK:
    torch.manual_seed(0)
    actor = MCOTSK(MCOTSKConfig())
    actor.init_grid()
    return actor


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


def test_critic_td_loss_falls_on_a_fixed_buffer():
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(500, 2, 3)
    s = rng.normal(size=(500, 2)).astype(np.float32)
    a = rng.uniform(-1, 1, (500, 3)).astype(np.float32)
    buf.add(s, a, (s[:, 0] - a[:, 1]).astype(np.float32), rng.normal(size=(500, 2)).astype(np.float32),
            np.ones(500, np.float32))  # fmt: skip
    agent = DDPG(_actor(), DDPGConfig(critic_lr=2e-3, seed=0))
    losses = [agent.update(*buf.sample(32, rng))[0] for _ in range(600)]
    assert np.mean(losses[-50:]) < 0.3 * np.mean(losses[:50])


def test_replay_buffer_is_a_ring():
    buf = ReplayBuffer(4, 1, 1)
    for k in range(3):
        buf.add(np.full((2, 1), k), np.zeros((2, 1)), np.full(2, k), np.zeros((2, 1)), np.zeros(2))
    assert buf.count == 4 and sorted(buf.r.tolist()) == [1.0, 1.0, 2.0, 2.0]


def test_same_seed_same_training_curves():
    search = make_config("paper", max_steps=20)
    cfg = DDPGConfig(episodes=4, learning_starts=32, snapshot_every=2, seed=3)
    a, b = train(_actor(), search, cfg), train(_actor(), search, cfg)
    assert a["episode_reward"] == b["episode_reward"] and a["critic_loss"] == b["critic_loss"]
    assert len(a["critic_loss"]) > 0 and sorted(a["snapshots"]) == [0, 2, 4]
    c = train(_actor(), search, DDPGConfig(episodes=4, learning_starts=32, snapshot_every=2, seed=4))
    assert c["episode_reward"] != a["episode_reward"]


def test_shared_actor_learns_from_all_robots_of_a_4_robot_preset():
    search = make_config("multi_4x2", observations=PAPER_OBS, n_neighbours=0, max_steps=15)
    history = train(_actor(), search, DDPGConfig(episodes=2, learning_starts=32, reuse_plume=False))
    assert len(history["episode_reward"]) == 2 and len(history["critic_loss"]) > 0
