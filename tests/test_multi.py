"""The framework on several robots: a learning test with a known optimum for both sharing modes and the
centralised critic, and the multi-robot study at toy sizes (its worlds, resume, Ray = sequential)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.settings import apply
from experiments.studies.multi import MultiConfig, cell_envs, multi, run_units
from mcofis.algorithms.ddpg import DDPGConfig
from mcofis.trainer import TrainConfig, Trainer
from odor_marl import make_config
from odor_marl.evaluation.datasets import collect_pairs

TINY = {"robots": [1, 2], "sources": [1], "seeds": 1, "teacher_trials": 4, "episodes": 4, "worlds": 2,
        "test_trials": 6, "methods": ["teacher", "bc", "bc + iddpg (per robot)", "bc + maddpg"]}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("algorithm, sharing", [("ddpg", "shared"), ("ddpg", "per_agent"), ("maddpg", "per_agent")])
def test_two_robots_learn_the_known_optimum_of_a_one_step_task(algorithm, sharing, grid_actor):
    """One step in the analytic (Gaussian) plume, facing upwind in a uniform wind: the shaping reward is
    C / C_0 cos(turn), and the Levy turn is wrapped-Cauchy with E cos = alpha (Eq. 11), so alpha = 1 is the
    optimum whatever the other parameters. Every robot's actor must learn it (random actions: alpha ~ 0.5)."""
    search = make_config("paper", model="gaussian", n_robots=2, max_steps=1, start_x=(15.0, 20.0),
                         start_y=(-0.5, 0.5), reward_c0=0.5)  # fmt: skip
    actor = grid_actor(0)
    train = TrainConfig(episodes=2400, snapshot_every=2400, worlds=32, updates_per_step=20, sharing=sharing, seed=1,
                        algorithm=algorithm)  # fmt: skip
    trainer = Trainer(actor, search, DDPGConfig(learning_starts=64, actor_lr=1e-3, critic="mlp", hidden=32), train)
    while trainer.episode < train.episodes:
        trainer.run_episodes()
    obs = trainer.core.reset(seed=list(range(32)))
    alpha = np.concatenate(trainer.learner.act(np.stack([obs[:, g] for g in trainer.groups]))[..., 1], axis=1)
    assert alpha.shape == (32, 2) and (alpha > 0.9).all(), alpha.min()
    rewards = np.array(trainer.histories[0]["episode_reward"])
    assert rewards[-64:].mean() > rewards[:64].mean() + 1.0


def test_the_teacher_drives_every_robot_for_the_cloning_data():
    cfg = make_config("multi_4x2", observations=("concentration", "concentration_change"), n_neighbours=0)
    pairs = collect_pairs(__import__("baselines").FuzzyLevyTaxis(), cfg, trials=3, seed=0)
    assert set(pairs["robot"].tolist()) == {0, 1, 2, 3} and pairs["state"].shape[1] == 2


def test_the_one_robot_one_source_cell_is_the_reproductions_world():
    train, test = cell_envs(MultiConfig(), 1, 1)
    assert train == make_config("paper_calibrated") and test == make_config("paper_calibrated_test")
    four, _ = cell_envs(MultiConfig(), 4, 3)
    assert four.n_robots == 4 and four.plume.n_sources == 3 and four.max_steps == 180


@pytest.mark.slow
def test_the_study_resumes_and_ray_gives_the_same_results(tmp_path):
    from experiments.studies.multi import default_tree

    tree = apply(default_tree(), TINY)
    summary = multi(tmp_path / "seq", tree, log=lambda *_: None)
    assert set(summary["cells"]) == {"N1_K1", "N2_K1"}
    unit = tmp_path / "seq" / "N2_K1" / "seed_0" / "unit.json"
    stamp = unit.stat().st_mtime_ns
    assert multi(tmp_path / "seq", tree, log=lambda *_: None) == summary and unit.stat().st_mtime_ns == stamp
    assert (tmp_path / "seq" / "fig_multi_success.png").exists() and list((tmp_path / "seq").glob("episode_*.gif"))
    assert "every source found" in (tmp_path / "seq" / "report.md").read_text()
    pytest.importorskip("ray")
    ray_tree = apply(tree, {"backend": "ray"})
    units = run_units(tmp_path / "ray", ray_tree["multi"], ray_tree["ddpg"], log=lambda *_: None)
    for key, value in units.items():
        seq = json.loads((tmp_path / "seq" / f"N{key[0]}_K{key[1]}" / f"seed_{key[2]}" / "unit.json").read_text())
        assert value.pop("seconds") > 0 and seq.pop("seconds") > 0  # wall time, the one thing that may differ
        assert value == seq


def test_multi_report_on_hand_made_units():
    """summarise_multi over two seeds of hand-made units: means, t-intervals and pooled Wilson counts; the
    report sets the N = K = 1 cell beside a reproduction's pooled successes."""
    from experiments.studies.multi import MultiConfig
    from experiments.studies.multi_report import markdown, summarise_multi
    from odor_marl.evaluation.monte_carlo import wilson_interval

    def metrics(rate):
        steps = {"median": 20.0}
        return {"success_rate": rate, "sources_found_fraction": rate, "robot_success_rate": rate,
                "steps_to_first_source": steps, "steps_to_all_sources": steps, "distance_overhead": {"median": 1.1}}

    cfg = MultiConfig(robots=(1,), sources=(1,), seeds=2, methods=("teacher",), episodes=8, worlds=4, test_trials=4)
    units = {(1, 1, 0): {"metrics": {"teacher": metrics(0.5)}, "outcomes": {"teacher": [1, 0, 1, 0]}},
             (1, 1, 1): {"metrics": {"teacher": metrics(1.0)}, "outcomes": {"teacher": [1, 1, 1, 1]}}}  # fmt: skip
    summary = summarise_multi(units, cfg)
    teacher = summary["cells"]["N1_K1"]["teacher"]
    assert teacher["success"]["mean"] == 0.75
    # t(0.975, 1) s / sqrt(2) with s = 0.5 / sqrt(2), the std of (0.5, 1.0)
    assert np.isclose(teacher["success"]["ci_half"], 12.706 * 0.5 / 2, rtol=1e-3)
    assert teacher["pooled"]["successes"] == 6 and teacher["pooled"]["trials"] == 8
    assert np.allclose(teacher["pooled"]["ci"], wilson_interval(6, 8))
    pooled = {"successes": 862, "trials": 1000, "ci": [0.839, 0.882]}
    reproduction = {"summary": {"table": {"teacher": {"pooled": pooled}}},
                    "config": {"train": {"episodes": 360, "worlds": 1},
                               "reproduce": {"teacher_trials": 50, "test_trials": 200, "trials": "test"}}}  # fmt: skip
    text = markdown(summary, cfg, reproduction)
    assert "| teacher | 75.0 % (" in text and "86.2 % (83.9-88.2), 1000 trials (teacher)" in text
    assert "## distance overhead, K = 1" in text and "## steps to the last source, K = 1" in text
