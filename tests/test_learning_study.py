"""``odor-marl study learning`` at toy size: every arm trains and is judged, its curves and actors are written,
and a second run reads its units back."""

from __future__ import annotations

import json

import pytest

from experiments.studies.learning import learners_env
from experiments.studies.learning_config import ARMS, LearningConfig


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
    assert set(task["verdicts"]) == {"dagger + ddpg (paper)", "dagger + ddpg (horizon)", "dagger + ddpg (anchored)",
                                     "dagger + ppo", "dagger + es"}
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
    assert main([*args, "learning.test_trials=12"]) == 2  # other settings: refused without --overwrite
    assert main([*args, "learning.test_trials=12", "--overwrite"]) == 0  # the unit again, no arm retrained
    assert {p: p.stat().st_mtime_ns for p in arms.glob("*/result.json")} == trained
    assert len(json.loads((out / "search_lateral_v0" / "seed_0" / "unit.json").read_text())["outcomes"]["bc"]) == 12


def test_the_learning_settings_are_checked_by_name():
    with pytest.raises(ValueError, match="arms"):
        LearningConfig(arms=("dagger + sac",))
    with pytest.raises(ValueError, match="tasks = 'paper' is not one of"):  # the reference task; paper_calibrated is
        LearningConfig(tasks=("paper",))
    with pytest.raises(ValueError, match="budget"):
        LearningConfig(budget=0)
    with pytest.raises(ValueError, match="reward"):
        LearningConfig(reward="sparse")
    with pytest.raises(ValueError, match="ddpg_anchor"):
        LearningConfig(ddpg_anchor=0)
    with pytest.raises(ValueError, match="turn_loss"):
        LearningConfig(turn_loss="huber")


def test_with_no_early_exit_leaving_the_area_costs_every_steps_penalty():
    """On ``search_team_v0`` (120 steps, -1 a step, -10 for leaving in Eq. 14 as the task sets it) a robot that
    walks straight out of the area gets -120 instead of -10 on its last step; nothing else changes."""
    import numpy as np

    from odor_marl import SearchCore
    from odor_marl.world.actions import direct_action
    from odor_marl.world.config import make_config
    from odor_marl.world.core import LEFT

    paper = make_config("search_team_v0", action_model="direct")
    ours = learners_env(paper, "no early exit")
    assert learners_env(paper, "paper") is paper and ours.boundary_penalty == -120.0
    assert {k for k, v in ours.to_dict().items() if paper.to_dict()[k] != v} == {"boundary_penalty"}
    last = {}
    for name, config in (("paper", paper), ("ours", ours)):
        core = SearchCore(config, 1)
        core.reset(np.array([3]))
        out = direct_action(np.full((1, 2), -np.pi / 2), np.ones((1, 2)))  # turn towards -y, full steps: out
        last[name] = np.zeros((1, 2))  # each robot's reward on the step it left
        for _ in range(60):
            running = core.status != LEFT
            _, reward, _, _ = core.step(out)
            last[name] = np.where(running & (core.status == LEFT), reward, last[name])
            out = direct_action(np.zeros((1, 2)), np.ones((1, 2)))
            if (core.status == LEFT).all():
                break
    assert (core.status == LEFT).all() and np.allclose(last["paper"], -10.0) and np.allclose(last["ours"], -120.0)


def test_without_shaping_a_step_pays_the_step_penalty_alone_wherever_the_odour_is():
    """Upwind into the plume in the paper world: Eq. 14 pays -1 + C / C0 * cos (above -1 in odour), the
    "no early exit, no shaping" reward exactly -1 on every step that neither finds the source nor leaves."""
    import numpy as np

    from odor_marl import SearchCore
    from odor_marl.world.actions import direct_action
    from odor_marl.world.config import make_config
    from odor_marl.world.core import RUNNING

    paper = make_config("paper", action_model="wind")  # action (0, 1): straight upwind, a full step
    ours = learners_env(paper, "no early exit, no shaping")
    assert ours.reward == "no shaping" and ours.boundary_penalty == paper.step_penalty * paper.max_steps
    assert {k for k, v in ours.to_dict().items() if paper.to_dict()[k] != v} == {"boundary_penalty", "reward"}
    rewards = {}
    for name, config in (("paper", paper), ("ours", ours)):
        core = SearchCore(config, 8)
        core.reset(np.arange(8))
        got = []
        for _ in range(40):
            running = core.status == RUNNING
            _, reward, _, _ = core.step(direct_action(np.zeros((8, 1)), np.ones((8, 1))))
            got.append(np.where(running & (core.status == RUNNING), reward, np.nan))  # ordinary steps only
        rewards[name] = np.array(got)
    ordinary = np.isfinite(rewards["ours"])
    assert ordinary.sum() > 100 and np.array_equal(rewards["ours"][ordinary], np.full(ordinary.sum(), -1.0))
    assert (rewards["paper"][np.isfinite(rewards["paper"])] > -1.0).any()  # the shaping term paid somewhere


