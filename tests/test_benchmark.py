"""The benchmark's parts against known answers: tiled candidates equal separate runs, surge-and-cast's sweeps,
mirrored starts, the odour share and the blind ceiling, the tasks, and the command at toy size."""

from __future__ import annotations

import json

import numpy as np
import pytest

from baselines import FuzzyLevyTaxis, Straight, SurgeCast, Upwind
from baselines.constant import ConstantAction
from baselines.surge_cast import sweep_index
from experiments import tuning
from experiments.cli import main
from experiments.judging import BLIND, BlindGrids, masked
from experiments.studies.benchmark import ODOUR, POLICIES, QUICK, BenchmarkConfig, benchmark, blind_names, judge
from odor_marl.benchmark import SUITE, SUITE_V1
from odor_marl.evaluation.controller import OdourBlind, Sensed
from odor_marl.evaluation.monte_carlo import Trials, record_plume, run_trials
from odor_marl.world.actions import levy_action
from odor_marl.world.config import make_config
from odor_marl.world.core import SearchCore
from odor_marl.world.observations import odour_columns
from odor_marl.world.tasks import TASKS


@pytest.mark.slow
def test_a_tiled_batch_of_candidates_equals_each_candidate_run_alone():
    """C constant policies on T trials in one batch of C x T worlds over one recorded plume: bit-identical to
    C separate runs (common random numbers: the same plume, starts and Levy draws)."""
    config = make_config("paper_test", max_steps=30)
    params = np.array([[1.02, 1.0, 1.0], [2.0, 0.5, 0.3], [1.5, 0.9, 0.0]])
    plume = record_plume(config, 6, 4)
    together = run_trials(tuning.constant_levy(np.repeat(params, 6, axis=0)), config, 6, 4, plume=plume, copies=3)
    for c, row in enumerate(params):
        alone = run_trials(ConstantAction("levy", levy_action(*row)), config, 6, 4)
        for field in ("status", "steps", "path", "found_step"):
            assert np.array_equal(getattr(together, field)[6 * c: 6 * c + 6], getattr(alone, field)), field
    assert np.array_equal(run_trials(Upwind(), config, 6, 4).steps, run_trials(
        ConstantAction("levy", levy_action(1.02, 1.0, 1.0)), config, 6, 4).steps)  # Upwind is a constant action


def test_grids_have_the_documented_sizes_and_bounds():
    levy, direct, surge = tuning.levy_grid(), tuning.direct_grid(), tuning.surge_grid()
    assert levy.shape == (1331, 3) and direct.shape == (1460, 2) and surge.shape == (432, 5)
    assert levy[:, 0].min() == 1.02 and levy[:, 0].max() == 3.0 and set(levy[:, 1]) == set(np.linspace(0, 1, 11))
    assert direct[:, 0].min() == -np.pi and direct[:, 0].max() == np.pi and 0.0 in direct[:, 0]
    assert np.diff(np.unique(direct[:, 0])) == pytest.approx(np.radians(5.0))
    assert direct[:, 1].min() == pytest.approx(0.05) and direct[:, 1].max() == 1.0
    grids, fine = BlindGrids().grids(), BlindGrids().doubled().grids()
    assert list(grids) == ["blind levy", "blind direct", "blind wind"] == [b for b in BLIND if b.startswith("blind")]
    for name, grid in grids.items():  # doubling keeps every old point and halves every spacing
        assert {tuple(np.round(r, 12)) for r in grid} <= {tuple(np.round(r, 12)) for r in fine[name]}
    assert fine["blind levy"].shape == (21**3, 3) and fine["blind wind"].shape == (145 * 40, 2)


