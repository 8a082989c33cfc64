"""Runs as a batch dimension: ``StackedDDPG`` and ``Trainer`` against the reference update and loop of one run.

One run in a stack is its lone run bit for bit; in a stack of several, each run follows its lone run to
1e-6 over its first 100+ learning steps, and is the same whatever its companions."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from oracles import ReferenceTrainer, reference_ddpg_update

from mcofis.algorithms.ddpg import DDPG, DDPGConfig, StackedDDPG, critic_pass
from mcofis.model import MCOTSK, MCOTSKConfig, mcotsk_pass
from mcofis.trainer import TrainConfig, Trainer
from odor_marl import make_config

PAPER_OBS = ("concentration", "concentration_change")
OPTIONS = {  # DDPG variants of the ablations, each through the stacked update
    "paper": DDPGConfig(),
    "td3": DDPGConfig(twin_critics=True, policy_delay=2, target_noise=0.2, actor_delay=5),
    "mlp standardised": DDPGConfig(critic="mlp", hidden=16, critic_input="standardised"),
    "anchored": DDPGConfig(anchor=0.4),
}


def _actor(seed: int, **model) -> MCOTSK:
    torch.manual_seed(100 + seed)
    actor = MCOTSK(MCOTSKConfig(**model))
    actor.init_grid()
    return actor.eval()


def _learner(seed: int, config: DDPGConfig, **model) -> DDPG:
    """A DDPG with 300 random transitions of its own."""
    learner = DDPG(_actor(seed, **model), config, seed=seed)
    rng = np.random.default_rng(seed)
    n = 300
    learner.buffer.add((5 * rng.standard_normal((n, 2))).astype(np.float32),
                       rng.uniform(-1, 1, (n, 3)).astype(np.float32),
                       rng.standard_normal(n).astype(np.float32), (5 * rng.standard_normal((n, 2))).astype(np.float32),
                       (rng.random(n) < 0.1).astype(np.float32))  # fmt: skip
    return learner


def _lone_updates(learners: list[DDPG], active: np.ndarray) -> None:
    """Each learner's reference update where active, its DropRule from torch's global generator seeded by its
    own seed."""
    for row in active:
        for k, learner in enumerate(learners):
            if row[k]:
                torch.set_rng_state(learner._torch_rng)
                reference_ddpg_update(learner)
                learner._torch_rng = torch.get_rng_state()


def _states_equal(a, b, atol: float = 0.0) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_states_equal(a[k], b[k], atol) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_states_equal(x, y, atol) for x, y in zip(a, b, strict=True))
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b) if atol == 0 else torch.allclose(a, b, rtol=0, atol=atol)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


def _run(seeds: list[int], config: DDPGConfig, steps: int, pattern: np.ndarray | None = None, **model):
    lone = [_learner(s, config, **model) for s in seeds]
    for s, learner in zip(seeds, lone, strict=True):
        torch.manual_seed(s)
        learner._torch_rng = torch.get_rng_state()
    generators = [torch.Generator().manual_seed(s) for s in seeds]
    stacked = StackedDDPG([_learner(s, config, **model) for s in seeds], generators)
    active = np.ones((steps, len(seeds)), bool) if pattern is None else pattern
    _lone_updates(lone, active)
    for row in active:
        stacked.update(row)
    return lone, stacked


@pytest.mark.parametrize("name", OPTIONS)
def test_a_stack_of_one_is_its_lone_learner_bit_for_bit(name):
    lone, stacked = _run([3], OPTIONS[name], 120)
    assert _states_equal(lone[0].state_dict(), stacked.members[0].state_dict())


@pytest.mark.parametrize("name", OPTIONS)
def test_each_member_of_a_stack_follows_its_lone_learner_for_100_updates(name):
    """Members wait at random (a run whose episode ended): masked Adam, counters and streams stay per member."""
    pattern = np.random.default_rng(1).random((140, 3)) < 0.8
    lone, stacked = _run([0, 1, 2], OPTIONS[name], 140, pattern)
    for k in range(3):
        a, b = lone[k].state_dict(), stacked.members[k].state_dict()
        assert a["learn_steps"] == b["learn_steps"] == pattern[:, k].sum() >= 100
        assert a["rng"] == b["rng"]
        nets = ("actor", "critics", "actor_targ", "critics_targ")
        assert _states_equal({n: a[n] for n in nets}, {n: b[n] for n in nets}, atol=1e-6)
        assert not _states_equal(a, b)  # not bit for bit: vectorised


@pytest.mark.slow
def test_a_member_learns_the_same_whatever_its_companions():
    _, three = _run([0, 1, 2], DDPGConfig(), 150)
    _, two = _run([5, 0], DDPGConfig(), 150)
    _, ten = _run([*range(10, 19), 0], DDPGConfig(), 150)
    assert _states_equal(three.members[0].state_dict(), two.members[1].state_dict())
    assert _states_equal(three.members[0].state_dict(), ten.members[9].state_dict())


@pytest.mark.parametrize("model", [{}, {"firing": "htsk", "layer_norm": False, "relu": False},
                                   {"consequent": "mimo", "drop_rule": 0.5}])  # fmt: skip
def test_stacked_networks_compute_the_modules(model):
    actors = [_actor(s, **model) for s in range(3)]
    x = torch.from_numpy((4 * np.random.default_rng(0).standard_normal((3, 7, 2, 2))).astype(np.float32))
    u = torch.rand(3, 7, 2, actors[0].config.n_rules)
    params = [{**dict(a.named_parameters()), **dict(a.named_buffers())} for a in actors]
    stacked = {k: torch.stack([p[k] for p in params]) for k in params[0]}
    with torch.no_grad():
        out = mcotsk_pass(stacked, x, actors[0].config, stacked=True)
        dropped = mcotsk_pass(stacked, x, actors[0].config, u, stacked=True)
        for k, actor in enumerate(actors):
            torch.testing.assert_close(out[k], actor(x[k]), rtol=0, atol=1e-6)
            actor.train()
            torch.testing.assert_close(dropped[k], actor(x[k], u[k]), rtol=0, atol=1e-6)
            actor.eval()
    learners = [DDPG(a, DDPGConfig(critic=kind), seed=k) for k, a in enumerate(actors) for kind in ("authors", "mlp")]
    for kind, group in (("authors", learners[0::2]), ("mlp", learners[1::2])):
        p = {k: torch.stack([dict(g.critics[0].named_parameters())[k] for g in group])
             for k, _ in group[0].critics[0].named_parameters()}  # fmt: skip
        s, a = x[:, :, 0], torch.rand(3, 7, 3)
        with torch.no_grad():
            q = critic_pass(p, s, a, kind, stacked=True)
            for k, g in enumerate(group):
                torch.testing.assert_close(q[k], g.critics[0](s[k], a[k]), rtol=0, atol=1e-6)


# ---------------------------------------------------------------------------------------- trainers
def _episodes(trainer, count: int):
    for _ in range(count):
        trainer.run_episodes()
    return trainer


def _trainers(seeds, search, ddpg, calls: int, **train) -> tuple[list[dict], Trainer]:
    """The states of reference trainers of ``seeds``, each run ``calls`` times in turn (their DropRule draws
    from torch's global generator, part of their state), then a Trainer of them all, run as often."""
    configs = [TrainConfig(seed=s, **train) for s in seeds]
    lone = [_episodes(ReferenceTrainer(_actor(c.seed), search, ddpg, c), calls).state_dict() for c in configs]
    return lone, _episodes(Trainer([_actor(c.seed) for c in configs], search, ddpg, configs), calls)


@pytest.mark.parametrize("case", ["paper", "per_agent"])
def test_one_run_of_the_trainer_is_the_reference_loop_bit_for_bit(case):
    if case == "paper":
        search, ddpg, train = make_config("paper", max_steps=20), DDPGConfig(learning_starts=32), {"worlds": 2}
    else:
        search = make_config("multi_4x2", observations=PAPER_OBS, n_neighbours=0, max_steps=12)
        ddpg, train = DDPGConfig(learning_starts=8, batch_size=8), {"sharing": "per_agent", "reuse_plume": False}
    (lone,), runs = _trainers([4], search, ddpg, 6 // train.get("worlds", 1), episodes=6, snapshot_every=2, **train)
    assert len(lone["history"]["critic_loss"]) > 20
    state = runs.run_state_dict(0)
    steps = state.pop("robot_steps")  # the oracle predates the counter: every episode's robots, at most max_steps
    assert 6 <= steps <= 6 * search.max_steps * search.n_robots
    assert _states_equal(lone, state)


def test_each_run_of_a_trainer_of_three_follows_its_reference_loop():
    """Three seeds in one process: episodes of different lengths (runs wait for the longest), 100+ learning
    steps each, every run within 1e-6 of its lone run."""
    search, ddpg = make_config("paper", max_steps=40), DDPGConfig(learning_starts=32)
    lone, runs = _trainers([0, 1, 2], search, ddpg, 4, episodes=4, snapshot_every=2)
    lengths = [len(t["history"]["critic_loss"]) for t in lone]
    assert min(lengths) >= 100 and len(set(lengths)) > 1
    for k, a in enumerate(lone):
        b = runs.run_state_dict(k)
        np.testing.assert_allclose(a["history"]["episode_reward"], b["history"]["episode_reward"], rtol=1e-6)
        nets = ("actor", "critics", "actor_targ", "critics_targ")
        for x, y in zip(a["learners"], b["learners"], strict=True):
            assert x["learn_steps"] == y["learn_steps"] and x["rng"] == y["rng"]
            assert _states_equal({n: x[n] for n in nets}, {n: y[n] for n in nets}, atol=1e-6)
        np.testing.assert_allclose(a["history"]["critic_loss"], b["history"]["critic_loss"], rtol=1e-4)


def test_runs_resume_exactly_and_only_together():
    search, ddpg = make_config("paper", max_steps=15), DDPGConfig(learning_starts=32)
    configs = [TrainConfig(seed=s, episodes=4) for s in (1, 2)]

    def runs() -> Trainer:
        return Trainer([_actor(c.seed) for c in configs], search, ddpg, configs)

    whole, first = _episodes(runs(), 4), _episodes(runs(), 2)
    saved = [first.run_state_dict(k) for k in range(2)]
    torch.manual_seed(12345)  # whatever happened in between
    resumed = runs()
    resumed.load_run_state_dicts(saved)
    _episodes(resumed, 2)
    for k in range(2):
        assert _states_equal(resumed.run_state_dict(k), whole.run_state_dict(k))
    with pytest.raises(ValueError, match="one episode"):
        resumed.load_run_state_dicts([saved[0], whole.run_state_dict(1)])


def test_runs_trained_together_differ_in_their_seed_only():
    search = make_config("paper", max_steps=15)
    with pytest.raises(ValueError, match="seed only"):
        Trainer([_actor(0), _actor(1)], search, None, [TrainConfig(seed=0), TrainConfig(seed=1, worlds=2,
                                                                                             episodes=2)])  # fmt: skip


def test_a_saved_actor_of_a_stacked_run_holds_its_own_weights_only(tmp_path):
    """The members' networks are views into one storage of every run; an actor file takes a copy of its own."""
    configs = [TrainConfig(seed=s, episodes=1) for s in range(3)]
    trainer = Trainer([_actor(c.seed) for c in configs], make_config("paper", max_steps=5), None, configs)
    trainer.actors(1)[0].save(tmp_path / "run1.pt")
    _actor(1).save(tmp_path / "lone.pt")  # a name as long: the zip records it
    assert (tmp_path / "run1.pt").stat().st_size == (tmp_path / "lone.pt").stat().st_size
    saved = MCOTSK.load(tmp_path / "run1.pt").state_dict()
    assert _states_equal(dict(saved), dict(trainer.actors(1)[0].state_dict()))
