"""The learner seam: the registry (``mcofis.config.LEARNERS``), ``TrainConfig.algorithm``, each learner's
``Learner`` methods, the exploration distribution and ``odor-marl train --algorithm``."""

from __future__ import annotations

import importlib
import json

import numpy as np
import pytest
import torch

from mcofis.algorithms.learner import Learner
from mcofis.config import LEARNERS, DDPGConfig, PPOConfig, TrainConfig, learner_section
from mcofis.trainer import Trainer
from odor_marl import make_config


def test_every_registered_learner_is_a_learner_and_names_its_section(grid_actor):
    search = make_config("paper", max_steps=5)
    for name, (config_type, factory) in LEARNERS.items():
        if isinstance(factory, str):  # the library's own are named, loaded on first use
            module, function = factory.split(":")
            factory = getattr(importlib.import_module(module), function)
        run = TrainConfig(algorithm=name, worlds=32, episodes=32, snapshot_every=32)  # ES: 2 x pairs | worlds
        learner = factory([grid_actor()], search, config_type(), [run], None)
        missing = [m for m in dir(Learner) if not m.startswith("_") and not hasattr(learner, m)]
        assert not missing, (name, missing)
        assert all(hasattr(learner, a) for a in ("groups", "STEP_STATS", "EPISODE_STATS", "needs_state")), name
        assert learner_section(name) == config_type.__name__.removesuffix("Config").lower()
    assert learner_section("ddpg") == "ddpg" and learner_section("maddpg") == "ddpg"
    assert {"ddpg", "maddpg", "ppo", "es"} <= set(LEARNERS)
    assert learner_section("ppo") == "ppo" and learner_section("es") == "es"


def test_an_unknown_learner_or_a_foreign_config_is_refused_by_name(grid_actor):
    with pytest.raises(ValueError, match="algorithm = 'sac' is not one of"):
        TrainConfig(algorithm="sac")
    with pytest.raises(ValueError, match="algorithm"):
        learner_section("sac")
    with pytest.raises(ValueError, match="algorithm = 'ddpg' takes a DDPGConfig, not a TrainConfig"):
        Trainer(grid_actor(), make_config("paper", max_steps=5), TrainConfig(), TrainConfig())


def test_maddpg_trains_one_run_at_a_time(grid_actor):
    search = make_config("paper", max_steps=5)
    configs = [TrainConfig(seed=s, algorithm="maddpg") for s in (0, 1)]
    with pytest.raises(ValueError, match="one run at a time"):
        Trainer([grid_actor(0), grid_actor(1)], search, None, configs)


@pytest.mark.parametrize("algorithm", ["ddpg", "maddpg", "ppo"])
def test_the_exploration_distribution_is_the_noise_explore_draws(algorithm, grid_actor):
    """``distribution``: N(act(obs), std^2) per action (DDPG's noise std; PPO's learned log-std); ``explore``
    draws from it (the env then clips to [-1, 1]): with std 0.05 around the grid actor's actions the clip is
    rare, and 4,000 draws match its mean and std."""
    config = PPOConfig(log_std=float(np.log(0.05))) if algorithm == "ppo" else DDPGConfig(noise_std=0.05,
                                                                                         noise_min=0.05)  # fmt: skip
    trainer = Trainer(grid_actor(), make_config("paper"), config, TrainConfig(algorithm=algorithm))
    obs = np.array([[[2.0, 0.5]]], np.float32)  # (B = 1, n = 1, D = 2)
    mean = trainer.learner.act(obs[None])[0]
    dist = trainer.learner.distribution(0, torch.from_numpy(obs))
    np.testing.assert_allclose(dist.mean.detach().numpy(), mean, rtol=0, atol=1e-7)
    np.testing.assert_allclose(dist.stddev.detach().numpy(), 0.05, rtol=1e-6)
    assert (np.abs(mean) < 0.8).all()
    draws = np.stack([trainer.learner.explore(0, mean) for _ in range(4000)])
    np.testing.assert_allclose(draws.mean(0), mean, atol=0.004)  # 4 standard errors of 0.05 / sqrt(4000)
    np.testing.assert_allclose(draws.std(0), 0.05, rtol=0.06)