def test_a_constant_wind_action_holds_its_offset_from_upwind():
    """The wind model's constant (offset, step): every step the robot heads ``offset`` off the upwind direction it
    read, whatever its heading was."""
    config = make_config("search_lateral_v0_test", max_steps=6, action_model="wind")
    core = SearchCore(config, 4)
    core.reset(seed=0)
    policy = tuning.constant_wind(np.array([np.radians(30.0), 0.5]))
    policy.reset(4, 1)
    for _ in range(5):
        upwind = np.arctan2(-core.wind[..., 1], -core.wind[..., 0])
        before, active = core.pos.copy(), core.active
        core.step(policy.act(core.obs, Sensed.from_core(core)))
        moved = core.pos - before
        heading = np.arctan2(moved[..., 1], moved[..., 0])
        turn = (heading - upwind - np.radians(30.0) + np.pi) % (2 * np.pi) - np.pi
        assert np.allclose(turn[active], 0.0) and np.allclose(np.hypot(*moved.transpose(2, 0, 1))[active], 0.5)


def test_sweep_index_by_hand():
    """Sweeps of 3, 4, 5, ... steps (growth 1) start at cast steps 0, 3, 7, 12; without growth at 0, 3, 6, 9."""
    u = np.arange(14)
    assert sweep_index(u, 3, 1.0).tolist() == [0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 2, 3, 3]
    assert sweep_index(u, 3, 0.0).tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4]
    big = np.array([10**6])
    assert sweep_index(big, 2, 2.0)[0] == 999  # S_k = k^2 + k: S_999 = 999,000 <= 10^6 < S_1000 = 1,001,000


def test_surge_cast_defaults_are_the_fixed_controller_and_per_world_parameters_equal_separate_runs():
    config = make_config("search_lateral_v0_test", max_steps=40)
    old = SurgeCast()
    assert (old.surge_steps, old.cast_growth, old.cast_at_start, old.cast_steps) == (1, 0.0, False, 3)
    grid = np.array([[0.1, 1, 3, 0, np.radians(75)], [0.5, 4, 2, 2, np.radians(90)]])
    together = run_trials(tuning.surge_cast(np.repeat(grid, 5, axis=0)), config, 5, 0, copies=2)
    for c, row in enumerate(grid):
        alone = run_trials(tuning.surge_cast(row), config, 5, 0)
        assert np.array_equal(together.path[5 * c: 5 * c + 5], alone.path)


def test_surge_cast_surges_for_its_surge_steps_then_casts_to_alternate_sides():
    from odor_marl.evaluation.controller import Sensed

    sc = SurgeCast(threshold=0.5, surge_steps=2, cast_steps=2, cast_angle=np.pi / 2, cast_at_start=True)
    sc.reset(1, 1)
    wind = np.array([[[1.0, 0.0]]])  # from -x: upwind is pi
    headings = []
    for reading in (1.0, 0.0, 0.0, 0.0, 0.0, 0.0):
        s = Sensed(np.array([[reading]]), np.zeros((1, 1)), wind, np.zeros((1, 1)))
        turn = sc.act(np.zeros((1, 1, 1)), s)[0, 0, 0] * np.pi
        headings.append(round(float(np.degrees(turn))))
    # detection, one more surge step, then sweeps of 2 steps (the first, from the axis, 1 step): +90, -90 off upwind
    assert headings == [-180, -180, -90, 90, 90, -90]


@pytest.mark.slow
def test_mirrored_starts_fall_on_either_side_and_leave_other_tasks_unchanged():
    core = SearchCore(make_config("search_lateral_v0_test"), batch_size=400)
    core.reset(seed=0)
    y = core.pos[:, 0, 1]
    assert ((np.abs(y) >= 4) & (np.abs(y) <= 9)).all() and 0.4 < (y > 0).mean() < 0.6
    plain = SearchCore(make_config("search_lateral_v0_test", start_mirror=False), batch_size=400)
    plain.reset(seed=0)
    assert np.array_equal(np.abs(plain.pos), np.abs(core.pos)) and (plain.pos[:, 0, 1] > 0).all()
    with pytest.raises(ValueError, match="success_radius"):
        make_config("paper", plume={"sources": ((5.0, -3.0),)}, start_y=(2.0, 4.0), start_x=(5.5, 6.0),
                    start_mirror=True)  # fmt: skip
    make_config("paper", plume={"sources": ((5.0, -3.0),)}, start_y=(2.0, 4.0), start_x=(5.5, 6.0))


