"""The whole pipeline at toy sizes: every artefact, a well-formed report, the cache, and resume after a kill."""

from __future__ import annotations

import json

import pytest

from experiments.paper.reproduce import default_tree, reproduce
from experiments.settings import apply
from mcofis.trainer import Trainer

TOY = apply(default_tree(), {"teacher_trials": 4, "episodes": 4, "snapshot_every": 2, "test_trials": 8,
                             "ceiling_trials": 4})


def _quiet(*_):
    pass


@pytest.mark.slow
def test_pipeline_writes_every_artefact_and_caches(tmp_path):
    report = reproduce(tmp_path, seeds=2, tree=TOY, log=_quiet)
    text = report.read_text()
    for label in ("teacher", "supervised only", "supervised + RL", "RL only", "Upwind", "Straight"):
        assert f"| {label} |" in text
    assert "paired t-test" in text and "+-" in text  # two seeds: intervals and the paired test
    assert text.count("reproduced**") + text.count("not tested**") == 5  # a verdict per observation
    for seed in (0, 1):
        d = tmp_path / f"seed_{seed}"
        for f in (
            "teacher_data/teacher_data.npz",
            "supervised/actor.pt",
            "supervised/fig3_loss.png",
            "supervised_rl/fig4_rewards.png",
            "supervised_rl/snapshots/actor_ep0004.pt",
            "rl_only/snapshots/actor_ep0004.pt",
            "evaluation/metrics.json",
            "evaluation/trials.csv",
            "evaluation/fig2_plume.png",
            "evaluation/fig5_models.png",
            "evaluation/fig6_trajectory.png",
        ):
            assert (d / f).exists(), f
        models = json.loads((d / "evaluation" / "metrics.json").read_text())["metrics"]
        assert list(models) == ["teacher", "upwind", "straight", "blind levy", "blind direct", "blind wind",
                                "snapshot 0", "snapshot 2", "snapshot 4", "RL only", "teacher, odour-blind",
                                "snapshot 0, odour-blind", "snapshot 4, odour-blind", "RL only, odour-blind"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["table"]) == {"teacher", "supervised only", "supervised + RL", "RL only", "Upwind", "Straight"}
    assert set(summary["odour_use"]) == {"teacher", "supervised only", "supervised + RL", "RL only"}
    assert summary["blind_ceiling"]["model"] in models and "**Blind ceiling**" in text
    assert (tmp_path / "fig_learning_curve.png").exists() and len(summary["curve"]["episodes"]) == 3
    stamp = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*.pt")}
    reproduce(tmp_path, seeds=2, tree=TOY, log=_quiet)  # everything cached: nothing is rewritten
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*.pt")} == stamp


@pytest.mark.slow
@pytest.mark.parametrize("runs_per_process", [1, 10])
def test_a_killed_run_resumes_to_the_same_result(tmp_path, monkeypatch, runs_per_process):
    reproduce(tmp_path / "whole", seeds=1, tree=TOY, log=_quiet, runs_per_process=runs_per_process)
    original = Trainer.run_episodes

    def killed(self):
        if self.episode == 2:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(Trainer, "run_episodes", killed)
    with pytest.raises(KeyboardInterrupt):
        reproduce(tmp_path / "cut", seeds=1, tree=TOY, log=_quiet, runs_per_process=runs_per_process)
    monkeypatch.setattr(Trainer, "run_episodes", original)
    reproduce(tmp_path / "cut", seeds=1, tree=TOY, log=_quiet, runs_per_process=runs_per_process)
    whole = json.loads((tmp_path / "whole" / "seed_0" / "evaluation" / "metrics.json").read_text())["metrics"]
    cut = json.loads((tmp_path / "cut" / "seed_0" / "evaluation" / "metrics.json").read_text())["metrics"]
    assert whole == cut


@pytest.mark.slow
def test_a_stacked_seed_gives_the_same_numbers_in_any_group_and_its_own_cache(tmp_path):
    """Seeds 0 and 1 stacked together (four runs) or each with its own two arms: the same actors. Training
    them alone (runs_per_process = 1) is the lone learner's arithmetic: other numbers, and a cache of its own."""
    reproduce(tmp_path / "together", seeds=2, tree=TOY, log=_quiet, runs_per_process=4)
    reproduce(tmp_path / "pairs", seeds=2, tree=TOY, log=_quiet, runs_per_process=2)
    for seed in (0, 1):
        for arm in ("supervised_rl", "rl_only"):
            a, b = (tmp_path / d / f"seed_{seed}" / arm / "actor.pt" for d in ("together", "pairs"))
            assert a.read_bytes() == b.read_bytes()
    stamp = (tmp_path / "pairs" / "seed_0" / "rl_only" / "actor.pt").read_bytes()
    reproduce(tmp_path / "pairs", seeds=2, tree=TOY, log=_quiet, runs_per_process=1)  # not the stacked cache
    assert (tmp_path / "pairs" / "seed_0" / "rl_only" / "actor.pt").read_bytes() != stamp
