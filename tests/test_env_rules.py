"""The rule book against known answers: rewards, terminations, the Levy model's distributions, one code path."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from odor_marl import GaussianPlume, SearchCore, make_config, parallel_env
from odor_marl.envs.rendering import render_frame, save_video
from odor_marl.world.actions import wrap_angle
from odor_marl.world.core import STATUS


def _place(env, robot: int, xy, heading: float | None = None) -> None:
    env.core.pos[0, robot] = xy
    if heading is not None:
        env.core.heading[0, robot] = heading


def test_reaching_the_source_terminates_with_the_success_reward():
    env = parallel_env("paper", action_model="direct")
    env.reset(seed=0)
    _place(env, 0, (5.5, 0.3))
    _, rew, term, trunc, info = env.step({"robot_0": np.array([0.0, -1.0])})  # no turn, step 0
    assert rew["robot_0"] == 20.0 and term["robot_0"] and not trunc["robot_0"]
    assert STATUS[info["robot_0"]["status"]] == "found_source" and info["robot_0"]["found_source"] == 0
    assert env.agents == []


def test_leaving_the_area_terminates_with_the_penalty():
    env = parallel_env("paper", action_model="direct")
    env.reset(seed=0)
    _place(env, 0, (39.6, 0.0), heading=0.0)
    _, rew, term, _, info = env.step({"robot_0": np.array([0.0, 1.0])})  # straight on, 1 m
    assert rew["robot_0"] == -10.0 and term["robot_0"] and STATUS[info["robot_0"]["status"]] == "left_area"
    assert info["robot_0"]["distance_overhead"] == pytest.approx(
        info["robot_0"]["path_length"] / info["robot_0"]["straight_line_distance"]
    )


@pytest.mark.parametrize("variant", ["paper", "authors"])
def test_shaping_reward_is_eq_14(variant):
    env = parallel_env("paper", reward=variant)
    env.reset(seed=4)
    for _ in range(15):
        wind = env.core.wind[0, 0].copy()
        upwind = np.arctan2(-wind[1], -wind[0])
        path = env.core.path[0, 0]
        _, rew, term, trunc, info = env.step({"robot_0": np.array([0.3, 0.5, -0.2])})
        if term["robot_0"] or trunc["robot_0"]:
            break
        c, heading = info["robot_0"]["reading"], info["robot_0"]["heading"]
        gain = c / 30.0 * np.cos(upwind - heading)
        if variant == "authors":
            gain *= info["robot_0"]["path_length"] - path
        assert rew["robot_0"] == pytest.approx(-1.0 + gain, rel=1e-12, abs=1e-12)


def test_truncation_at_the_step_limit():
    env = parallel_env("paper", max_steps=3, action_model="direct")
    env.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, info = env.step({"robot_0": np.array([0.0, 0.0])})
    assert trunc["robot_0"] and not term["robot_0"] and info["robot_0"]["steps"] == 3
    assert STATUS[info["robot_0"]["status"]] == "truncated"


def _levy_core(n_worlds: int, **overrides) -> SearchCore:
    cfg = make_config("paper", start_heading=None, **overrides)
    core = SearchCore(cfg, n_worlds, plume=GaussianPlume(cfg.plume, batch_size=n_worlds))
    core.reset(seed=0)
    return core


def _action(mu: float, alpha: float, beta: float) -> np.ndarray:
    """Inverse of the rescale to mu in [1.02, 3], alpha and beta in [0, 1]."""
    return np.array([2 * (mu - 1.02) / (3 - 1.02) - 1, 2 * alpha - 1, 2 * beta - 1])


def test_levy_turns_are_wrapped_cauchy():
    """Eq. 11 with beta = 0: the turn 2 atan(rho tan(pi (rnd - 1/2))), rho = (1 - a) / (1 + a), is the
    wrapped Cauchy law with concentration a around the current heading."""
    alpha = 0.6
    core = _levy_core(4000)
    before = core.heading.copy()
    core.step(np.broadcast_to(_action(2.0, alpha, 0.0), (4000, 1, 3)))
    turn = wrap_angle(core.heading - before).ravel() % (2 * np.pi)
    assert stats.kstest(turn, stats.wrapcauchy(alpha).cdf).pvalue > 1e-3


def test_levy_steps_are_capped_pareto():
    """Eq. 12: P(M_l > m) = (m / L_min)^(1 - mu) for L_min <= m < 1 m, and the cap takes the rest."""
    mu, n = 2.2, 4000
    core = _levy_core(n)
    core.step(np.broadcast_to(_action(mu, 0.5, 0.5), (n, 1, 3)))
    step = core.path.ravel()
    capped = step >= 1.0 - 1e-12
    p_cap = 2.0 ** (1 - mu)
    assert abs(capped.mean() - p_cap) < 4 * np.sqrt(p_cap * (1 - p_cap) / n)
    free = step[~capped]
    cdf = lambda m: (1 - (m / 0.5) ** (1 - mu)) / (1 - p_cap)  # noqa: E731 (truncated Pareto)
    assert free.min() >= 0.5 and stats.kstest(free, cdf).pvalue > 1e-3


def test_beta_one_and_alpha_one_head_upwind():
    core = _levy_core(50)
    wind = core.wind.copy()
    core.step(np.broadcast_to(_action(2.0, 1.0, 1.0), (50, 1, 3)))
    np.testing.assert_allclose(wrap_angle(core.heading - np.arctan2(-wind[..., 1], -wind[..., 0])), 0.0, atol=1e-12)


def test_heading_blend_is_on_the_circle():
    """Blending -179 and 179 degrees halfway gives 180, not 0."""
    from odor_marl.world.actions import levy_turn

    h = levy_turn(np.array(1.0), np.array(0.5), np.radians(-179.0), np.radians(179.0), np.array(0.3))
    assert abs(wrap_angle(h - np.pi)) < 1e-9


def test_env_and_batched_core_give_identical_trajectories():
    """The ParallelEnv is a B = 1 view of the core: world b of a batch equals the env reset with seed b."""
    cfg = make_config("multi_4x2", max_steps=25)
    seeds = [3, 8, 21]
    core = SearchCore(cfg, batch_size=3)
    core.reset(seed=seeds)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (cfg.max_steps, 3, cfg.n_robots, 3))
    batch_pos, batch_rew = [], []
    for t in range(cfg.max_steps):
        _, rew, _, _ = core.step(actions[t])
        batch_pos.append(core.pos.copy())
        batch_rew.append(rew)
    for b, seed in enumerate(seeds):
        env = parallel_env(cfg)
        env.reset(seed=seed)
        for t in range(cfg.max_steps):
            if not env.agents:
                break
            _, rew, _, _, _ = env.step(
                {a: actions[t, b, i] for i, a in enumerate(env.possible_agents) if a in env.agents}
            )
            np.testing.assert_array_equal(env.core.pos[0], batch_pos[t][b])
            for i, a in enumerate(env.possible_agents):
                assert rew.get(a, 0.0) == batch_rew[t][b, i]


def test_sources_are_found_once_and_the_episode_ends_when_all_are():
    env = parallel_env("multi_4x2", action_model="direct")
    env.reset(seed=0)
    stay = {a: np.array([0.0, -1.0]) for a in env.agents}
    _place(env, 0, (5.0, -3.5))  # at source 0
    _place(env, 1, (5.5, -4.0))  # also at source 0, same step: both credited
    _, rew, term, _, info = env.step(stay)
    assert rew["robot_0"] == rew["robot_1"] == 20.0 and term["robot_0"] and term["robot_1"]
    assert env.core.found_by[0].tolist() == [0, -1]
    assert env.agents == ["robot_2", "robot_3"]
    _place(env, 2, (5.0, -4.2))  # source 0 is taken: no reward, keeps going
    _, rew, term, _, _ = env.step({a: stay[a] for a in env.agents})
    assert rew["robot_2"] < 0 and not term["robot_2"]
    _place(env, 3, (5.0, 4.5))  # the last source: robot 3 finds it, robot 2 ends with it
    _, rew, term, trunc, info = env.step({a: stay[a] for a in env.agents})
    assert rew["robot_3"] == 20.0 and term["robot_3"] and term["robot_2"] and not trunc["robot_2"]
    assert STATUS[info["robot_2"]["status"]] == "all_found" and info["robot_3"]["found_source"] == 1
    assert env.agents == []


def test_frozen_agents_stay_with_zero_reward_until_the_end():
    env = parallel_env("multi_4x2", action_model="direct", frozen_agents=True, max_steps=4)
    obs, _ = env.reset(seed=0)
    _place(env, 0, (5.0, -4.0))
    stay = {a: np.array([0.0, -1.0]) for a in env.agents}
    obs1, rew, term, trunc, _ = env.step(stay)
    assert rew["robot_0"] == 20.0 and not term["robot_0"] and env.agents == env.possible_agents
    obs2, rew, term, _, info = env.step({a: stay[a] for a in env.agents if a != "robot_0"})  # frozen may be omitted
    assert rew["robot_0"] == 0.0 and np.array_equal(obs2["robot_0"], obs1["robot_0"])
    assert STATUS[info["robot_0"]["status"]] == "found_source"
    for _ in range(2):
        _, _, term, trunc, _ = env.step(stay)
    assert term["robot_0"] and all(trunc[a] for a in ["robot_1", "robot_2", "robot_3"]) and env.agents == []


def test_observation_features_have_known_values():
    cfg = make_config("multi_4x2", observations=("wind", "heading", "position", "neighbours"), n_neighbours=2,
                      noise_gain=0.0)  # fmt: skip
    env = parallel_env(cfg)
    env.reset(seed=0)
    core = env.core
    core.pos[0] = [(30.0, 0.0), (31.0, 0.0), (30.0, 2.0), (20.0, 0.0)]
    core.heading[0] = np.pi  # facing -x, into the +x wind
    from odor_marl.world.observations import observe

    obs = observe(core)[0]
    np.testing.assert_allclose(obs[0, :2], [-1.0, 0.0], atol=1e-9)  # the wind blows from ahead
    np.testing.assert_allclose(obs[0, 2:4], [-1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(obs[0, 4:6], [30.0, 0.0])
    # Nearest two of robot 0: robot 1 is 1 m behind it, robot 2 is 2 m to its right (facing -x).
    np.testing.assert_allclose(obs[0, 6:8], [-1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(obs[0, 9:11], [0.0, -2.0], atol=1e-9)


def test_sensor_noise_and_threshold():
    """Readings are max(C + noise, 0), zeroed below the threshold: where C = 0 a reading of noise
    std 0.5 passes a threshold of 0.2 with probability P(n >= 0.4) = 0.345."""
    quiet = SearchCore(make_config("paper"), batch_size=100)
    noisy = SearchCore(make_config("paper", sensor_noise=0.5, detection_threshold=0.2), batch_size=100)
    quiet.reset(seed=0)
    noisy.reset(seed=0)
    c0, c1 = quiet.reading[:, 0], noisy.reading[:, 0]
    assert np.all((c1 == 0.0) | (c1 >= 0.2))
    dark = c0 == 0.0
    assert dark.sum() >= 50
    assert abs((c1[dark] > 0).mean() - stats.norm.sf(0.4)) < 0.15


def test_rgb_frames_and_videos(tmp_path):
    env = parallel_env("multi_4x2", render_mode="rgb_array", max_steps=3)
    env.reset(seed=0)
    frames = [env.render()]
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
        frames.append(env.render())
    assert frames[0].dtype == np.uint8 and frames[0].ndim == 3 and frames[0].shape[2] == 3
    assert not np.array_equal(frames[0], frames[-1])
    gif = save_video(frames, tmp_path / "episode.gif")
    from PIL import Image

    assert Image.open(gif).n_frames == len(frames)
    pytest.importorskip("imageio_ffmpeg")
    mp4 = save_video(frames, tmp_path / "episode.mp4")
    assert mp4.stat().st_size > 1000
    with pytest.raises(ValueError, match="gif or .mp4"):
        save_video(frames, tmp_path / "x.avi")
    with pytest.warns(UserWarning, match="render_mode"):
        assert parallel_env("paper").render() is None  # no render_mode: a warning, no frame
    one = render_frame(env.core)
    assert one.shape == frames[0].shape


def test_gaussian_plume_can_stand_in_for_the_filament_plume():
    cfg = make_config("paper", noise_gain=0.0)
    core = SearchCore(cfg, 2, plume=GaussianPlume(replace(cfg.plume), batch_size=2))
    obs = core.reset(seed=[0, 1])
    assert obs.shape == (2, 1, 2) and np.isfinite(obs).all()
