"""The env follows PettingZoo and Gymnasium to the letter, is deterministic, and rejects bad input."""

from __future__ import annotations

import json
import pickle

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import odor_marl
from odor_marl import make_config, parallel_env
from odor_marl.envs.gym_env import PlumeSearchEnv
from odor_marl.world.core import FOUND, STATUS
from odor_marl.world.tasks import gym_ids

#: Every preset and task: PettingZoo's six tests run on each (``test_pettingzoo_tests``).
PRESET_NAMES = sorted(odor_marl.PRESETS)


def _can_finish_within(config, steps: int) -> bool:
    """Whether some start lets a robot reach the arena's edge or a source's disc within ``steps`` full steps."""
    p, reach = config.plume, steps * config.max_step
    (x0, x1), (y0, y1) = config.start_x, config.start_y
    boxes = [(y0, y1), (-y1, -y0)] if config.start_mirror else [(y0, y1)]
    edge = min(x0 - p.x_min, p.x_max - x1, min(lo for lo, _ in boxes) - p.y_min, p.y_max - max(hi for _, hi in boxes))
    to_source = min(np.hypot(max(x0 - sx, 0.0, sx - x1), max(lo - sy, 0.0, sy - hi))
                    for sx, sy in p.sources for lo, hi in boxes)  # fmt: skip
    return edge <= reach or to_source <= reach + config.success_radius


def test_which_presets_max_cycles_test_runs_on():
    assert not _can_finish_within(make_config("paper"), 4) and not _can_finish_within(make_config("multi_8x3"), 4)
    assert _can_finish_within(make_config("search_lateral_v0"), 4)  # starts 1 m from the edge
    assert _can_finish_within(make_config("paper", start_x=(10.0, 12.0)), 4)  # starts 3 m from the source's disc


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_pettingzoo_tests(name):
    """PettingZoo's own tests on ``name``: the parallel API in both agent modes, the AEC API, both seed tests
    (the same seed gives the same episodes, infos included: no NaN placeholder that never equals itself),
    ``max_cycles_test`` (through ``odor_search_v0``, whose ``max_cycles`` is the step limit; it assumes that no
    agent finishes within its 4 cycles, so it runs where no robot can: not on the benchmark's tasks, whose robots
    may start 1-2 m from the arena's edge) and ``render_test``. Cycles are few: each test's checks hold from the
    first step, and the long-episode behaviour is tested elsewhere (``test_env_rules.py``)."""
    from functools import partial
    from types import SimpleNamespace

    from pettingzoo.test import max_cycles_test, parallel_seed_test, render_test, seed_test

    from odor_marl.envs import odor_search_v0

    for frozen in (False, True):
        env = parallel_env(name, frozen_agents=frozen)
        parallel_api_test(env, num_cycles=40)
        space = env.observation_space("robot_0")
        assert space.dtype == np.float32 and np.isfinite(space.low).all() and np.isfinite(space.high).all()
        assert space == env.observation_space(env.possible_agents[-1])
    api_test(odor_marl.env(name), num_cycles=20)
    parallel_seed_test(partial(parallel_env, name), num_cycles=20)
    seed_test(partial(odor_marl.env, name), num_cycles=20)
    if not _can_finish_within(make_config(name), 4):  # max_cycles_test assumes no agent ends in its 4 cycles
        max_cycles_test(SimpleNamespace(parallel_env=partial(odor_search_v0.parallel_env, name),
                                        env=partial(odor_search_v0.env, name)))  # fmt: skip
    render_test(lambda render_mode=None: odor_marl.env(name, render_mode=render_mode, max_steps=3))


@pytest.mark.parametrize("frozen", [False, True])
@pytest.mark.parametrize("name", ["paper", "multi_4x2"])
def test_parallel_api_over_whole_episodes(name, frozen):
    parallel_api_test(parallel_env(name, frozen_agents=frozen), num_cycles=200)


def test_gymnasium_env_passes_the_checker():
    env = gymnasium.make("odor_marl/PlumeSearch-v0", config="paper_test")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and STATUS[info["status"]] == "running"


def _rollout(env, seed: int, action_seed: int = 0) -> list:
    """Whole episode with actions from a seeded generator: every observation, reward, flag and info."""
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    record = [(obs, infos)]
    while env.agents:
        actions = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
        record.append(env.step(actions))
    return record


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    return a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b))


@pytest.mark.parametrize("name", ["paper", "multi_4x2"])
def test_whole_episodes_are_deterministic(name):
    env = parallel_env(name)
    first, again, other = _rollout(env, 5), _rollout(env, 5), _rollout(env, 6)
    assert len(first) > 2 and _same(first, again)
    assert not _same(first, other)
    # A fresh env and resets without a seed continue the same seeded sequence.
    env2 = parallel_env(name)
    env.reset(seed=11)
    env2.reset(seed=11)
    assert _same(_rollout_unseeded(env), _rollout_unseeded(env2))


