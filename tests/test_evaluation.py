"""The Monte Carlo evaluator: metric arithmetic, common random numbers, agreement with the env."""

from __future__ import annotations

import inspect
import json
import types

import numpy as np
import pytest

from baselines import CONTROLLERS, FuzzyLevyTaxis, LevyWalk, SurgeCast
from odor_marl import make_config, parallel_env
from odor_marl.evaluation import monte_carlo
from odor_marl.evaluation.controller import env_actions
from odor_marl.evaluation.monte_carlo import (
    Trials,
    describe,
    evaluate,
    metrics,
    paired_test,
    record_plume,
    run_trials,
    save_results,
    wilson_interval,
)
from odor_marl.world.core import STATUS


def _trials(paths: list[np.ndarray], success: list[bool]) -> Trials:
    """Hand-made single-robot trials from polylines (start first)."""
    n = len(paths)
    length = np.array([[np.linalg.norm(np.diff(p, axis=0), axis=1).sum()] for p in paths])
    straight = np.array([[np.linalg.norm(p[-1] - p[0])] for p in paths])
    steps = np.array([[len(p) - 1] for p in paths])
    found = np.array([[0] if s else [-1] for s in success])
    return Trials(np.arange(n), np.where(found >= 0, 1, 3), steps, length, straight, found,
                  np.where(found >= 0, steps, -1), None)  # fmt: skip


def test_overhead_of_straight_and_zigzag_paths():
    straight = np.array([[20.0, 0.0], [15.0, 0.0], [10.0, 0.0], [5.0, 0.0]])
    zigzag = np.array([[20.0, 0.0], [17.0, 4.0], [14.0, 0.0], [11.0, 4.0], [8.0, 0.0]])  # legs of 5 m
    m = metrics(_trials([straight, zigzag, straight], [True, True, False]), make_config("paper"))
    assert m["success_rate"] == pytest.approx(2 / 3)
    assert m["distance_overhead"]["n"] == 2
    # Straight path: overhead 1; zigzag: 4 legs of 5 m over 12 m of net progress = 20 / 12.
    assert sorted([m["distance_overhead"]["q1"], m["distance_overhead"]["q3"]]) == pytest.approx(
        [1 + 0.25 * (20 / 12 - 1), 1 + 0.75 * (20 / 12 - 1)]
    )
    assert m["distance_overhead"]["mean"] == pytest.approx((1 + 20 / 12) / 2)
    assert m["steps"]["median"] == 3.5 and m["time_to_source_s"]["median"] == 3.5


def test_wilson_interval_and_describe_known_values():
    lo, hi = wilson_interval(85, 100)
    assert lo == pytest.approx(0.7672, abs=1e-3) and hi == pytest.approx(0.9069, abs=1e-3)
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0
    d = describe(np.array([1.0, 2.0, 3.0, 4.0, np.inf]))
    assert d["n"] == 4 and d["median"] == 2.5 and d["mean"] == 2.5
    assert d["mean_low"] == pytest.approx(2.5 - 3.182446 * np.std([1, 2, 3, 4], ddof=1) / 2, rel=1e-5)


def test_common_random_numbers():
    cfg = make_config("paper_test")
    a = run_trials(FuzzyLevyTaxis(), cfg, 16, seed=5, record=True)
    b = run_trials(FuzzyLevyTaxis(), cfg, 16, seed=5, record=True)
    c = run_trials(LevyWalk(), cfg, 16, seed=5, record=True)
    d = run_trials(SurgeCast(), cfg, 16, seed=5, record=True)  # another action model, same starts
    assert np.array_equal(a.trajectory, b.trajectory) and np.array_equal(a.status, b.status)
    assert np.array_equal(a.trajectory[0], c.trajectory[0]) and np.array_equal(a.trajectory[0], d.trajectory[0])
    assert not np.array_equal(a.trajectory[-1], c.trajectory[-1])


