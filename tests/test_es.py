"""Evolution strategies (``mcofis.algorithms.es``): the fitness shaping and the antithetic gradient against
known answers on a quadratic, the first Adam step, common random numbers, and a toy run on a benchmark task."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from mcofis.algorithms.es import ESMember, centred_ranks, es_gradient
from mcofis.config import ESConfig, TrainConfig
from mcofis.trainer import Trainer


def test_centred_ranks():
    np.testing.assert_allclose(centred_ranks(np.array([3.0, -1.0, 10.0, 0.0, 2.0])), [0.25, -0.5, 0.5, -0.25, 0.0])


def test_the_antithetic_gradient_of_a_quadratic_is_exact():
    """F(theta) = -|theta - c|^2: F(theta + s e) - F(theta - s e) = -4 s (theta - c).e, so with the perturbations
    sqrt(D) times the unit vectors (sum e e^T / n = I) the estimate is the gradient -2 (theta - c), for any s."""
    rng = np.random.default_rng(0)
    theta, c, d = rng.normal(size=5), rng.normal(size=5), 5

    def f(x):
        return -((x - c) ** 2).sum(-1)

    for sigma in (0.01, 0.5):
        eps = np.sqrt(d) * np.eye(d)
        grad = es_gradient(eps, f(theta + sigma * eps), f(theta - sigma * eps), sigma)
        np.testing.assert_allclose(grad, -2 * (theta - c), rtol=1e-9)
    # Random perturbations: unbiased, so 20,000 pairs land within a few standard errors of it.
    eps = rng.standard_normal((20_000, d))
    grad = es_gradient(eps, f(theta + 0.1 * eps), f(theta - 0.1 * eps), 0.1)
    np.testing.assert_allclose(grad, -2 * (theta - c), atol=0.1)


def test_a_generation_steps_the_actor_by_adam_on_the_ranked_gradient(grid_actor):
    """Fitness = -|theta_i - c|^2 of each perturbed parameter vector: the first Adam step moves every parameter
    by lr against the sign of the ranked gradient (Adam's first step is lr * g / |g|), toward c."""
    actor = grid_actor()
    member = ESMember(actor, ESConfig(pairs=8, sigma=0.1, lr=0.01), seed=0, worlds=16)
    theta = member.theta.detach().double().numpy().copy()
    c = theta + 1.0
    pop = theta + 0.1 * member.eps
    member.fitness = -((pop - c) ** 2).sum(-1)  # one world per perturbation
    shaped = centred_ranks(member.fitness)
    expected = theta + 0.01 * np.sign(es_gradient(member.eps[:8], shaped[:8], shaped[8:], 0.1))
    member.learn()
    new = torch.nn.utils.parameters_to_vector(member.actor.parameters()).detach().double().numpy()
    np.testing.assert_allclose(new, expected, atol=1e-6)
    assert np.abs(new - c).sum() < np.abs(theta - c).sum()


def test_every_perturbation_meets_the_same_episodes_and_the_population_acts_in_one_pass(memory_clone):
    clone, env = memory_clone
    run = TrainConfig(episodes=64, snapshot_every=16, worlds=16, reuse_plume=False, algorithm="es", seed=2)
    trainer = Trainer(copy.deepcopy(clone), env, ESConfig(pairs=4), run)
    seeds = trainer.learner.world_seeds(2, 0, 16)
    assert len(set(seeds)) == 2 and (seeds.reshape(8, 2) == seeds[:2]).all()  # E = 2 episodes per perturbation
    member = trainer.learner.members[0]
    obs = np.random.default_rng(0).normal(size=(16, 1, clone.config.n_inputs)) * 0.5
    obs = obs * clone.input_std.numpy() + clone.input_mean.numpy()
    together = member.explore(obs)
    for i in (0, 5):  # perturbation i acts in worlds 2i, 2i + 1 as a lone copy of the actor with its parameters
        lone = copy.deepcopy(clone).eval()
        flat = member.theta.detach() + member.config.sigma * torch.from_numpy(member.eps[i]).float()
        torch.nn.utils.vector_to_parameters(flat, lone.parameters())
        with torch.no_grad():
            single = lone(torch.from_numpy(obs[2 * i : 2 * i + 2].astype(np.float32))).numpy()
        np.testing.assert_allclose(together[2 * i : 2 * i + 2], single, atol=1e-6)


def test_es_from_a_clone_runs_on_a_benchmark_task_and_resumes_exactly(memory_clone):
    clone, env = memory_clone
    run = TrainConfig(episodes=10**4, snapshot_every=16, worlds=16, reuse_plume=False, algorithm="es", seed=2)
    trainer = Trainer(copy.deepcopy(clone), env, ESConfig(pairs=4), run)
    trainer.run_episodes()
    state = copy.deepcopy(trainer.run_state_dict())  # a checkpoint: the live tensors go on changing
    trainer.run_episodes()
    history = trainer.histories[0]
    assert len(history["fitness_mean"]) == 2 and history["fitness_best"][0] >= history["fitness_mean"][0]
    again = Trainer(copy.deepcopy(clone), env, ESConfig(pairs=4), run)
    again.load_run_state_dicts([state])
    again.run_episodes()
    for a, b in zip(again.actors()[0].state_dict().values(), trainer.actors()[0].state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    with pytest.raises(ValueError, match="worlds = 10 must be a multiple of 2 x es.pairs = 8"):
        Trainer(clone, env, ESConfig(pairs=4), TrainConfig(episodes=10, snapshot_every=10, worlds=10, algorithm="es"))