def _rollout_unseeded(env) -> list:
    out = []
    for _ in range(2):
        obs, _ = env.reset()
        out.append(obs)
    return out


def test_out_of_range_actions_are_clipped():
    a, b = parallel_env("paper"), parallel_env("paper")
    a.reset(seed=1)
    b.reset(seed=1)
    for _ in range(10):
        if not a.agents:
            break
        ra = a.step({"robot_0": np.array([5.0, -7.0, 1.0])})
        rb = b.step({"robot_0": np.array([1.0, -1.0, 1.0])})
        assert _same(ra, rb)


def test_actions_as_lists_float32_or_integers_step_as_float64_arrays():
    """The stacked fast path converts as the per-robot one did: exact values give the same episode."""
    a, b = parallel_env("multi_4x2"), parallel_env("multi_4x2")
    a.reset(seed=3), b.reset(seed=3)
    forms = (lambda v: v.tolist(), lambda v: v.astype(np.float32), lambda v: v, lambda v: v.astype(int))
    for t in range(5):
        values = [np.array([0.5, -0.25, 0.0]) * (-1) ** (t + i) for i in range(3)] + [np.array([1.0, -1.0, 0.0])]
        out_a = a.step(dict(zip(a.agents, values, strict=True)))
        out_b = b.step({x: form(v) for x, form, v in zip(b.agents, forms, values, strict=True)})
        assert all(np.array_equal(out_a[0][x], out_b[0][x]) for x in out_a[0]) and out_a[1] == out_b[1]


def test_bad_actions_name_the_problem():
    env = parallel_env("multi_4x2")
    env.reset(seed=0)
    good = {a: np.zeros(3) for a in env.agents}
    with pytest.raises(ValueError, match="robot_9"):
        env.step({**good, "robot_9": np.zeros(3)})
    with pytest.raises(ValueError, match="missing actions.*robot_3"):
        env.step({a: v for a, v in good.items() if a != "robot_3"})
    with pytest.raises(ValueError, match=r"robot_1 must have shape \(3,\)"):
        env.step({**good, "robot_1": np.zeros(2)})
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="robot_2 is not finite"):
            env.step({**good, "robot_2": np.array([0.0, bad, 0.0])})
    with pytest.raises(ValueError, match="dict"):
        env.step([np.zeros(3)] * 4)
    with pytest.raises(ValueError, match="unknown agent"):
        env.observation_space("robot_7")
    env.step(good)  # the failed calls changed nothing
    assert env.core.t.tolist() == [1]


def test_bad_config_names_the_problem(tmp_path):
    with pytest.raises(ValueError, match="not a preset"):
        parallel_env("papr")
    with pytest.raises(ValueError, match="unknown config field 'n_robot'"):
        parallel_env("paper", n_robot=2)
    with pytest.raises(ValueError, match="n_robots"):
        parallel_env("paper", n_robots=0)
    with pytest.raises(ValueError, match="success_radius"):
        parallel_env("paper", start_x=(6.0, 8.0), start_y=(-1.0, 1.0))
    with pytest.raises(ValueError, match="neighbours"):
        parallel_env("paper", observations=("concentration", "neighbours"))
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env("paper", render_mode="ascii")
    with pytest.raises(ValueError, match="does not exist"):
        parallel_env(tmp_path / "missing.yaml")


def test_config_from_files_and_overrides(tmp_path):
    (tmp_path / "c.yaml").write_text("base: multi_4x2\nmax_steps: 30\nplume:\n  noise_gain: 2.0\n")
    cfg = make_config(tmp_path / "c.yaml", wind_speed=0.5)
    assert cfg.n_robots == 4 and cfg.max_steps == 30
    assert cfg.plume.noise_gain == 2.0 and cfg.plume.wind_speed == 0.5 and cfg.plume.n_sources == 2
    (tmp_path / "c.json").write_text(json.dumps(cfg.to_dict()))
    assert make_config(tmp_path / "c.json") == cfg
    assert make_config(cfg.to_dict()) == cfg


def test_env_is_picklable():
    env = parallel_env("multi_4x2", max_steps=20)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config
    assert _same(_rollout(clone, 2), _rollout(env, 2))


def test_state_is_in_the_state_space():
    env = parallel_env("multi_8x3")
    env.reset(seed=0)
    for _ in range(5):
        assert env.state_space.contains(env.state())
        env.step({a: env.action_space(a).sample() for a in env.agents})


