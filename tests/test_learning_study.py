"""``odor-marl study learning`` at toy size: every arm trains and is judged, its curves and actors are written,
and a second run reads its units back."""

from __future__ import annotations

import json

import pytest

from experiments.studies.learning import ARMS, LearningConfig


@pytest.mark.slow
def test_the_learning_study_at_toy_size_runs_every_arm_and_resumes(tmp_path, capsys):
    from experiments.cli import main
    from mcofis.model import MCOTSK

    out = tmp_path / "learning"
    args = ["study", "learning", "--quick", "--out", str(out), "--set", "learning.seeds=1",
            f"learning.benchmark={tmp_path / 'none'}"]  # fmt: skip
    assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    task = summary["tasks"]["search_lateral_v0"]
    assert set(task["rows"]) == {"teacher", *ARMS} - {"dagger + ppo (central value)"}  # a one-robot task
    assert set(task["verdicts"]) == {"dagger + ddpg (paper)", "dagger + ddpg (horizon)", "dagger + ppo", "dagger + es"}
    for arm, curve in task["curves"].items():  # start, then the points of the budget, robot-steps rising
        steps = curve["robot_steps"]
        assert steps[0] == 0 and steps == sorted(steps) and len(steps) >= 2, arm
        assert all(0 <= s <= 1 for s in curve["success"]), arm
    unit = json.loads((out / "search_lateral_v0" / "seed_0" / "unit.json").read_text())
    assert unit["dagger"][0]["round"] == 0 and unit["curves"]["dagger + ppo"][-1]["robot_steps"] >= 600
    MCOTSK.load(out / "search_lateral_v0" / "seed_0" / "arms" / "dagger___ppo" / "actor.pt")
    assert (out / "curves_search_lateral_v0.png").stat().st_size > 0
    assert "target **" in (out / "report.md").read_text()
    before = (out / "search_lateral_v0" / "seed_0" / "unit.json").read_bytes()
    assert main(args) == 0  # the units are read back, not trained again
    assert (out / "search_lateral_v0" / "seed_0" / "unit.json").read_bytes() == before
    arms = out / "search_lateral_v0" / "seed_0" / "arms"
    trained = {p: p.stat().st_mtime_ns for p in arms.glob("*/result.json")}
    assert main([*args, "learning.test_trials=12"]) == 0  # other test trials: the unit again, no arm retrained
    assert {p: p.stat().st_mtime_ns for p in arms.glob("*/result.json")} == trained
    assert len(json.loads((out / "search_lateral_v0" / "seed_0" / "unit.json").read_text())["outcomes"]["bc"]) == 12


def test_the_learning_settings_are_checked_by_name():
    with pytest.raises(ValueError, match="arms"):
        LearningConfig(arms=("dagger + sac",))
    with pytest.raises(ValueError, match="tasks = 'paper' is not one of"):  # the reference task; paper_calibrated is
        LearningConfig(tasks=("paper",))
    with pytest.raises(ValueError, match="budget"):
        LearningConfig(budget=0)
