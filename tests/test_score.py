"""Scoring a user's policy on the benchmark (``odor_marl.benchmark``): a callable, a controller, the result format,
the reference rows and the command."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from baselines import Upwind
from baselines.constant import ConstantAction
from experiments.cli import main
from odor_marl import benchmark
from odor_marl.evaluation.monte_carlo import run_trials
from odor_marl.world.actions import levy_action
from odor_marl.world.config import make_config

TASKS = ("search_lateral_v0", "search_team_v0")


def upwind_callable(obs: dict) -> dict:
    """A blind PettingZoo-style policy: every running robot heads upwind (Levy mu 1.02, alpha = beta = 1)."""
    return {agent: levy_action(1.02, 1.0, 1.0) for agent in obs}


def follower(obs: dict) -> dict:
    """A policy that reads odour: a step upwind when it smells something (C_t > 0.1), a random-looking turn else."""
    return {a: levy_action(1.02, 1.0, 1.0) if o[0] > 0.1 else levy_action(2.5, 0.2, 0.1) for a, o in obs.items()}


def test_a_callable_is_scored_on_two_tasks_and_its_result_follows_the_format(tmp_path):
    result = benchmark.score(follower, TASKS, trials=6, name="follower", progress=False)
    assert benchmark.check_result(result) is result and set(result["tasks"]) == set(TASKS)
    for name, row in result["tasks"].items():
        assert row["trials"] == 6 and len(row["outcomes"]) == 6 and row["first_trial"] == 0
        assert row["test_preset"] == f"{name}_test" and 0.0 <= row["success"] <= 1.0
    path = benchmark.write_result(tmp_path / "score.json", result)
    assert benchmark.check_result(json.loads(path.read_text())) == json.loads(json.dumps(result))
    assert "| `search_team_v0` |" in benchmark.result_table(result)


def test_a_blind_callables_odour_share_is_zero_exactly_and_it_equals_its_controller():
    result = benchmark.score(upwind_callable, TASKS, trials=6, progress=False)
    for name, row in result["tasks"].items():
        assert row["odour_share"] == 0.0 and row["masked_outcomes"] == row["outcomes"] and not row["uses_odour"]
        alone = run_trials(Upwind(), make_config(f"{name}_test"), 6, 0)  # the callable is Upwind, robot by robot
        assert row["outcomes"] == "".join("1" if s else "0" for s in alone.success)
    as_controller = benchmark.score(ConstantAction("levy", levy_action(1.02, 1.0, 1.0)), TASKS, trials=6,
                                    progress=False)  # fmt: skip
    assert {t: r["outcomes"] for t, r in as_controller["tasks"].items()} == {
        t: r["outcomes"] for t, r in result["tasks"].items()}  # fmt: skip


def test_a_policy_per_task_meets_each_task_with_its_own_policy_and_settings():
    """A mapping by task name: each task's row is that task's policy scored alone, with its own configure (one
    the Levy policy feels: shorter steps)."""
    short = lambda c: type(c)(**{**c.__dict__, "mu_bounds": (2.0, 3.0)})  # noqa: E731  a robot setting, per task
    both = benchmark.score({TASKS[0]: upwind_callable, TASKS[1]: follower}, TASKS, trials=6, progress=False,
                           configure={TASKS[0]: None, TASKS[1]: short})  # fmt: skip
    alone = [benchmark.score(upwind_callable, TASKS[:1], trials=6, progress=False),
             benchmark.score(follower, TASKS[1:], trials=6, progress=False, configure=short)]  # fmt: skip
    assert both["tasks"] == {**alone[0]["tasks"], **alone[1]["tasks"]}
    unconfigured = benchmark.score(follower, TASKS[1:], trials=6, progress=False)["tasks"][TASKS[1]]
    assert unconfigured != both["tasks"][TASKS[1]]  # the configure was applied
    with pytest.raises(ValueError, match=r"policy by task must have one entry per task scored: missing \['search_team"):
        benchmark.score({TASKS[0]: upwind_callable}, TASKS, trials=2, progress=False)
    with pytest.raises(ValueError, match=r"configure by task .*not scored \['search_far_v0'\]"):
        benchmark.score(upwind_callable, TASKS[:1], trials=2, progress=False,
                        configure={TASKS[0]: None, "search_far_v0": None})  # fmt: skip


def test_a_scored_controller_never_sees_its_position_on_a_v0_task():
    """A position is a map to a v0 task's fixed source (a tuned blind walk reaches 92-100 %), so ``score`` hides it."""

    class Peek:
        action_model = "levy"
        seen: list = []

        def reset(self, batch_size: int, n_robots: int) -> None:
            pass

        def act(self, obs, sensed):
            self.seen.append(sensed.position)
            return np.broadcast_to(levy_action(1.02, 1.0, 1.0), (*obs.shape[:2], 3)).copy()

    benchmark.score(Peek(), TASKS, trials=2, progress=False)
    assert Peek.seen and all(p is None for p in Peek.seen)
    run_trials(Peek(), make_config("search_lateral_v0_test"), 2, 0)  # outside ``score`` the core supplies it
    assert Peek.seen[-1] is not None