def test_gymnasium_make_registered_on_import():
    assert "odor_marl/PlumeSearch-v0" in gymnasium.registry
    env = gymnasium.make("odor_marl/PlumeSearch-v0", config="paper", max_steps=5)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, info = env.step(env.action_space.sample())
        done = term or trunc
    assert "distance_overhead" in info
    with pytest.raises(ValueError, match="single-robot"):
        gymnasium.make("odor_marl/PlumeSearch-v0", config="multi_4x2")
    assert odor_marl.__version__


def test_infos_are_numbers_with_the_same_keys_every_step():
    from odor_marl.envs.search_env import INFO_KEYS

    env = parallel_env("multi_4x2", max_steps=12)
    _, infos = env.reset(seed=2)
    rng = np.random.default_rng(0)
    seen = [infos]
    while env.agents:
        seen.append(env.step({a: rng.uniform(-1, 1, 3) for a in env.agents})[4])
    for step in seen:
        for info in step.values():
            assert tuple(info) == INFO_KEYS
            assert all(isinstance(v, int | float | np.ndarray) and not isinstance(v, str) for v in info.values())
    assert all(i["distance_overhead"] == 1.0 and i["straight_line_distance"] == 0.0 for i in seen[0].values())
    assert all(np.isfinite(v).all() for step in seen for i in step.values() for v in i.values())  # no NaN placeholder
    last = {a: i for step in seen for a, i in step.items() if i["status"] != 0}  # each robot's final info
    core = env.core
    straight, overhead = core.distance_overhead()
    for a, i in last.items():  # the last info holds the paper's figures
        k = env.possible_agents.index(a)
        assert i["straight_line_distance"] == straight[0, k] and i["distance_overhead"] == overhead[0, k]


def test_public_space_dicts_and_actions_for_finished_robots():
    env = parallel_env("multi_4x2", max_steps=30)
    assert env.observation_spaces["robot_1"] is env.observation_space("robot_1")
    assert env.action_spaces["robot_3"] is env.action_space("robot_3")
    env.reset(seed=0)
    env.core.status[0, 3] = 2  # robot_3 has finished (left the area)
    env.agents.remove("robot_3")
    before = env.core.pos[0, 3].copy()
    env.step({a: np.zeros(3) for a in env.possible_agents})  # TorchRL sends an action for every robot
    np.testing.assert_array_equal(env.core.pos[0, 3], before)
    with pytest.raises(ValueError, match="unknown agents"):
        env.step({"robot_9": np.zeros(3), **{a: np.zeros(3) for a in env.agents}})


def test_a_frozen_episode_ends_all_terminated_or_all_truncated():
    env = parallel_env("multi_4x2", frozen_agents=True, max_steps=8)
    env.reset(seed=1)
    env.core.status[0, 0] = 1  # robot_0 found a source early and froze
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(3) for a in env.agents})
    assert all(trunc.values()) and term["robot_0"] and not term["robot_1"]  # RLlib ends on all(truncated)


def test_a_last_step_that_mixes_found_and_truncated_robots_ends_all_truncated():
    """Without frozen agents, a robot that finds a source at the step limit leaves with terminated and
    truncated, so that the robots leaving then are all truncated: RLlib's wrapper ends an episode only on
    all(terminated) or all(truncated), and crashed on the next step ("call reset() first") otherwise."""
    env = parallel_env("multi_4x2", max_steps=8)
    env.reset(seed=1)
    real = env.core.step

    def found_at_the_limit(actions):  # what the core returns when robot_0 reaches a source at the limit
        obs, reward, terminated, truncated = real(actions)
        if truncated[0, 0]:
            env.core.status[0, 0] = FOUND
            terminated[0, 0], truncated[0, 0] = True, False
        return obs, reward, terminated, truncated

    env.core.step = found_at_the_limit
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(3) for a in env.agents})
    assert term == {a: a == "robot_0" for a in trunc} and all(trunc.values())


def test_the_pettingzoo_module_convention():
    from odor_marl.envs import odor_search_v0

    api_test(odor_search_v0.env("multi_4x2"), num_cycles=30)
    assert isinstance(odor_search_v0.parallel_env("paper"), odor_search_v0.raw_env)
    env = odor_search_v0.parallel_env("paper", render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render("rgb_array").ndim == 3  # RLlib passes the mode


def test_env_is_the_aec_factory():
    from pettingzoo.utils.env import AECEnv

    assert isinstance(odor_marl.env("paper"), AECEnv) and odor_marl.env is odor_marl.aec_env


@pytest.mark.parametrize("env_id, preset", list(gym_ids().items()))
def test_every_single_robot_task_has_a_gymnasium_id_that_passes_the_checker(env_id, preset):
    env = gymnasium.make(env_id)
    assert env.unwrapped.config == make_config(preset)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=3)
    direct = PlumeSearchEnv(preset)
    assert np.array_equal(obs, direct.reset(seed=3)[0])  # the id is the preset, nothing else
