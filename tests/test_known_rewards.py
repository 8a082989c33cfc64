"""Known answers for the rule book's step and outcomes (odor_marl/world/core.py: ``SearchCore.step``, ``_outcomes``),
written to kill the mutants that survived the other tests (scripts/mutation.py): the edges of the success
disc and of the area, who found which source at which step in a batch, the Levy step's random numbers,
float32 actions, the error messages, and what running and finished robots keep."""

from __future__ import annotations

import numpy as np
import pytest

from odor_marl import SearchCore, make_config
from odor_marl.plume.filament import world_seeds
from odor_marl.plume.rng import stream_keys, uniform
from odor_marl.world.actions import decode, levy_action, upwind_direction
from odor_marl.world.core import FOUND, LEFT, RUNNING
from odor_marl.world.observations import observe

STAY = np.array([0.0, -1.0])  # direct model: no turn, step 0


def _direct_core(batch_size: int = 1, n_robots: int = 1, **kw) -> SearchCore:
    cfg = make_config("paper", model="gaussian", action_model="direct", n_robots=n_robots, **kw)
    core = SearchCore(cfg, batch_size=batch_size)
    core.reset(seed=0)
    return core


def test_the_success_radius_is_inclusive():
    """A robot exactly 2 m (success_radius) from the source finds it; one at 2 m + 1e-9 does not."""
    core = _direct_core(n_robots=2, end_when_all_found=False)
    core.pos[0] = [(7.0, 0.0), (5.0, -2.0 - 1e-9)]
    _, reward, terminated, _ = core.step(np.broadcast_to(STAY, (1, 2, 2)))
    assert core.status[0].tolist() == [FOUND, RUNNING] and terminated[0].tolist() == [True, False]
    assert reward[0, 0] == 20.0 and reward[0, 1] != 20.0


def test_the_edges_of_the_area_are_inside():
    """Robots on the four edges (x = 0, x = 40, y = -10, y = 10) keep running with the shaping reward; robots
    1e-9 m beyond each edge leave with the boundary penalty -10."""
    on = [(0.0, 3.0), (40.0, 3.0), (20.0, -10.0), (20.0, 10.0)]
    beyond = [(-1e-9, 3.0), (40.0 + 1e-9, 3.0), (20.0, -10.0 - 1e-9), (20.0, 10.0 + 1e-9)]
    core = _direct_core(n_robots=8)
    core.pos[0] = on + beyond
    _, reward, terminated, truncated = core.step(np.broadcast_to(STAY, (1, 8, 2)))
    assert core.status[0].tolist() == [RUNNING] * 4 + [LEFT] * 4
    assert terminated[0].tolist() == [False] * 4 + [True] * 4 and not truncated.any()
    np.testing.assert_array_equal(reward[0, 4:], -10.0)
    assert (reward[0, :4] > -10.0).all()


def test_who_found_which_source_at_which_step_in_a_batch():
    """Two worlds, two robots, sources (5, 0) and (30, 5). Step 1: world 0's robot 1 reaches source 0. Step 2:
    world 1's robot 0 reaches source 1 and its robot 1 source 0. found_by, found_step, found_source per world."""
    core = _direct_core(batch_size=2, n_robots=2, sources=((5.0, 0.0), (30.0, 5.0)), end_when_all_found=False)
    core.pos[:] = [[(20.0, -8.0), (5.5, 0.0)], [(20.0, -8.0), (20.0, 8.0)]]
    core.step(np.broadcast_to(STAY, (2, 2, 2)))
    assert core.found_by.tolist() == [[1, -1], [-1, -1]]
    assert core.found_step.tolist() == [[1, -1], [-1, -1]]
    assert core.found_source.tolist() == [[-1, 0], [-1, -1]]
    core.pos[1] = [(30.0, 5.5), (5.0, 0.5)]
    core.step(np.broadcast_to(STAY, (2, 2, 2)))
    assert core.found_by.tolist() == [[1, -1], [1, 0]]
    assert core.found_step.tolist() == [[1, -1], [2, 2]]
    assert core.found_source.tolist() == [[-1, 0], [1, 0]]
    assert core.status.tolist() == [[RUNNING, FOUND], [FOUND, FOUND]]