def test_the_training_plumes_are_the_live_plumes_of_the_training_seeds_cycled(tmp_path):
    """Episode e of seed s on a bank of M replays the live plume of training realisation (s * 10^6 + e) mod M,
    with the episode's own start; 0 realisations keep the live plume; a second call reuses the bank."""
    from dataclasses import replace

    import numpy as np

    from experiments.studies.learning import training_env
    from odor_marl.seeds import TRAINING_OFFSET, training_seeds
    from odor_marl.world.config import make_config
    from odor_marl.world.core import SearchCore

    env = replace(make_config("search_lateral_v0"), max_steps=4)
    assert training_env(tmp_path, "t", env, LearningConfig(training_plumes=0)) is env
    banked = training_env(tmp_path, "t", env, LearningConfig(training_plumes=3))
    bank = tmp_path / "t" / "plumes_3" / "bank.json"
    assert banked.plume.model == f"bank:{bank.parent.resolve()}"
    written = bank.stat().st_mtime_ns
    assert training_env(tmp_path, "t", env, LearningConfig(training_plumes=3)) == banked
    assert bank.stat().st_mtime_ns == written
    seeds = training_seeds(2, 5, 4)  # realisations (2 * 10^6 + 5 + i) mod 3 = 1, 2, 0, 1
    replay, live = SearchCore(banked, batch_size=4), SearchCore(env, batch_size=4)
    with pytest.warns(UserWarning, match="holds the plumes of seeds"):
        obs = replay.reset(seed=seeds)
    assert np.array_equal(obs, live.reset(seed=seeds, plume_seed=TRAINING_OFFSET + np.array([1, 2, 0, 1])))
    action = np.full((4, 1, env.action_size), 0.3)
    for _ in range(3):
        assert all(np.array_equal(a, b) for a, b in zip(replay.step(action), live.step(action), strict=True))


@pytest.mark.parametrize("study", ["memory", "learning"])
@pytest.mark.parametrize("setting", ["tasks=5", "tasks=null", "tasks=[]", "tasks=[[search_lateral_v0]]",
                                     "benchmark=null", "benchmark=5", "benchmark=[1]"])  # fmt: skip