def _trials(success: list[int]) -> Trials:
    s = np.array(success, bool)
    found = np.where(s, 0, -1)[:, None]
    n = len(s)
    return Trials(np.arange(n), np.zeros((n, 1), np.int8), np.ones((n, 1), int), np.ones((n, 1)), np.ones((n, 1)),
                  found, np.where(found >= 0, 5, -1), None)  # fmt: skip


def test_judge_odour_share_and_blind_ceilings_by_hand():
    """A blind policy's share is 0 exactly; the ceiling is the blind policy best on the calibration trials,
    masked baselines included, reported on the test trials, beside the highest blind policy on the test trials;
    the best odour-using baseline likewise; a share counts as odour use only when positive at p < 0.05."""
    n = 40
    rng = np.random.default_rng(1)
    raw = {}
    for name in POLICIES:
        outcome = rng.random(n) < 0.3
        raw[name] = raw[masked(name)] = _trials(outcome.astype(int).tolist())
    raw["infotaxis"] = _trials([1] * 30 + [0] * 10)
    raw[masked("infotaxis")] = _trials([0] * 40)
    raw["surge_cast"] = _trials([1] * 20 + [0] * 20)
    raw[masked("surge_cast")] = _trials([1] * 18 + [0] * 22)
    raw[masked("teacher")] = _trials([1] * 36 + [0] * 4)  # the teacher's masked twin is the best blind policy
    calibration = {name: _trials([0] * 20) for name in raw}
    calibration["blind wind"] = _trials([1] * 9 + [0] * 11)  # on calibration trials the wind constant is best,
    calibration["surge_cast"] = _trials([1] * 15 + [0] * 5)  # and the default surge-and-cast the best odour one
    out = judge(raw, calibration, BenchmarkConfig())
    p = out["policies"]
    for name in BLIND:
        assert p[name]["odour_share"] == 0.0 and p[name]["odour_share_p"] == 1.0 and not p[name]["uses_odour"]
    assert p["infotaxis"]["odour_share"] == 0.75 and p["infotaxis"]["uses_odour"]
    assert p["surge_cast"]["odour_share"] == 0.05 and not p["surge_cast"]["uses_odour"]  # 2 trials to 0: p = 0.5
    assert out["blind_ceiling"] == {"policy": "blind wind", "success": p["blind wind"]["success"],
                                    "calibration_success": 0.45}  # fmt: skip
    assert out["highest_blind_on_test"] == {"policy": masked("teacher"), "success": 0.9, "calibration_success": 0.0}
    assert out["best_odour"] == {"policy": "surge_cast", "success": 0.5, "calibration_success": 0.75}
    assert out["highest_odour_on_test"]["policy"] == "infotaxis" and p["surge_cast"]["calibration_success"] == 0.75
    assert out["rules"] == {"ceiling": p["blind wind"]["success"] <= 0.35, "odour": False}
    tied = judge(raw, {name: _trials([0] * 20) for name in raw}, BenchmarkConfig())  # ties: the first in order
    assert tied["blind_ceiling"]["policy"] == "straight" and tied["best_odour"]["policy"] == "teacher"


def test_masking_a_blind_policy_changes_nothing():
    config = make_config("search_lateral_v0_test", max_steps=40)
    for policy in (Straight(), Upwind(), tuning.constant_direct(np.array([0.3, 0.5]))):
        a = run_trials(policy, config, 8, 0)
        b = run_trials(OdourBlind(policy, odour_columns(config)), config, 8, 0)
        assert np.array_equal(a.path, b.path)
    paper = make_config("paper_test")  # where the teacher meets the plume, its mask changes its paths
    teacher = run_trials(FuzzyLevyTaxis(), paper, 8, 0)
    assert not np.array_equal(teacher.path, run_trials(OdourBlind(FuzzyLevyTaxis(), odour_columns(paper)), paper,
                                                      8, 0).path)  # fmt: skip