def test_levy_steps_use_counters_2_t_n_robots_plus_2_n_plus_j():
    """Robot n of world b at step t draws rnd_j = uniform(key_b, 2 (t N + n) + j), j = 0, 1, from its Levy
    stream (robot stream 1 of the world seed + seed_offset): the new heading and step follow from them."""
    b, n, seed = 2, 3, 7
    cfg = make_config("paper", model="gaussian", n_robots=n, start_x=(15.0, 25.0), start_y=(-3.0, 3.0),
                      start_heading=None, end_when_all_found=False)  # fmt: skip
    core = SearchCore(cfg, batch_size=b)
    core.reset(seed=seed)
    key = stream_keys(world_seeds(seed, b) + cfg.seed_offset, 3, first=3)[:, 1]
    action = np.broadcast_to(levy_action(2.0, 0.3, 0.4), (b, n, 3))
    for t in range(3):
        counters = 2 * (t * n + np.arange(n, dtype=np.uint64))[:, None] + np.arange(2, dtype=np.uint64)
        rnd = uniform(key[:, None, None], counters)
        heading, length = decode(action, core.heading, upwind_direction(core.wind), rnd, cfg)
        pos = core.pos + length[..., None] * np.stack([np.cos(heading), np.sin(heading)], -1)
        core.step(action)
        assert (core.status == RUNNING).all()
        np.testing.assert_array_equal(core.heading, heading)
        np.testing.assert_array_equal(core.pos, pos)


def test_float32_actions_step_like_their_float64_values():
    """The actions are computed on in float64: float32 actions give bit-identical worlds to the same values
    given as float64."""
    cfg = make_config("paper", n_robots=2)
    cores = [SearchCore(cfg), SearchCore(cfg)]
    for core in cores:
        core.reset(seed=5)
    action = np.array([[[0.3, -0.2, 0.1], [-0.7, 0.45, 0.9]]], np.float32)
    for _ in range(3):
        r32 = cores[0].step(action)[1]
        r64 = cores[1].step(action.astype(np.float64))[1]
        np.testing.assert_array_equal(cores[0].heading, cores[1].heading)
        np.testing.assert_array_equal(cores[0].pos, cores[1].pos)
        np.testing.assert_array_equal(r32, r64)


def test_step_error_messages():
    """Wrong shapes and non-finite actions of running robots raise ValueError with these messages."""
    core = SearchCore(make_config("paper"))
    core.reset(seed=0)
    with pytest.raises(ValueError, match=r"^actions must have shape \(1, 1, 3\), got \(1, 3\)$"):
        core.step(np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"^actions of running robots must be finite \(NaN or inf given\)$"):
        core.step(np.array([[[0.0, np.nan, 0.0]]]))


def test_the_wind_of_running_robots_is_updated_and_finished_robots_keep_theirs():
    """Filament plume (its wind changes every step), two robots; robot 0 is put on the source and finishes at
    step 1. After every step the running robot's wind is the plume's wind at its position; the finished robot
    keeps the wind of its last step although the wind where it stands has changed."""
    core = SearchCore(make_config("paper", n_robots=2, end_when_all_found=False))
    core.reset(seed=2)
    core.pos[0] = [(5.3, 0.0), (12.0, 0.4)]
    action = np.broadcast_to(levy_action(2.5, 0.8, 0.5), (1, 2, 3))
    kept = None
    for _ in range(4):
        core.step(action)
        assert core.status[0].tolist() == [FOUND, RUNNING]
        wind = core.plume.wind_at(core.pos)[0]
        np.testing.assert_array_equal(core.wind[0, 1], wind[1])
        if kept is None:
            kept = core.wind[0, 0].copy()
        else:
            np.testing.assert_array_equal(core.wind[0, 0], kept)
            assert not np.array_equal(wind[0], kept)


def test_readings_and_observations_follow_the_running_robot():
    """Gaussian plume, a robot walking up the plume axis: after every step prev_reading is the reading before
    the step and the observation is (C_t, dC_t) of the new readings (``observe``); the readings change."""
    cfg = make_config("paper", model="gaussian", start_x=(25.0, 25.0), start_y=(0.3, 0.3), start_heading=np.pi,
                      centre_rel_diff_scale=10.0)  # fmt: skip
    core = SearchCore(cfg)
    core.reset(seed=1)
    readings = [core.reading[0, 0]]
    for _ in range(4):
        core.step(levy_action(3.0, 1.0, 0.0)[None, None])
        assert core.status[0, 0] == RUNNING
        assert core.prev_reading[0, 0] == readings[-1]
        readings.append(core.reading[0, 0])
        np.testing.assert_array_equal(core.obs, observe(core))
        np.testing.assert_allclose(core.obs[0, 0], [readings[-1], readings[-1] - readings[-2]], rtol=1e-6)
    assert min(readings) > 0 and len(set(readings)) == len(readings)
