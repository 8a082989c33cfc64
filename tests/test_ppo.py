"""PPO from the clone (``mcofis.algorithms.ppo``): GAE and the clipped loss against hand-worked answers, and a
toy-size run on a benchmark task through the trainer (it learns, stays finite, resumes exactly)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from mcofis.algorithms.ppo import clipped_loss, gae
from mcofis.config import PPOConfig, TrainConfig
from mcofis.trainer import Trainer


def _gae(terminated, done):
    t = torch.tensor
    return gae(t([1.0, 0.0, 2.0]), t([0.5, 0.4, 0.3]), t([0.4, 0.3, 1.0]), t(terminated), t(done), 0.9, 0.8)


def test_gae_on_a_hand_worked_three_step_trajectory():
    """gamma 0.9, lambda 0.8; r = (1, 0, 2), V(s_t) = (0.5, 0.4, 0.3), V(s_t+1) = (0.4, 0.3, 1.0).
    Terminal at t = 2: delta = (1 + .36 - .5, 0 + .27 - .4, 2 - .3) = (.86, -.13, 1.7);
    A_2 = 1.7, A_1 = -.13 + .72 * 1.7 = 1.094, A_0 = .86 + .72 * 1.094 = 1.64768."""
    advantage, target = _gae([False, False, True], [False, False, True])
    np.testing.assert_allclose(advantage.numpy(), [1.64768, 1.094, 1.7], rtol=1e-6)
    np.testing.assert_allclose(target.numpy(), [2.14768, 1.494, 2.0], rtol=1e-6)
    # Truncated at t = 2 (a time limit): the last step bootstraps, delta_2 = 2 + .9 * 1.0 - .3 = 2.6.
    advantage, _ = _gae([False, False, False], [False, False, True])
    np.testing.assert_allclose(advantage.numpy(), [0.86 + 0.72 * (-0.13 + 0.72 * 2.6), -0.13 + 0.72 * 2.6, 2.6],
                               rtol=1e-6)  # fmt: skip
    # Ended at t = 0 (the next rows are another episode's): the recursion stops there, A_0 = 1 - .5.
    advantage, _ = _gae([True, False, True], [True, False, True])
    assert advantage[0].item() == pytest.approx(0.5)


def test_the_clipped_loss_and_its_gradient_by_hand():
    """Ratios (1.5, 0.5, 1.1), advantages (1, -1, 2), clip 0.2: the terms min(rA, clip(r)A) are 1.2 (clipped),
    -0.8 (clipped) and 2.2, so the loss is -(1.2 - 0.8 + 2.2) / 3; only the unclipped sample has a gradient,
    d loss / d logp_3 = -r_3 A_3 / 3 = -2.2 / 3."""
    logp = torch.log(torch.tensor([1.5, 0.5, 1.1])).requires_grad_()
    loss = clipped_loss(logp, torch.zeros(3), torch.tensor([1.0, -1.0, 2.0]), 0.2)
    loss.backward()
    assert loss.item() == pytest.approx(-2.6 / 3)
    np.testing.assert_allclose(logp.grad.numpy(), [0.0, 0.0, -2.2 / 3], atol=1e-7)
    # Inside the trust region every sample counts: r = 1 everywhere gives -mean(A) and gradient -A / n.
    logp = torch.zeros(3, requires_grad=True)
    clipped_loss(logp, torch.zeros(3), torch.tensor([1.0, -1.0, 2.0]), 0.2).backward()
    np.testing.assert_allclose(logp.grad.numpy(), [-1 / 3, 1 / 3, -2 / 3], atol=1e-7)


def _trainer(clone, env, config=None, worlds=8):
    run = TrainConfig(episodes=10**4, snapshot_every=worlds, worlds=worlds, reuse_plume=False, algorithm="ppo",
                      seed=3)  # fmt: skip
    return Trainer(copy.deepcopy(clone), env, config or PPOConfig(), run)


def test_ppo_from_a_clone_learns_on_a_benchmark_task_and_resumes_exactly(memory_clone):
    clone, env = memory_clone
    config = PPOConfig(log_std=-1.0)  # std 0.37: a toy batch's updates stay inside the trust region (KL < 0.1)
    trainer = _trainer(clone, env, config)
    trainer.run_episodes()
    state = copy.deepcopy(trainer.run_state_dict())  # a checkpoint: the live tensors go on changing
    trainer.run_episodes()
    actor = trainer.actors()[0]
    moved = [(a - b).abs().max().item() for a, b in zip(actor.parameters(), clone.parameters(), strict=True)]
    assert max(moved) > 1e-4 and all(torch.isfinite(p).all() for p in actor.parameters())
    history = trainer.histories[0]
    assert len(history["policy_loss"]) == 2 and history["anchor"] == [1.0, 0.9]
    assert 0 <= history["approx_kl"][0] < 0.1 and np.isfinite(history["value_loss"]).all()
    assert trainer.robot_steps[0] > 8 * 10
    again = _trainer(clone, env, config)
    again.load_run_state_dicts([state])
    again.run_episodes()
    for a, b in zip(again.actors()[0].state_dict().values(), actor.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_the_anchor_holds_the_policy_at_its_clone(memory_clone):
    """With a strong anchor the policy's mean stays nearer the clone's than without one (same data, same seeds)."""
    clone, env = memory_clone
    x = torch.randn(256, clone.config.n_inputs) * clone.input_std + clone.input_mean
    gaps = []
    for anchor in (0.0, 100.0):
        trainer = _trainer(clone, env, PPOConfig(anchor=anchor, anchor_decay=1.0, lr=3e-3))
        trainer.run_episodes()
        with torch.no_grad():
            gaps.append((trainer.actors()[0](x) - clone.eval()(x)).abs().mean().item())
    assert gaps[1] < 0.5 * gaps[0]


def test_the_central_value_sees_each_robots_observation_and_the_global_state(grid_actor):
    """``value_input="central"`` (MAPPO): the value network's input is the observation beside the global state
    (``state_bounds``), the actor's is unchanged, and the trainer hands the learner the states."""
    from experiments.studies.memory import grid_actor as memory_grid_actor
    from experiments.studies.memory import memory_envs
    from odor_marl.world.core import state_bounds

    env, _ = memory_envs("search_team_v0", 0.1, 75.0)
    actor = memory_grid_actor(env, 4, 0)
    run = TrainConfig(episodes=16, snapshot_every=8, worlds=4, reuse_plume=False, algorithm="ppo")
    trainer = Trainer(actor, env, PPOConfig(value_input="central"), run)
    member = trainer.learner.members[0]
    assert trainer.learner.needs_state and env.n_robots > 1
    assert member.value.net[0].in_features == actor.config.n_inputs + state_bounds(env)[0].size
    trainer.run_episodes()
    assert np.isfinite(trainer.histories[0]["value_loss"]).all() and len(trainer.histories[0]["value_loss"]) == 1