@pytest.mark.parametrize("name", ["teacher", "surge_cast"])
def test_batched_evaluation_equals_the_env_trial_by_trial(name):
    cfg = make_config("paper_test")
    batched = run_trials(CONTROLLERS[name](), cfg, 5, seed=40, record=True)
    controller = CONTROLLERS[name]()
    for i in range(5):
        env = parallel_env(cfg, action_model=controller.action_model)
        env.reset(seed=40 + i)
        controller.reset(1, 1)
        positions = [env.core.pos[0, 0].copy()]
        while env.agents:
            _, _, _, _, info = env.step(env_actions(env, controller))
            positions.append(env.core.pos[0, 0].copy())
        steps = batched.steps[i, 0]
        np.testing.assert_array_equal(np.array(positions), batched.trajectory[: steps + 1, i, 0])
        assert info["robot_0"]["steps"] == steps
        assert (STATUS[info["robot_0"]["status"]] == "found_source") == batched.success[i]


def test_teacher_beats_the_levy_walk_null_model():
    results, raw = evaluate({"teacher": FuzzyLevyTaxis(), "null": LevyWalk()}, "paper_test", trials=100, seed=0,
                            progress=False)  # fmt: skip
    test = paired_test(raw["teacher"], raw["null"])
    assert results["teacher"]["success_ci"][0] > results["null"]["success_ci"][1]
    assert test["success_p_value"] < 1e-6 and test["only_first_succeeded"] > test["only_second_succeeded"]


def test_multi_robot_metrics():
    results, _ = evaluate({"surge_cast": SurgeCast()}, "multi_4x2", trials=8, seed=0, progress=False)
    m = results["surge_cast"]
    assert 0.0 <= m["sources_found_fraction"] <= 1.0 and 0.0 <= m["robot_success_rate"] <= 1.0
    assert m["steps_to_first_source"]["n"] >= m["steps_to_all_sources"]["n"]


def test_paired_test_needs_the_same_trials():
    cfg = make_config("paper")
    with pytest.raises(ValueError, match="same trial seeds"):
        paired_test(run_trials(LevyWalk(), cfg, 4, seed=0), run_trials(LevyWalk(), cfg, 4, seed=1))


def test_a_recorded_plume_replays_the_live_one_exactly():
    from odor_marl.evaluation.monte_carlo import record_plume

    cfg = make_config("paper_test", max_steps=30)
    plume = record_plume(cfg, 12, seed=3)
    for controller in (FuzzyLevyTaxis(), SurgeCast()):
        live = run_trials(controller, cfg, 12, seed=3, record=True)
        replay = run_trials(controller, cfg, 12, seed=3, record=True, plume=plume)
        assert np.array_equal(live.trajectory, replay.trajectory) and np.array_equal(live.status, replay.status)
    # Other seeds: the recording is made afresh for them, and replays their live plume exactly too.
    other = run_trials(SurgeCast(), cfg, 12, seed=4, record=True, plume=plume)
    assert np.array_equal(other.trajectory, run_trials(SurgeCast(), cfg, 12, seed=4, record=True).trajectory)
    plume.reset(seed=3 + np.arange(12) + cfg.seed_offset)
    with pytest.raises(ValueError, match="end of the recording"):
        plume.advance(31.0)


def test_teacher_data_pairs_match_the_teacher(tmp_path):
    import json

    from odor_marl.evaluation.datasets import collect_pairs, save_pairs

    cfg = make_config("paper")
    pairs = collect_pairs(FuzzyLevyTaxis(), cfg, trials=6, seed=2)
    n = pairs["state"].shape[0]
    assert (
        pairs["action"].shape == (n, 3)
        and pairs["params"].shape == (n, 3)
        and pairs["seeds"].tolist() == list(range(2, 8))
    )
    # One pair per step of every episode, and each pair is the teacher's answer to its state.
    trials = run_trials(FuzzyLevyTaxis(), cfg, 6, seed=2)
    assert n == trials.steps.sum() and np.bincount(pairs["episode"]).tolist() == trials.steps[:, 0].tolist()
    # The state is the robot's float32 observation; the teacher answered the unrounded reading.
    assert pairs["state"].dtype == np.float32
    alpha, beta, mu = FuzzyLevyTaxis().parameters(pairs["state"][:, 0], pairs["state"][:, 1])
    np.testing.assert_allclose(pairs["params"], np.stack([alpha, beta, mu], -1), rtol=0, atol=2e-3)
    path = save_pairs(tmp_path / "teacher", pairs, cfg)
    with np.load(path) as d:
        assert make_config(json.loads(str(d["config"]))) == cfg and d["state"].shape == (n, 2)
    direct = collect_pairs(SurgeCast(), cfg, trials=3)  # any action model: its own actions and physical units
    assert direct["action"].shape[1] == 2 and np.allclose(direct["params"][:, 0], direct["action"][:, 0] * np.pi)
    assert np.allclose(direct["params"][:, 1], 1.0)  # surge-and-cast steps 1 m


