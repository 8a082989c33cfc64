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
from odor_marl.evaluation.controller import OdourBlind, Sensed
from odor_marl.evaluation.monte_carlo import run_trials
from odor_marl.world.actions import decode
from odor_marl.world.config import make_config
from odor_marl.world.core import LEFT
from odor_marl.world.observations import odour_columns

AREA = (0.0, 40.0, -10.0, 10.0)
DIRECT = SimpleNamespace(action_model="direct", max_turn=np.pi, max_step=1.0)


def walk(controller, start: tuple[float, float], heading: float, steps: int) -> np.ndarray:
    """(steps + 1, 2) positions of one robot driven by ``controller`` with the direct model's kinematics."""
    controller.reset(1, 1)
    pos, head = np.array([[start]], dtype=float), np.array([[heading]])
    path = [pos[0, 0].copy()]
    for _ in range(steps):
        sensed = Sensed(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1, 2)), head, pos.copy())
        action = controller.act(np.zeros((1, 1, 2)), sensed)
        head, step = decode(action, head, np.zeros((1, 1)), np.zeros((1, 1, 2)), DIRECT)
        pos = pos + step[..., None] * np.stack([np.cos(head), np.sin(head)], -1)
        path.append(pos[0, 0].copy())
    return np.array(path)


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


@pytest.mark.parametrize("name", ["search_lateral_v0", "search_team_v0"])
def test_the_chosen_walks_are_blind_and_stay_in_the_arena(name):
    config = make_config(f"{name}_test")
    chosen = search_positioned(config, trials=8)
    assert {k: v["candidates"] for k, v in chosen.items()} == {"lawnmower": 192, "billiard": 432}
    for policy in positioned_policies(config, chosen).values():
        alone = run_trials(policy, config, 12, 0)
        masked = run_trials(OdourBlind(policy, odour_columns(config)), config, 12, 0)
        assert np.array_equal(alone.success, masked.success) and np.array_equal(alone.steps, masked.steps)
        assert not (alone.status == LEFT).any()


@pytest.mark.slow
def test_the_script_writes_its_table(tmp_path):
    out = tmp_path / "pb.json"
    done = subprocess.run([sys.executable, str(Path(__file__).resolve().parents[1] / "scripts" / "position_blind.py"),
                           "--tasks", "search_lateral_v0", "--calibration", "6", "--test", "6", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert "| `search_lateral_v0` |" in done.stdout and out.is_file()