def test_a_damaged_result_is_refused_naming_the_field():
    good = benchmark.score(upwind_callable, TASKS[:1], trials=4, progress=False)
    row = good["tasks"][TASKS[0]]
    for field, bad, message in [
        ("format", "other", "format must be"),
        ("outcomes", "10", "outcomes must be 4 characters"),
        ("success", 2.0, "success must follow outcomes"),
        ("odour_share", 0.5, "odour_share must be success - masked_success"),
        ("uses_odour", True, "uses_odour must follow the share"),
    ]:  # fmt: skip
        damaged = json.loads(json.dumps(good))
        (damaged if field == "format" else damaged["tasks"][TASKS[0]])[field] = bad
        with pytest.raises(ValueError, match=message):
            benchmark.check_result(damaged)
    assert row["blind_ceiling"] is None  # 4 trials are not the reference's 500: no paired comparison


def test_the_reference_rows_are_set_beside_a_policy_on_their_own_trials(monkeypatch):
    """On the reference's trials the ceiling's outcomes are paired with the policy's (McNemar); a ceiling kept
    without outcomes (a masked baseline) gives the difference alone."""
    ref = {"format": "odor_marl.benchmark_reference", "tasks": {
        "search_lateral_v0": {"test_trials": 4, "blind_ceiling": {"policy": "blind wind", "success": 0.5,
                                                                  "outcomes": "1100"},
                              "best_baseline": {"policy": "infotaxis", "success": 1.0, "outcomes": "1111"}},
        "search_team_v0": {"test_trials": 4, "blind_ceiling": {"policy": "x (odour masked)", "success": 0.25,
                                                               "outcomes": None},
                           "best_baseline": {"policy": "infotaxis", "success": 1.0, "outcomes": "1111"}}}}  # fmt: skip
    monkeypatch.setattr(benchmark, "reference", lambda: ref)
    result = benchmark.score(upwind_callable, TASKS, trials=4, progress=False)
    lateral, team = result["tasks"]["search_lateral_v0"], result["tasks"]["search_team_v0"]
    mine = np.array([c == "1" for c in lateral["outcomes"]])
    assert lateral["vs_blind_ceiling"]["difference"] == pytest.approx(mine.mean() - 0.5)
    assert 0.0 <= lateral["vs_blind_ceiling"]["p"] <= 1.0 and lateral["best_baseline"]["policy"] == "infotaxis"
    assert team["vs_blind_ceiling"]["p"] is None
    assert "blind wind" in benchmark.result_table(result)