def test_a_study_refuses_settings_of_the_wrong_shape_before_any_work(tmp_path, capsys, study, setting):
    from experiments.cli import main

    section = "" if study == "memory" else "learning."
    assert main(["study", study, "--out", str(tmp_path / "out"), "--set", section + setting]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {setting.split('=')[0]} = " in err, err
    assert not (tmp_path / "out").exists()


def _unit(seed: int, rates: dict[str, float]) -> dict:
    """A hand-made learning-study unit on 100 test trials: each arm's success (and its masked twin at 10 %), the
    trial outcomes that give them, flat curves."""
    from experiments.judging import masked

    rates = {**rates, **{masked(a): 0.1 for a in rates}}
    curve = [{"robot_steps": s, "episodes": s, "success": 0.5, "return": -1.0} for s in (0, 10, 20)]
    return {"task": "toy", "seed": seed, "teacher": {"calibration_success": rates["teacher"]}, "pairs": 1,
            "bc_epochs": 1, "dagger": [{"round": 0}], "curves": {"dagger + ppo": curve}, "cem_history": [],
            "seconds_per_arm": {a: 1.0 for a in rates if a != "teacher"}, "seconds": 1.0,
            "success": rates, "outcomes": {a: [1] * round(100 * r) + [0] * (100 - round(100 * r))
                                           for a, r in rates.items()}}  # fmt: skip


@pytest.mark.parametrize("worst", [-0.04, -0.06])
def test_the_verdict_over_worlds_counts_a_learner_that_beats_clone_and_teacher_and_is_stable(tmp_path, worst):
    """20 hand-made seeds: PPO 10 points above its clone on every seed but one, which is ``worst`` below it. Above
    the clone and the teacher at p < 0.05 either way; stable only when no seed is more than 5 points below."""
    from experiments.studies.learning_report import arm_table, verdict_rows, verdict_table
    from odor_marl.io import write_json

    study = tmp_path / "study"
    write_json(study / "config.json", {"learning": {"benchmark": str(tmp_path / "none"), "test_trials": 100,
                                                    "reward": "no early exit"}})  # fmt: skip
    for s in range(20):
        clone = 0.40 + 0.01 * (s % 3)
        ppo = clone + (worst if s == 7 else 0.10)
        write_json(study / "toy" / f"seed_{s}" / "unit.json",
                   _unit(s, {"teacher": 0.45, "bc": clone, "dagger": clone, "dagger + ppo": ppo, "cem": 0.5}))
    (row,) = verdict_rows(study)
    assert row["world"] == "toy" and row["seeds"] == 20 and row["learner"] == "dagger + ppo"
    assert row["vs_clone"]["mean"] == pytest.approx((19 * 0.10 + worst) / 20) and row["vs_clone"]["p_value"] < 0.05
    assert row["vs_teacher"]["mean"] > 0 and row["vs_teacher"]["p_value"] < 0.05
    assert row["lowest_vs_clone"] == pytest.approx(worst)
    assert row["improves"] == (worst >= -0.05)
    assert row["reaches_ceiling"]  # the CEM at 50 %, PPO at about 50.2 %
    text = verdict_table([row])
    assert ("1 of 1 judged (toy)" in text) == (worst >= -0.05)
    with pytest.raises(ValueError, match="not a learning study"):
        verdict_rows(tmp_path)
    arms = {line.split(" | ")[0]: line for line in arm_table([study]).splitlines() if line.startswith("| ")}
    assert set(arms) == {"| arm", "| teacher", "| bc", "| dagger", "| dagger + ppo", "| cem"}
    margin = (19 * 0.10 + worst) / 20  # over a mean clone of 0.40 + 0.01 x (7 x 0 + 7 x 1 + 6 x 2) / 20 = 0.4095
    ppo = f"| dagger + ppo | {100 * (0.4095 + margin):.1f} (+{100 * margin:.1f}, p = "
    assert arms["| dagger + ppo"].startswith(ppo)


def test_the_study_report_says_when_the_ceiling_went_unchecked():
    """Without a CEM arm the report's verdict names the unchecked ceiling; with one it does not."""
    from experiments.studies.learning_report import markdown, summarise_task

    for arms, unchecked in (({}, True), ({"cem": 0.5}, False)):
        units = [_unit(s, {"teacher": 0.45, "bc": 0.40, "dagger": 0.40, "dagger + ppo": 0.50 + 0.01 * (s % 2), **arms})
                 for s in range(4)]  # fmt: skip
        text = markdown({"tasks": {"toy": summarise_task(units, None)}, "worlds_meeting_target": []},
                        LearningConfig(seeds=4))  # fmt: skip
        assert "dagger + ppo: target **met**" in text
        assert ("the ceiling unchecked" in text) == unchecked


def test_a_v1_task_is_fuzzy_infotaxis_the_teacher_space_aware_infotaxis_the_actor_on_the_belief(tmp_path):
    """On a v1 task the study's teacher is space-aware infotaxis at the detection threshold best on the calibration
    trials (cached), and the actor reads the belief at that same threshold with the direct action model; a run of
    the teacher leaves the env's belief and the teacher's equal (one belief, two readers)."""
    import numpy as np

    from experiments.studies.fuzzy_infotaxis import BELIEF_ACTOR
    from experiments.studies.learning import world
    from odor_marl.evaluation.controller import Sensed
    from odor_marl.world.belief import BELIEF_FEATURES
    from odor_marl.world.core import SearchCore
    from odor_marl.world.detection import THRESHOLDS

    cfg = LearningConfig(tasks=("search_far_v1",), calibration_trials=4, n_rules=3)
    w = world(tmp_path, "search_far_v1", cfg)
    threshold = w.about["params"][0]
    assert w.about["teacher"] == "space-aware infotaxis" and threshold in THRESHOLDS and w.about["candidates"] == 4
    assert w.teacher.space_aware and w.teacher.threshold == threshold == w.train.belief_threshold
    assert w.train.observations == BELIEF_ACTOR and w.train.action_model == w.actor.action_model == "direct"
    assert w.actor.n_rules == 3 and set(BELIEF_FEATURES) <= set(w.actor.input_names)
    assert w.train.source_region == w.test.source_region is not None and w.test.seed_offset == 1_000_000
    saved = (tmp_path / "search_far_v1" / "teacher.json").read_bytes()
    assert world(tmp_path, "search_far_v1", cfg).about == w.about  # read back, not tuned again
    assert (tmp_path / "search_far_v1" / "teacher.json").read_bytes() == saved
    core = SearchCore(w.train, batch_size=3)
    obs = core.reset(seed=5)
    w.teacher.reset(3, 1)
    for _ in range(12):
        obs, *_ = core.step(w.teacher.act(obs, Sensed.from_core(core)))
    w.teacher.act(obs, Sensed.from_core(core))  # the teacher takes in the last readings as it acts
    np.testing.assert_allclose(w.teacher.belief, core.belief.p, rtol=1e-12, atol=1e-300)
    assert w.grid_actor(0).config == w.actor
    assert w.whole_turns == (0,) and w.actor.output_names[0] == "turn" and w.train.max_turn == np.pi


def test_a_study_being_extended_by_arms_is_judged_on_the_arms_every_seed_has(tmp_path):
    """Seeds 0-1 with a CEM arm, seed 2 without (its unit from before the arm was added): the table and the
    verdict leave the CEM out instead of failing."""
    from experiments.studies.learning_report import arm_table, verdict_rows
    from odor_marl.io import write_json

    study = tmp_path / "study"
    write_json(study / "config.json", {"learning": {"benchmark": str(tmp_path / "none"), "test_trials": 100}})
    for s in range(3):
        rates = {"teacher": 0.45, "bc": 0.4, "dagger": 0.4, "dagger + ppo": 0.5} | ({"cem": 0.5} if s < 2 else {})
        write_json(study / "toy" / f"seed_{s}" / "unit.json", _unit(s, rates))
    rows = [line.split(" | ")[0] for line in arm_table([study]).splitlines() if line.startswith("| ")]
    assert rows == ["| arm", "| teacher", "| bc", "| dagger", "| dagger + ppo"]
    (row,) = verdict_rows(study)
    assert row["seeds"] == 3 and row["cem"] is None