def test_tasks_are_valid_presets_with_disjoint_test_seeds():
    for task in TASKS.values():
        train, test = make_config(task.name), make_config(task.test)
        assert test.seed_offset == train.seed_offset + 1_000_000
        assert train.to_dict() | {"seed_offset": 0} == test.to_dict() | {"seed_offset": 0}
        assert task.why
        if not task.reference:
            assert task.name.startswith("search_") and task.name[-3:] in ("_v0", "_v1")
            # v0 robots never see their position (the source is fixed); v1 robots do, and their source moves
            assert ("position" in train.observations) == (task.suite == "v1") == (train.source_region is not None)


def test_the_v1_tasks_judge_against_position_aware_blind_policies_too():
    """A v1 task's blind set adds the lawnmower and the billiard; a v0 task's is unchanged; the ceiling may be
    a position-aware policy only where the robots know their position."""
    assert blind_names(make_config("search_far_v1_test")) == (*BLIND, "lawnmower", "billiard")
    assert blind_names(make_config("search_far_v0_test")) == BLIND
    assert "search_far_v1" not in SUITE and set(SUITE_V1) == {t for t in TASKS if t.endswith("_v1")}
    assert all(TASKS[t].suite == "v0" for t in BenchmarkConfig().tasks)  # the v1 tasks run by name
    blind = blind_names(make_config("search_far_v1_test"))
    raw = {name: _trials([0] * 10) for name in (*blind, *ODOUR)}
    raw |= {masked(name): trials for name, trials in raw.items()}
    calibration = dict(raw) | {"billiard": _trials([1] * 3 + [0] * 7)}
    out = judge(raw, calibration, BenchmarkConfig(), blind)
    assert out["blind_ceiling"]["policy"] == "billiard" and out["blind"] == list(blind)
    assert set(out["policies"]) == {*blind, *ODOUR}
    with pytest.raises(KeyError):  # a v0 unit has no billiard row to judge
        judge({k: v for k, v in raw.items() if "billiard" not in k}, calibration, BenchmarkConfig(), blind)


@pytest.mark.slow
def test_benchmark_at_toy_size_writes_its_outputs_and_resumes(tmp_path, monkeypatch):
    cfg = BenchmarkConfig(tasks=("paper", "search_lateral_v0"), **{**QUICK, "calibration_trials": 8, "test_trials": 10})
    result = benchmark(tmp_path, cfg, log=lambda _: None)
    for name in cfg.tasks:
        unit = result["tasks"][name]
        assert set(unit["policies"]) == set(POLICIES) and len(unit["policies"]["teacher"]["outcomes"]) == 10
        assert (tmp_path / "tasks" / name / f"{name}.png").stat().st_size > 0
        assert unit["highest_blind_on_test"]["success"] >= unit["blind_ceiling"]["success"]
        assert unit["highest_blind_on_test"]["success"] >= max(unit["policies"][b]["success"] for b in BLIND)
    text = (tmp_path / "benchmark.md").read_text()
    assert "| `search_lateral_v0` |" in text and "odour share" in text and (tmp_path / "fig_benchmark.png").exists()
    monkeypatch.setattr("experiments.studies.benchmark.evaluate_task", lambda *a, **k: pytest.fail("not resumed"))
    assert benchmark(tmp_path, cfg, log=lambda _: None) == json.loads((tmp_path / "benchmark.json").read_text())


def test_benchmark_command_refuses_bad_settings_in_one_line(capsys):
    assert main(["benchmark", "--quick", "--set", "tasks=[nowhere]"]) == 2
    assert "tasks = 'nowhere' is not one of" in capsys.readouterr().err
    for tasks in ("5", "null", "[[search_lateral_v0]]", "[]"):  # each one line naming the field, no traceback
        assert main(["benchmark", "--quick", "--set", f"tasks={tasks}"]) == 2, tasks
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error: tasks = " in err, err
    assert main(["benchmark", "--set", "test_trials=0"]) == 2
    assert "test_trials" in capsys.readouterr().err
