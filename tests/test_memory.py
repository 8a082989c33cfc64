"""Memory features and the wind-relative action model against a hand-made reading sequence worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odor_marl.evaluation.controller import OdourBlind, Sensed
from odor_marl.world.config import make_config
from odor_marl.world.core import SearchCore
from odor_marl.world.observations import feature_names, odour_columns


class ScriptedPlume:
    """One world: a steady wind along +x (upwind is pi) and readings that follow a script, one per step."""

    batch_size, sensor_scale, n_sources = 1, 1.0, 1
    source_positions = np.array([[5.0, 0.0]])

    def __init__(self, readings: list[float]) -> None:
        self.readings, self.t = readings, 0

    def reset(self, seed, worlds=None) -> None:
        self.t = 0

    def advance(self, duration: float) -> None:
        self.t += 1

    def wind_at(self, points: np.ndarray) -> np.ndarray:
        return np.broadcast_to([1.0, 0.0], points.shape).copy()

    def concentration_at(self, points: np.ndarray, per_source: bool = False) -> np.ndarray:
        return np.full(points.shape[:2], self.readings[self.t])


FEATURES = ("concentration", "since_detection", "travel", "trace", "upwind_heading")


def scripted(readings: list[float], horizon: float = 60.0) -> SearchCore:
    config = make_config("paper", observations=FEATURES, action_model="wind", start_x=(20.0, 20.0),
                         start_y=(0.0, 0.0), memory_threshold=0.1, memory_horizon=horizon, trace_tau=5.0)  # fmt: skip
    core = SearchCore(config, plume=ScriptedPlume(readings))
    core.reset(seed=0)
    return core


def test_memory_features_of_a_hand_made_reading_sequence():
    readings = [0.0, 0.5, 0.0, 0.0, 0.0, 2.0]
    core = scripted(readings)
    names = ("C_t", "t_since", "travel_up", "travel_cross", "C_trace", "cos_rel", "sin_rel")
    assert feature_names(core.config) == names
    decay = math.exp(-1.0 / 5.0)
    # at the start: the clock and travel at 0 (the start counts as the plume just lost), the trace at the reading
    assert core.obs[0, 0].tolist() == pytest.approx([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0], abs=1e-6)
    # (offset from upwind, step): surge 1 m, cast 1 m to the left of upwind twice, 0.5 m to the right, surge 1 m
    moves = [(0.0, 1.0), (math.pi / 2, 1.0), (math.pi / 2, 1.0), (-math.pi / 2, 0.5), (0.0, 1.0)]
    trace, expected = 0.0, []
    since = [0.0, 1.0, 2.0, 3.0, 0.0]
    travel = [(0.0, 0.0), (0.0, 1.0), (0.0, 2.0), (0.0, 1.5), (0.0, 0.0)]
    for k, (offset, step) in enumerate(moves):
        trace = decay * trace + (1 - decay) * readings[k + 1]
        obs = core.step(np.array([[[offset / math.pi, 2 * step - 1]]]))[0][0, 0]
        rel = offset  # heading relative to upwind
        expected = [readings[k + 1], since[k], *travel[k], trace, math.cos(rel), math.sin(rel)]
        assert obs.tolist() == pytest.approx(expected, abs=1e-5), k
    # the robot surged 2 m upwind (-x) and cast 2 - 0.5 m to the left of upwind (-y seen from +x wind)
    assert core.pos[0, 0].tolist() == pytest.approx([18.0, -1.5])
    assert core.travel_start[0, 0].tolist() == pytest.approx([2.0, 1.5])
    blind = core.blind_observation()[0, 0]
    assert blind.tolist() == pytest.approx([0.0, 5.0, 2.0, 1.5, 0.0, 1.0, 0.0], abs=1e-6)  # 5 s since the start


def test_the_clock_counts_from_the_start_and_stops_at_its_horizon():
    stay = np.array([[[0.0, -1.0]]])  # a step of 0 m
    core = scripted([0.0] * 80)
    for _ in range(3):
        core.step(stay)
    assert core.since[0, 0] == 3.0
    core = scripted([0.3] + [0.0] * 70, horizon=30.0)
    assert core.since[0, 0] == 0.0 and core.trace[0, 0] == 0.3
    for k in range(40):
        core.step(stay)
        assert core.since[0, 0] == min(k + 1, 30)
    assert core.steps[0, 0] == 40


def test_odour_blind_controllers_see_the_blind_memory():
    core = scripted([0.0, 0.5, 0.0])
    core.step(np.array([[[0.0, 1.0]]]))
    seen = []

    class Spy:
        action_model = "wind"

        def reset(self, b, n):
            pass

        def act(self, obs, sensed):
            seen.append(obs.copy())
            return np.zeros((1, 1, 2))

    blind = OdourBlind(Spy(), odour_columns(core.config))
    blind.act(core.obs, Sensed.from_core(core))
    assert seen[0][0, 0, :5].tolist() == pytest.approx([0.0, 1.0, 1.0, 0.0, 0.0])
    assert odour_columns(core.config) == [0, 1, 2, 3, 4]


def test_wind_action_model_heads_relative_to_upwind():
    core = scripted([0.0] * 5)
    core.step(np.array([[[0.5, 1.0]]]))  # offset pi/2 from upwind (pi): heading -pi/2, 1 m
    assert core.heading[0, 0] == pytest.approx(-math.pi / 2) and core.pos[0, 0].tolist() == pytest.approx([20.0, -1.0])
    with pytest.raises(ValueError, match="memory_horizon"):
        make_config("paper", memory_horizon=0.5)


OBS = ("concentration", "since_detection", "travel", "trace", "upwind_heading")


@pytest.mark.parametrize("params", [(8.0, 8.0, 0.25, 60.0), (1.0, 4.0, 0.0, 75.0), (2.0, 2.0, 0.5, 90.0)])
def test_the_hand_set_mcotsk_reproduces_memory_surge_and_cast(params):
    """The actor class contains its teacher: the hand-set rule base (mcofis.handset) succeeds within 5 points of
    MemorySurgeCast on the same 100 trials (it matched it trial for trial when this was written)."""
    from baselines.surge_cast import MemorySurgeCast
    from mcofis.controller import ActorController
    from mcofis.handset import memory_surge_cast_actor
    from odor_marl.evaluation.monte_carlo import record_plume, run_trials

    surge, amplitude, growth, angle = params
    config = make_config("search_lateral_v0_test", observations=OBS, action_model="wind",
                         max_turn=math.radians(angle), memory_threshold=0.05)  # fmt: skip
    plume = record_plume(config, 100, 40_000)
    teacher = run_trials(MemorySurgeCast(config, surge, amplitude, growth, math.radians(angle)), config, 100, 40_000,
                         plume=plume)  # fmt: skip
    actor = run_trials(ActorController(memory_surge_cast_actor(config, surge, amplitude, growth)), config, 100, 40_000,
                       plume=plume)  # fmt: skip
    assert abs(teacher.success.mean() - actor.success.mean()) <= 0.05
    assert (teacher.success == actor.success).mean() >= 0.9


def test_memory_surge_cast_decisions_by_hand():
    from baselines.surge_cast import MemorySurgeCast

    config = make_config("paper", observations=OBS, action_model="wind", max_turn=math.pi / 2)
    teacher = MemorySurgeCast(config, surge_time=2.0, amplitude=3.0, growth=0.5)
    # columns: C_t, t_since, travel_up, travel_cross, C_trace, cos_rel, sin_rel
    obs = np.array([[[0, 1.0, 0, 0, 0, 1, 0], [0, 2.0, 0, 1.0, 0, 0, 1], [0, 2.0, 0, 3.0, 0, 0, 1],
                     [0, 6.0, 0, 3.0, 0, 0, 1], [0, 6.0, 0, -4.9, 0, 0, -1], [0, 6.0, 0, -5.0, 0, 0, -1]]], np.float32)
    offset = teacher.act(obs, None)[0, :, 0] * 90
    # surging; casting left; at the amplitude 3 m: turn right; at 6 s the amplitude is 3 + 0.5 x 4 = 5 m
    assert offset.tolist() == [0.0, 90.0, -90.0, 90.0, -90.0, 90.0]
    with pytest.raises(ValueError, match="since_detection"):
        MemorySurgeCast(make_config("paper"))


@pytest.mark.slow
def test_memory_study_at_toy_size_trains_every_arm_and_judges_them(tmp_path):
    from experiments.studies.memory import QUICK as QUICK_MEMORY
    from experiments.studies.memory import MemoryConfig, memory_study

    cfg = MemoryConfig(**{**QUICK_MEMORY, "seeds": 1, "benchmark": str(tmp_path / "none")})
    summary = memory_study(tmp_path, cfg, log=lambda _: None)
    rows = summary["tasks"]["search_lateral_v0"]["rows"]
    assert set(rows) == {"teacher", "bc", "bc + ddpg", "bc + ddpg (warm-up)", "rl only", "cem"}
    assert (tmp_path / "search_lateral_v0" / "seed_0" / "actors" / "bc___ddpg__warm_up.pt").exists()
    assert "Target for bc + ddpg" in (tmp_path / "report.md").read_text()


def test_rules_command_shows_what_a_memory_actor_does_when_it_loses_the_plume(tmp_path, capsys):
    from experiments.cli import main
    from mcofis.handset import memory_surge_cast_actor

    config = make_config("paper", observations=OBS, action_model="wind", max_turn=math.radians(75))
    path = memory_surge_cast_actor(config, surge_time=2.0, amplitude=2.0, growth=0.0).save(tmp_path / "actor.pt")
    assert main(["rules", str(path)]) == 0
    out = capsys.readouterr().out
    table = out[out.index("No reading, heading 90 deg to the left"):].splitlines()
    # surging for the first 2 s, then +75 deg (left) until 2 m of crosswind travel, -75 deg beyond
    assert table[3].startswith("| 0 | +0 (1.00)") and table[6].startswith("| 4 | +75 (1.00) | +75 (1.00) | +75")
    assert table[6].endswith("-75 (1.00) | -75 (1.00) |")


def test_numbers_in_exponent_notation_are_numbers_everywhere(tmp_path):
    """YAML 1.1 reads 1e-9 as a string; configs read YAML 1.2's numbers, and numeric strings from JSON or Python
    become numbers, so a config never stores a number as text."""
    from experiments.settings import apply, parse_set
    from mcofis.algorithms.ddpg import DDPGConfig

    assert parse_set(["gamma=9e-1", "noise_gain=1e0", "n_robots=3", "name=abc"]) == {
        "gamma": 0.9, "noise_gain": 1.0, "n_robots": 3, "name": "abc"}  # fmt: skip
    tree = apply({"ddpg": DDPGConfig()}, parse_set(["gamma=9e-1"]))
    assert tree["ddpg"].gamma == 0.9 and isinstance(tree["ddpg"].gamma, float)
    path = tmp_path / "c.yaml"
    path.write_text("base: paper\nsensor_noise: 1e-3\nplume:\n  noise_gain: 2e0\n")
    config = make_config(path)
    assert config.sensor_noise == 0.001 and config.plume.noise_gain == 2.0
    assert make_config("paper", success_radius="1.5").success_radius == 1.5  # a string from JSON or Python
    with pytest.raises(ValueError, match="success_radius"):
        make_config("paper", success_radius="wide")


@pytest.mark.slow
def test_the_warm_up_arm_trains_its_actor_within_the_budget(tmp_path):
    """With a warm-up shorter than the run the warm-up arm's actor moves off its clone (the study's first run
    had a warm-up longer than its whole budget, and that arm was the clone)."""
    from experiments.studies.memory import QUICK as QUICK_MEMORY
    from experiments.studies.memory import MemoryConfig, memory_study

    cfg = MemoryConfig(**{**QUICK_MEMORY, "seeds": 1, "benchmark": str(tmp_path / "none")})
    memory_study(tmp_path, cfg, log=lambda _: None)
    import torch

    from mcofis.model import MCOTSK

    actors = tmp_path / "search_lateral_v0" / "seed_0" / "actors"
    clone, warm = MCOTSK.load(actors / "bc.pt"), MCOTSK.load(actors / "bc___ddpg__warm_up.pt")
    assert not torch.equal(clone.consequent, warm.consequent)