def test_the_reference_chart_takes_each_rate_and_interval_from_the_outcomes(monkeypatch, tmp_path):
    """``scripts/benchmark_reference.py --figure``: success k / n and the Wilson interval of the 0/1 outcomes."""
    path = Path(__file__).parents[1] / "scripts" / "benchmark_reference.py"
    spec = importlib.util.spec_from_file_location("benchmark_reference", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    drawn = {}
    monkeypatch.setattr(script, "plot_success", lambda result, out: drawn.update(result=result, out=out))
    ref = {"tasks": {"search_lateral_v0": {"test_trials": 4, "policies": {"upwind": {"success": 0.5,
                                                                                     "outcomes": "1010"}}}}}
    script.figure(ref, str(tmp_path / "fig.png"))
    row = drawn["result"]["tasks"]["search_lateral_v0"]["policies"]["upwind"]
    assert row["success"] == 0.5 and row["success_ci"] == pytest.approx((0.15003, 0.84997), abs=1e-5)
    assert drawn["result"]["config"] == {"ceiling_max": 0.35, "odour_min": 0.65}


def test_the_shipped_reference_holds_every_task_of_the_benchmark():
    ref = benchmark.reference()
    assert ref is not None and set(ref["tasks"]) == set(benchmark.SUITE) | {"paper"}
    for entry in ref["tasks"].values():
        assert entry["test_trials"] == 500 and all(len(p["outcomes"]) == 500 for p in entry["policies"].values())


def test_bad_arguments_and_a_policy_that_returns_too_little_are_refused():
    with pytest.raises(ValueError, match="seed_block"):
        benchmark.score(upwind_callable, TASKS, trials=2, seed_block="train")
    with pytest.raises(ValueError, match="trials"):
        benchmark.score(upwind_callable, TASKS, trials=0)
    with pytest.raises(ValueError, match="one action per running agent"):
        benchmark.score(lambda obs: {}, TASKS[:1], trials=2, progress=False)
    with pytest.raises(ValueError, match="hides the robots' position"):
        benchmark.score(upwind_callable, TASKS[:1], trials=2, progress=False,
                        configure=lambda c: type(c)(**{**c.__dict__, "observations": ("position",)}))  # fmt: skip


def test_the_benchmark_command_scores_a_policy_only_with_allow_import(tmp_path, monkeypatch, capsys):
    (tmp_path / "my_policy.py").write_text("from tests.test_score import follower as act\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    argv = ["benchmark", "--policy", "my_policy:act", "--out", str(tmp_path / "out"),
            "--set", "tasks=[search_lateral_v0]", "test_trials=3"]  # fmt: skip
    assert main(argv) == 2 and "would run its code; allow it with --allow-import" in capsys.readouterr().err
    assert main(["--allow-import", *argv]) == 0
    saved = benchmark.check_result(json.loads((tmp_path / "out" / "score.json").read_text()))
    assert saved["policy"] == "my_policy:act" and len(saved["tasks"]["search_lateral_v0"]["outcomes"]) == 3
    assert "| `search_lateral_v0` |" in (tmp_path / "out" / "score.md").read_text()


def test_an_actor_file_is_scored_on_the_observations_it_reads(tmp_path):
    """An MCOTSK that reads (C_t, dC_t) is scored with the robots observing those two features, in the task's
    world; its result names it."""
    import torch

    from mcofis.config import MCOTSKConfig
    from mcofis.model import MCOTSK

    torch.manual_seed(0)
    MCOTSK(MCOTSKConfig()).save(tmp_path / "actor.pt")
    argv = ["benchmark", "--policy", str(tmp_path / "actor.pt"), "--name", "paper actor", "--out", str(tmp_path),
            "--set", "tasks=[search_lateral_v0]", "test_trials=3"]  # fmt: skip
    assert main(argv) == 0
    saved = benchmark.check_result(json.loads((tmp_path / "score.json").read_text()))
    assert saved["policy"] == "paper actor" and saved["tasks"]["search_lateral_v0"]["trials"] == 3


def test_an_sb3_and_a_torchrl_policy_are_scored_through_their_adapters():
    """An SB3 PPO and a TorchRL MLP policy (untrained, seeded) on two single-robot tasks: valid results, and each
    batched adapter gives the trials its policy gives called robot by robot."""
    import gymnasium
    import torch
    from stable_baselines3 import PPO
    from tensordict.nn import TensorDictModule
    from torchrl.modules import MLP

    from odor_marl.integrations.sb3 import SB3Policy
    from odor_marl.integrations.torchrl import GROUP, TorchRLPolicy

    pair = ("search_lateral_v0", "search_meander_v0")  # the same observation (6 numbers) and Levy actions
    model = PPO("MlpPolicy", gymnasium.make("odor_marl/SearchLateral-v0"), seed=0, device="cpu")
    torch.manual_seed(0)
    net = torch.nn.Sequential(MLP(in_features=6, out_features=3, num_cells=[16]), torch.nn.Tanh())
    module = TensorDictModule(net, in_keys=[(GROUP, "observation")], out_keys=[(GROUP, "action")])
    for adapter, one in ((SB3Policy(model), lambda o: model.predict(o, deterministic=True)[0]),
                         (TorchRLPolicy(module), lambda o: net(torch.as_tensor(o)).detach().numpy())):  # fmt: skip
        result = benchmark.check_result(benchmark.score(adapter, pair, trials=4, progress=False))
        assert set(result["tasks"]) == set(pair)
        config = make_config("search_lateral_v0_test")
        by_robot = benchmark.policy_for(lambda obs, one=one: {a: one(o) for a, o in obs.items()}, config)
        batched, alone = run_trials(adapter, config, 4, 0), run_trials(by_robot, config, 4, 0)
        assert np.allclose(batched.path, alone.path, rtol=1e-6) and (batched.path > 0).all()


def test_the_rllib_adapter_normalises_then_takes_the_deterministic_action():
    """``RLlibPolicy`` on a stand-in RLModule (the real one is scored in the RLlib venv, scripts/rllib_score.py):
    per-agent (x - mean) / divisor clipped, one call for every robot, the deterministic action clipped to [-1, 1]."""
    import torch

    from odor_marl.evaluation.controller import Sensed
    from odor_marl.integrations.rllib import RLlibPolicy

    class Gaussian:  # RLlib's inference distribution: inputs are [mean, log_std]; the deterministic action the mean
        def __init__(self, inputs):
            self.inputs = inputs

        @classmethod
        def from_logits(cls, inputs):
            return cls(inputs)

        def to_deterministic(self):
            return self

        def sample(self):
            return self.inputs[:, :2]

    class Module:
        calls = []

        def forward_inference(self, batch):
            self.calls.append(batch["obs"].clone())
            x = batch["obs"]
            return {"action_dist_inputs": torch.cat([x[:, :2] * 3, torch.zeros_like(x[:, :2])], dim=1)}

        def get_inference_action_dist_cls(self):
            return Gaussian

    norm = {"robot_0": (np.array([1.0, 2.0, 0.0]), np.array([2.0, 0.5, 1.0]), 10.0),
            None: (np.zeros(3), np.ones(3), 0.0)}  # fmt: skip
    policy = RLlibPolicy(Module(), "direct", norm)
    obs = np.array([[[3.0, 2.25, 40.0], [0.1, -0.2, 5.0]]], dtype=np.float32)  # (B = 1, N = 2, D = 3)
    actions = policy.act(obs, Sensed(None, None, None, None))
    seen = Module.calls[-1].numpy()
    assert np.allclose(seen, [[1.0, 0.5, 10.0], [0.1, -0.2, 5.0]])  # robot_0 normalised and clipped; robot_1 as is
    assert np.allclose(actions, [[[1.0, 1.0], [0.3, -0.6]]]) and actions.shape == (1, 2, 2)


def test_configure_may_change_the_robot_but_not_the_world(tmp_path, capsys):
    from dataclasses import replace

    from mcofis.config import MCOTSKConfig
    from mcofis.model import MCOTSK

    robot = benchmark.score(upwind_callable, TASKS[:1], trials=2, progress=False,
                            configure=lambda c: replace(c, memory_threshold=0.03, max_turn=1.0))  # fmt: skip
    assert benchmark.check_result(robot)
    with pytest.raises(ValueError, match=r"changed \['max_steps'\]"):
        benchmark.score(upwind_callable, TASKS[:1], trials=2, progress=False,
                        configure=lambda c: replace(c, max_steps=500))  # fmt: skip
    names = ("C_t", "t_since", "travel_up", "travel_cross", "C_trace")  # a memory actor: settings not in its file
    MCOTSK(MCOTSKConfig(n_inputs=5, input_names=names)).save(tmp_path / "memory.pt")
    argv = ["benchmark", "--policy", str(tmp_path / "memory.pt"), "--out", str(tmp_path / "out"),
            "--set", "tasks=[search_lateral_v0]", "test_trials=2"]  # fmt: skip
    assert main(argv) == 2 and "score it from Python" in capsys.readouterr().err