@pytest.mark.slow
def test_evaluate_command_writes_results_and_figures(tmp_path, capsys):
    from PIL import Image

    from experiments.cli import main

    args = ["evaluate", "--trials", "12", "--policies", "teacher", "levy_walk", "--out", str(tmp_path),
            "--ceiling-trials", "6"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "teacher vs levy_walk: McNemar" in out and "blind ceiling on these trials" in out
    import json

    saved = json.loads((tmp_path / "metrics.json").read_text())
    blind = {"straight", "upwind", "blind levy", "blind direct", "blind wind"}
    assert set(saved["metrics"]) == {"teacher", "levy_walk", "teacher (odour masked)", "levy_walk (odour masked)",
                                     *blind}  # fmt: skip
    assert make_config(saved["config"]) == make_config("paper_test")
    judging = json.loads((tmp_path / "judging.json").read_text())
    assert set(judging["odour_share"]) == {"teacher", "levy_walk"} and judging["odour_share"]["levy_walk"][
        "odour_share"] == 0.0  # the blind Levy walk's share is 0 exactly  # fmt: skip
    assert judging["blind_ceiling"]["success"] >= max(saved["metrics"][b]["success_rate"] for b in blind)
    rows = (tmp_path / "trials.csv").read_text().splitlines()
    assert len(rows) == 1 + 9 * 12  # 9 policies: 2, their masked twins, 5 blind ones
    assert main(["evaluate", "--trials", "12", "--seed", "30000", "--out", str(tmp_path), "--overwrite"]) == 2
    assert "overlap the blind ceiling's calibration" in capsys.readouterr().err
    assert main(["evaluate", "--trials", "12", "--out", str(tmp_path)]) == 2  # never overwritten silently
    assert "already holds an evaluation" in capsys.readouterr().err
    for name in ("fig5_comparison.png", "fig6_trajectory.png"):
        assert Image.open(tmp_path / name).size[0] > 400
    assert Image.open(tmp_path / "fig6_trajectory.gif").n_frames >= 2


def test_teacher_memberships_and_rules():
    """Shoulders cross at their thresholds; deep inside one set the teacher returns that rule's consequent."""
    from baselines.fuzzy_levy_taxis import CHANGE_BOUNDARIES, READING_BOUNDARIES, RULES, partition

    ((t, _),) = READING_BOUNDARIES
    np.testing.assert_allclose(partition(np.array([t]), READING_BOUNDARIES)[:, 0], [0.5, 0.5])
    x = np.linspace(-1.0, 1.0, 101)
    m = partition(x, CHANGE_BOUNDARIES)
    assert np.all(m >= 0.0) and np.allclose(m.sum(axis=0), 1.0, atol=1e-3)
    teacher = FuzzyLevyTaxis()
    for (c_set, d_set), consequent in RULES.items():
        reading = {"none": 0.0, "present": 5.0}[c_set]
        change = {"falling": -0.5, "steady": 0.0, "rising": 0.5}[d_set]
        got = np.array(teacher.parameters(np.array(reading), np.array(change)))
        np.testing.assert_allclose(got, consequent, atol=1e-3)


def test_upwind_heads_into_the_wind():
    from baselines import Upwind
    from odor_marl.evaluation.controller import Sensed

    wind = np.array([[[1.0, 1.0]], [[-2.0, 0.0]]])
    sensed = Sensed(np.zeros((2, 1)), np.zeros((2, 1)), wind, np.zeros((2, 1)))
    # mu at its minimum, alpha = beta = 1
    np.testing.assert_allclose(Upwind().act(None, sensed), np.tile([-1.0, 1.0, 1.0], (2, 1, 1)))
    core = parallel_env("paper").core
    core.reset(seed=0)
    before = core.pos.copy()
    up = Sensed.from_core(core).upwind
    core.step(Upwind().act(core.obs, Sensed.from_core(core)))
    move = core.pos - before
    np.testing.assert_allclose(np.arctan2(move[..., 1], move[..., 0]), up, atol=1e-9)


def test_multi_robot_results_carry_every_robot_and_source(tmp_path):
    from experiments.figures import plot_comparison
    from odor_marl.evaluation.monte_carlo import save_results

    cfg = make_config("multi_4x2", max_steps=40)
    results, raw = evaluate({"surge_cast": SurgeCast(), "upwind": CONTROLLERS["upwind"]()}, cfg, trials=6, seed=1,
                            progress=False)  # fmt: skip
    save_results(tmp_path, results, raw, cfg, 1)
    trials = (tmp_path / "trials.csv").read_text().splitlines()
    sources = (tmp_path / "sources.csv").read_text().splitlines()
    assert len(trials) == 1 + 2 * 6 * 4 and len(sources) == 1 + 2 * 6 * 2
    t = raw["surge_cast"]
    # A trial's steps are those to its last source; its overhead is that source's finder's.
    done = t.success
    np.testing.assert_array_equal(t.finish_steps[done], t.found_step[done].max(axis=1))
    assert np.isnan(t.finish_steps[~done]).all()
    assert plot_comparison(results, raw, tmp_path / "fig5.png").stat().st_size > 1000


# ------------------------------------------------------------------------------ the evaluator's plumbing


def test_save_results_writes_the_documented_files_and_columns(tmp_path):
    """Hand-made trials of two policies (2 robots, 2 sources): metrics.json holds config, seed and metrics;
    trials.csv a row per policy, trial and robot; sources.csv a row per policy, trial and source."""
    t = Trials(np.array([7, 8]), np.array([[1, 2], [3, 1]]), np.array([[5, 9], [60, 12]]),
               np.array([[5.25, 9.5], [60.0, 12.125]]), np.array([[5.0, 8.0], [30.0, 12.0]]),
               np.array([[0, 1], [1, -1]]), np.array([[5, 9], [12, -1]]), None)  # fmt: skip
    config = make_config("multi_4x2")
    results = {"a": {"x": 1}, "b": {"x": 2}}
    save_results(tmp_path, results, {"a": t, "b": t}, config, seed=7)
    stored = json.loads((tmp_path / "metrics.json").read_text())
    assert stored == {"config": json.loads(json.dumps(config.to_dict())), "seed": 7, "metrics": results}
    rows = (tmp_path / "trials.csv").read_bytes().decode().split("\r\n")
    assert rows[0] == "policy,trial,seed,success,robot,status,steps,path_length,straight_line"
    assert rows[1:5] == [f"a,0,7,1,0,{STATUS[1]},5,5.2500,5.0000", f"a,0,7,1,1,{STATUS[2]},9,9.5000,8.0000",
                         f"a,1,8,0,0,{STATUS[3]},60,60.0000,30.0000", f"a,1,8,0,1,{STATUS[1]},12,12.1250,12.0000"]
    assert len(rows) == 1 + 8 + 1 and rows[5].startswith("b,0,7,") and rows[-1] == ""
    rows = (tmp_path / "sources.csv").read_bytes().decode().split("\r\n")
    assert rows[:5] == ["policy,trial,seed,source,found_by,found_step", "a,0,7,0,0,5", "a,0,7,1,1,9", "a,1,8,0,1,12",
                        "a,1,8,1,-1,-1"]  # fmt: skip


def test_evaluate_records_one_plume_and_hands_every_argument_to_run_trials(monkeypatch):
    """evaluate() records the trials' plume once for the filament model (unless a plume is given or
    reuse_plume is off; never for the gaussian one), in batches of RECORD_BATCH trials, and passes seed,
    record, progress and that plume to run_trials for every policy; its defaults are the documented ones."""
    calls, recorded = [], []
    recording = types.SimpleNamespace(batch_size=3)
    monkeypatch.setattr(monte_carlo, "record_plume", lambda c, n, s: recorded.append((n, s)) or recording)
    monkeypatch.setattr(monte_carlo, "run_trials", lambda *a: calls.append(a) or "raw")
    monkeypatch.setattr(monte_carlo, "metrics", lambda t, c: t)
    controllers = {"p": "ctrl_p", "q": "ctrl_q"}
    assert evaluate(controllers, "paper", trials=3, seed=11, progress=False, record=True) == (
        {"p": "raw", "q": "raw"}, {"p": "raw", "q": "raw"})  # fmt: skip
    assert recorded == [(3, 11)]
    assert [(c, cfg.max_steps, *rest) for c, cfg, *rest in calls] == [
        ("ctrl_p", 60, 3, 11, True, False, recording), ("ctrl_q", 60, 3, 11, True, False, recording)]  # fmt: skip
    calls.clear()
    evaluate({"p": "x"}, "paper", trials=2, plume="given")
    evaluate({"p": "x"}, "paper", trials=2, reuse_plume=False)
    evaluate({"p": "x"}, make_config("paper", plume={"model": "gaussian"}), trials=2)
    assert recorded == [(3, 11)] and [c[-1] for c in calls] == ["given", None, None]
    defaults = {k: p.default for k, p in inspect.signature(evaluate).parameters.items() if k != "policies"}
    assert defaults == {"config": "paper_test", "trials": 200, "seed": 0, "progress": True, "reuse_plume": True,
                        "record": False, "plume": None}  # fmt: skip
    calls.clear()
    evaluate({"p": "x"})  # the defaults, as the function sees them
    assert calls[0][1] == make_config("paper_test") and calls[0][2:] == (3, 0, False, True, recording)
    assert recorded[-1] == (200, 0)
    evaluate({"p": "x"}, make_config("paper", plume={"model": "recorded"}), trials=2)
    assert recorded[-1] == (2, 0)
    recorded.clear()
    monkeypatch.setattr(monte_carlo, "metrics", lambda t, c: None)
    monkeypatch.setattr(monte_carlo.Trials, "concat", classmethod(lambda cls, parts: parts))
    _, raw = evaluate({"p": "x"}, "paper", trials=450, seed=7)
    assert recorded == [(200, 7), (200, 207), (50, 407)] and len(raw["p"]) == 3


def test_batched_evaluation_equals_one_batch(monkeypatch):
    """Trials recorded and run in batches, then joined (Trials.concat, trajectories padded with the last
    position), equal the same trials run as one batch."""
    cfg = make_config("paper_test", max_steps=25)
    policies = {"teacher": FuzzyLevyTaxis(), "surge_cast": SurgeCast()}
    _, whole = evaluate(policies, cfg, trials=10, seed=3, progress=False, record=True)
    monkeypatch.setattr(monte_carlo, "RECORD_BATCH", 4)
    _, parts = evaluate(policies, cfg, trials=10, seed=3, progress=False, record=True)
    for name in policies:
        a, b = whole[name], parts[name]
        for f in ("seeds", "status", "steps", "path", "straight", "found_by", "found_step"):
            assert np.array_equal(getattr(a, f), getattr(b, f)), f
        assert np.array_equal(a.trajectory, b.trajectory)


def test_run_trials_uses_the_plume_it_is_given_and_keeps_paths_only_when_asked(monkeypatch):
    """A given recording is replayed (it advances) with the same results as the live plume; no trajectory
    without record; the progress bar counts the step limit under the controller's name and is
    off with progress=False; the defaults are seed 0, no recording, no bar."""
    config = make_config("paper")
    own = run_trials(CONTROLLERS["upwind"](), config, 3, seed=0)
    recording = record_plume(config, 3)
    replayed = run_trials(CONTROLLERS["upwind"](), config, 3, seed=0, plume=recording)
    assert recording.index > 0 and np.array_equal(replayed.straight, own.straight)  # replayed, not simulated
    assert own.trajectory is None and np.array_equal(run_trials(CONTROLLERS["upwind"](), config, 3).straight,
                                                     own.straight)  # fmt: skip
    assert np.array_equal(record_plume(config, 2).wind.grid, record_plume(config, 2, seed=0).wind.grid)
    bars = []

    class Bar:
        def __init__(self, **kwargs):
            bars.append(kwargs)

        def update(self):
            pass

        def close(self):
            pass

    monkeypatch.setattr(monte_carlo, "tqdm", Bar)
    for progress in (True, False):
        run_trials(CONTROLLERS["upwind"](), config, 2, progress=progress)
    run_trials(CONTROLLERS["upwind"](), config, 2)
    assert bars == [{"total": 60, "desc": "Upwind", "disable": None, "leave": False},
                    {"total": 60, "desc": "Upwind", "disable": True, "leave": False},
                    {"total": 60, "desc": "Upwind", "disable": True, "leave": False}]  # fmt: skip
    defaults = {k: p.default for k, p in inspect.signature(run_trials).parameters.items() if p.default is not p.empty}
    assert defaults == {"seed": 0, "record": False, "progress": False, "plume": None, "copies": 1}