def test_the_train_command_runs_the_learner_it_names(tmp_path):
    from experiments.cli import main

    out = tmp_path / "maddpg"
    assert main(["train", "--algorithm", "maddpg", "--episodes", "2", "--set", "max_steps=10", "--out", str(out)]) == 0
    saved = json.loads((out / "config.json").read_text())
    assert saved["train"]["algorithm"] == "maddpg" and saved["ddpg"] == json.loads(json.dumps(DDPGConfig().__dict__))
    from experiments.training import CHECKPOINT_FILE, CHECKPOINT_VERSION
    from odor_marl.io import load_tensors

    (learner,) = load_tensors(out / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION)["trainer"]["learners"]
    assert "critic" in learner and "critics" not in learner  # MADDPG's central critic, not DDPG's


def test_a_run_saved_before_the_registry_resumes_as_ddpg(tmp_path, capsys):
    """Runs written before ``train.algorithm`` existed were DDPG: their config lacks the field and resumes."""
    from experiments.cli import main
    from experiments.training import CHECKPOINT_FILE, CHECKPOINT_VERSION
    from odor_marl.io import load_tensors, save_tensors

    out, args = tmp_path / "old", ["train", "--set", "max_steps=10", "--out", str(tmp_path / "old")]
    assert main([*args, "--episodes", "2"]) == 0
    config = json.loads((out / "config.json").read_text())
    del config["train"]["algorithm"]
    (out / "config.json").write_text(json.dumps(config))
    payload = load_tensors(out / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION)
    del payload["config"]["train"]["algorithm"]
    save_tensors(out / "checkpoint.pt", CHECKPOINT_FILE, CHECKPOINT_VERSION, payload)
    assert main([*args, "--episodes", "3", "--resume"]) == 0
    assert len((out / "rewards.csv").read_text().splitlines()) == 1 + 3
    maddpg = ["train", "--set", "max_steps=10", "train.algorithm=maddpg", "--out", str(out), "--episodes", "4"]
    assert main([*maddpg, "--resume"]) == 2  # not the same run
    assert "train.algorithm: 'ddpg' -> 'maddpg'" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["ppo", "es"])
def test_the_train_command_resumes_ppo_and_es_exactly_and_writes_an_actor_evaluate_reads(algorithm, tmp_path):
    """``odor-marl train --algorithm ppo|es``: 8 episodes then a resumed 8 more give the actor of 16 in one go;
    its ``actor.pt`` is what ``odor-marl evaluate`` and ``odor-marl rules`` read."""
    from experiments.cli import main
    from mcofis.model import MCOTSK

    common = ["train", "--algorithm", algorithm, "--set", "max_steps=12", "train.worlds=4", "train.snapshot_every=4"]
    common += ["es.pairs=2"] if algorithm == "es" else []
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    assert main([*common, "--episodes", "16", "--out", str(whole)]) == 0
    assert main([*common, "--episodes", "8", "--out", str(parts)]) == 0
    assert main([*common, "--episodes", "16", "--out", str(parts), "--resume"]) == 0
    a, b = MCOTSK.load(whole / "actor.pt"), MCOTSK.load(parts / "actor.pt")
    for x, y in zip(a.state_dict().values(), b.state_dict().values(), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
    assert (whole / "learning.csv").read_text() == (parts / "learning.csv").read_text()
    evaluate = ["evaluate", "--policies", str(whole / "actor.pt"), "--trials", "4", "--out", str(tmp_path / "ev")]
    assert main(evaluate) == 0
    assert main(["rules", str(whole / "actor.pt")]) == 0
