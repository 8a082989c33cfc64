"""The position-aware blind walks (``baselines.sweep``): a lawnmower's waypoints worked out by hand, a billiard's
reflections, and both in the env: blind, inside the arena, chosen on calibration trials."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from baselines.sweep import Boustrophedon, WallBilliard
from experiments.judging import positioned_policies, search_positioned
from odor_marl.evaluation.controller import Sensed
from odor_marl.evaluation.monte_carlo import run_trials
from odor_marl.world.actions import decode
from odor_marl.world.config import make_config
from odor_marl.world.core import LEFT

AREA = (0.0, 40.0, -10.0, 10.0)
DIRECT = SimpleNamespace(action_model="direct", max_turn=np.pi, max_step=1.0)


def drive(controller, starts: np.ndarray, steps: int, heading: float = np.pi) -> np.ndarray:
    """(steps + 1, B, N, 2) positions of robots starting at ``starts`` (B, N, 2), driven by ``controller`` with the
    direct model's kinematics."""
    b, n = starts.shape[:2]
    controller.reset(b, n)
    pos, head = np.array(starts, dtype=float), np.full((b, n), heading)
    path = [pos.copy()]
    for _ in range(steps):
        sensed = Sensed(np.zeros((b, n)), np.zeros((b, n)), np.zeros((b, n, 2)), head, pos.copy())
        action = controller.act(np.zeros((b, n, 2)), sensed)
        head, step = decode(action, head, np.zeros((b, n)), np.zeros((b, n, 2)), DIRECT)
        pos = pos + step[..., None] * np.stack([np.cos(head), np.sin(head)], -1)
        path.append(pos.copy())
    return np.array(path)


def walk(controller, start: tuple[float, float], heading: float, steps: int) -> np.ndarray:
    """(steps + 1, 2) positions of one robot driven by ``controller``."""
    return drive(controller, np.array([[start]]), steps, heading)[:, 0, 0]


def test_a_lawnmower_visits_its_waypoints_in_order():
    """Start (30, 0), lanes 4 m apart upwind, +y first, margin 1 m: (30, 9), (26, 9), (26, -9), (22, -9), ..."""
    path = walk(Boustrophedon(AREA, lane=4.0, upwind=True, first=1.0), (30.0, 0.0), np.pi, 60)
    expected = [(30, 9), (26, 9), (26, -9), (22, -9), (22, 9)]  # 9 + 4 + 18 + 4 + 18 = 53 m of 1 m steps
    hits = [int(np.argmin(np.hypot(*(path - w).T))) for w in expected]
    assert hits == sorted(hits) and all(np.allclose(path[h], w, atol=1e-9) for h, w in zip(hits, expected, strict=True))
    assert hits == [9, 13, 31, 35, 53]


def test_lanes_reflect_at_the_walls_margins():
    """From x0 = 30 upwind 4 m apart inside [1, 39]: lanes 30, 26, ..., 2, then 1 + 3 = 4 (reflected), 8, ..."""
    mower = Boustrophedon(AREA, lane=4.0, upwind=True, first=1.0)
    mower.reset(1, 1)
    mower.x0 = np.array([[30.0]])
    xs = mower.lane_x(np.arange(12)[None, :].reshape(1, 12) * np.ones((1, 1)))
    assert np.allclose(xs, [[30, 26, 22, 18, 14, 10, 6, 2, 4, 8, 12, 16]])


def test_a_billiard_reflects_off_the_walls_and_never_leaves_the_inner_arena():
    path = walk(WallBilliard(AREA, angle=0.3, margin=1.0), (20.0, 0.0), np.pi, 400)
    assert (path[:, 0] >= 1 - 1e-9).all() and (path[:, 0] <= 39 + 1e-9).all()
    assert (path[:, 1] >= -9 - 1e-9).all() and (path[:, 1] <= 9 + 1e-9).all()
    steps = np.diff(path, axis=0)
    length = np.hypot(*steps.T)  # 1 m steps; a step folded at a wall ends nearer (a chord of the folded path)
    assert (length <= 1 + 1e-9).all() and np.isclose(length, 1.0).mean() > 0.9
    first = path[0] + np.arange(1, 11)[:, None] * np.array([np.cos(np.pi + 0.3), np.sin(np.pi + 0.3)])
    assert np.allclose(path[1:11], first)  # a straight line at 0.3 rad from upwind until the first wall
    assert (np.diff(np.sign(steps[:, 0])) != 0).sum() >= 8  # it bounced between the crosswind walls


def test_a_billiard_starting_outside_its_margins_comes_in_straight_and_one_heading_out_turns_back():
    """A 3 m margin (inner |y| <= 7): from (20, -9.5) at -65 degrees from upwind (heading 115 degrees, inward) the
    robot walks the straight line in, unreflected; at +65 degrees (heading 245, outward) it is turned back."""
    angle = np.radians(-65)
    path = walk(WallBilliard(AREA, angle=angle, margin=3.0), (20.0, -9.5), np.pi, 3)
    line = np.array([20.0, -9.5]) + np.arange(4)[:, None] * np.array([np.cos(np.pi + angle), np.sin(np.pi + angle)])
    assert np.allclose(path, line) and path[-1, 1] > -7  # in through the margin without a bounce
    out = walk(WallBilliard(AREA, angle=-angle, margin=3.0), (20.0, -9.5), np.pi, 1)
    assert out[1, 1] > -9.5  # heading out past the margin: reflected, so it moves back in


def test_per_world_parameters_give_each_world_the_walk_it_gets_alone():
    """Two worlds of two robots each with their own parameters: each world's path is the walk with its parameters
    as scalars (a team's lanes start from the team's mean x)."""
    starts = np.array([[[30.0, 2.0], [26.0, -3.0]], [[12.0, 5.0], [18.0, 1.0]]])
    for make in (lambda p: Boustrophedon(AREA, p[0], p[1], p[2], margin=p[3]),
                 lambda p: WallBilliard(AREA, p[0], margin=p[1])):  # fmt: skip
        params = [np.array([4.0, 1.0, 1.0, 1.0]), np.array([6.0, 0.0, -1.0, 2.0])]
        if make(params[0]).__class__ is WallBilliard:
            params = [np.array([0.3, 1.0]), np.array([-1.1, 2.0])]
        both = make(np.stack(params, axis=1))
        paths = drive(both, starts, 40)
        for b in range(2):
            assert np.allclose(paths[:, b], drive(make(params[b]), starts[b : b + 1], 40)[:, 0])


@pytest.mark.parametrize("name", ["search_lateral_v0", "search_team_v0"])
def test_the_chosen_walks_score_their_calibration_figure_and_stay_in_the_arena(name):
    from odor_marl.seeds import BENCHMARK_FIRST

    config = make_config(f"{name}_test")
    chosen = search_positioned(config, trials=8)
    assert {k: v["candidates"] for k, v in chosen.items()} == {"lawnmower": 192, "billiard": 432}
    for family, policy in positioned_policies(config, chosen).items():
        again = run_trials(policy, config, 8, BENCHMARK_FIRST)
        assert again.success.mean() == chosen[family]["calibration_success"]
        assert not (run_trials(policy, config, 12, 0).status == LEFT).any()


@pytest.mark.slow
def test_the_script_writes_its_table(tmp_path):
    out = tmp_path / "pb.json"
    done = subprocess.run([sys.executable, str(Path(__file__).resolve().parents[1] / "scripts" / "position_blind.py"),
                           "--tasks", "search_lateral_v0", "--calibration", "6", "--test", "6", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "| `search_lateral_v0` |" in done.stdout and out.is_file()
