"""The centralised critic (MADDPG) against known answers, on a two-robot task with a known optimum, and in
the trainer on a 4-robot preset in both sharing modes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from mcofis.algorithms.ddpg import DDPGConfig
from mcofis.algorithms.maddpg import MADDPG
from mcofis.model import MCOTSK, MCOTSKConfig
from mcofis.trainer import TrainConfig, Trainer
from odor_marl import make_config
from odor_marl.evaluation.controller import Sensed
from odor_marl.evaluation.rollout import Step


def _actor(outputs: int = 3) -> MCOTSK:
    torch.manual_seed(0)
    names = ("mu", "alpha", "beta") if outputs == 3 else ("a",)
    actor = MCOTSK(MCOTSKConfig(n_outputs=outputs, output_bounds=((-1.0, 1.0),) * outputs, output_names=names,
                                drop_rule=0.0))  # fmt: skip
    actor.init_grid(((-1.0, 1.0), (-1.0, 1.0)))
    return actor


def _step(s, obs, a, r, s2, obs2, term, acted) -> Step:
    zero = np.zeros(r.shape)
    return Step(0, obs, Sensed(zero, zero, np.zeros((*r.shape, 2)), zero), a, r, obs2, term, np.zeros_like(term),
                acted, s, s2)  # fmt: skip


def test_critic_loss_is_the_td_error_against_the_target_networks():
    rng = np.random.default_rng(0)
    agent = MADDPG(_actor(1), 2, 3, DDPGConfig(learning_starts=8, batch_size=16, rho=0.5), seed=0, shared=False)
    m = 64
    s, s2 = rng.normal(size=(m, 3)).astype(np.float32), rng.normal(size=(m, 3)).astype(np.float32)
    obs, obs2 = rng.uniform(-1, 1, (m, 2, 2)).astype(np.float32), rng.uniform(-1, 1, (m, 2, 2)).astype(np.float32)
    term = np.zeros((m, 2), bool)
    term[::3, 0] = True
    acted = np.ones((m, 2), bool)
    acted[::4, 1] = False
    agent.observe(_step(s, obs, rng.uniform(-1, 1, (m, 2, 1)), rng.normal(size=(m, 2)), s2, obs2, term, acted), None)
    for _ in range(5):  # targets now differ from the online networks
        agent.update()
    state = agent.rng.bit_generator.state
    b = agent.buffer.sample(16, agent.rng)
    agent.rng.bit_generator.state = state
    with torch.no_grad():
        a2 = torch.stack([agent.actors_targ[i](b["o2"][:, i]) for i in range(2)], dim=1)
        y = b["r"] + 0.9 * (1 - b["term"]) * agent.critic_targ(b["s2"], a2)
        err = (agent.critic(b["s"], b["a"]) - y) ** 2
        expected = (err * b["acted"]).sum() / b["acted"].sum()
    assert agent.update()["critic_loss"] == pytest.approx(expected.item(), rel=1e-5)


@pytest.mark.slow
def test_decentralised_actors_learn_a_two_robot_task_with_a_known_optimum():
    """One step: global state s ~ U(-1, 1)^2, robot i sees s and is rewarded -(a_i - s_i)^2 (terminal). Its
    optimum is a_i = s_i: each per-robot actor must learn its own coordinate (random actions: regret 2/3)."""
    rng = np.random.default_rng(1)
    agent = MADDPG(_actor(1), 2, 2, DDPGConfig(actor_lr=3e-3, critic_lr=3e-3, hidden=64, rho=0.95, batch_size=64,
                                               learning_starts=64), seed=0, shared=False)  # fmt: skip
    for _ in range(2500):
        s = rng.uniform(-1, 1, (1, 2)).astype(np.float32)
        obs = np.repeat(s[:, None], 2, axis=1)
        a = agent.explore(agent.act(obs) if rng.random() < 0.5 else np.zeros((1, 2, 1)))
        r = -((a[..., 0] - s) ** 2)
        agent.observe(_step(s, obs, a, r, s, obs, np.ones((1, 2), bool), np.ones((1, 2), bool)), None)
        agent.update()
    test = rng.uniform(-1, 1, (400, 2)).astype(np.float32)
    got = agent.act(np.repeat(test[:, None], 2, axis=1))[..., 0]
    regret = ((got - test) ** 2).mean(axis=0)
    assert (regret < 0.05).all(), regret


@pytest.mark.parametrize("sharing", ["shared", "per_agent"])
def test_the_trainer_runs_maddpg_on_four_robots_and_resumes_exactly(sharing, grid_actor):
    search = make_config("multi_4x2", observations=("concentration", "concentration_change"), n_neighbours=0,
                         max_steps=15)  # fmt: skip
    ddpg, cfg = DDPGConfig(learning_starts=32), TrainConfig(episodes=4, snapshot_every=2, sharing=sharing, seed=2)

    def trainer() -> Trainer:
        return Trainer(grid_actor(0), search, ddpg, replace(cfg, algorithm="maddpg"))

    whole = trainer()
    while whole.episode < 4:
        whole.run_episodes()
    assert len(whole.actors()) == (1 if sharing == "shared" else 4) and len(whole.histories[0]["critic_loss"]) > 0
    first = trainer()
    first.run_episodes(), first.run_episodes()
    resumed = trainer()
    resumed.load_run_state_dicts([first.run_state_dict()])
    resumed.run_episodes(), resumed.run_episodes()
    assert resumed.histories == whole.histories


def test_maddpg_refuses_an_anchor_it_does_not_have():
    with pytest.raises(ValueError, match=r"^ddpg.anchor = 0.4: MADDPG has no anchored actor loss"):
        MADDPG(_actor(1), 2, 3, DDPGConfig(anchor=0.4))
