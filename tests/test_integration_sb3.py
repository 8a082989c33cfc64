"""The Stable-Baselines3 VecEnv (odor_marl.integrations.sb3) and the SB3 examples."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.integration

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.logger import configure  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.utils import check_for_correct_spaces, is_vectorized_observation  # noqa: E402
from stable_baselines3.common.vec_env import VecCheckNan, VecEnv, VecMonitor, VecNormalize  # noqa: E402

from odor_marl import parallel_env  # noqa: E402
from odor_marl.envs.search_env import INFO_KEYS  # noqa: E402
from odor_marl.integrations.sb3 import CheckFiniteLosses, SearchVecEnv, make_sb3_vec_env  # noqa: E402

PRESET = "multi_4x2"
N = 4


def random_actions(rng: np.random.Generator, venv: VecEnv) -> np.ndarray:
    return rng.uniform(-1, 1, (venv.num_envs, *venv.action_space.shape)).astype(np.float32)


def test_vec_env_passes_sb3_checks():
    venv = make_sb3_vec_env(PRESET, num_worlds=2, seed=0, max_steps=12)
    par = parallel_env(PRESET)
    assert isinstance(venv, VecEnv) and venv.num_envs == 2 * N
    check_for_correct_spaces(venv, par.observation_space("robot_0"), par.action_space("robot_0"))
    obs = venv.reset()
    assert obs.shape == (2 * N, venv.observation_space.shape[0]) and obs.dtype == np.float32
    assert is_vectorized_observation(obs, venv.observation_space)
    assert all(venv.observation_space.contains(o) for o in obs)
    rng = np.random.default_rng(0)
    ended, truncated = 0, 0
    for _ in range(30):  # max_steps 12: every world resets at least twice
        obs, rewards, dones, infos = venv.step(random_actions(rng, venv))
        assert obs.shape == (2 * N, venv.observation_space.shape[0]) and obs.dtype == np.float32
        assert all(venv.observation_space.contains(o) for o in obs)
        assert rewards.shape == (2 * N,) and rewards.dtype == np.float32 and dones.dtype == bool
        assert isinstance(infos, list) and len(infos) == 2 * N and all(isinstance(i, dict) for i in infos)
        for world in range(2):  # all robots of a world end together
            assert len(set(dones[world * N : (world + 1) * N])) == 1
        for done, info in zip(dones, infos, strict=True):
            assert done == ("terminal_observation" in info)
            if done:
                assert venv.observation_space.contains(info["terminal_observation"])
                assert set(INFO_KEYS) <= set(info) and isinstance(info["TimeLimit.truncated"], bool)
                ended += 1
                truncated += info["TimeLimit.truncated"]
    assert ended >= 4 * N and truncated > 0
    assert venv.get_attr("render_mode") == [None] * (2 * N)
    assert venv.get_attr("world") == [i // N for i in range(2 * N)]
    assert venv.get_attr("agent", [5]) == ["robot_1"]
    assert venv.get_attr("episode_seed", 0) == [int(venv.episode_seeds[0])]
    assert venv.env_is_wrapped(Monitor) == [False] * (2 * N)
    assert venv.has_attr("config") and not venv.has_attr("no_such_attribute")
    venv.set_attr("note", 1)
    assert venv.get_attr("note") == [1] * (2 * N)
    assert venv.env_method("get_attr", "robot", indices=None) == [venv.get_attr("robot")] * (2 * N)
    with pytest.raises(ValueError, match="indices=None"):
        venv.set_attr("note", 2, indices=[0])
    with pytest.raises(ValueError, match="indices=None"):
        venv.env_method("close", indices=[1, 2])
    # SB3's wrappers on top, with its NaN/inf check on every step
    wrapped = VecNormalize(VecMonitor(VecCheckNan(make_sb3_vec_env(PRESET, 2, seed=0, max_steps=5), True)))
    wrapped.reset()
    for _ in range(12):
        wrapped.step(random_actions(rng, wrapped))
    assert wrapped.venv.episode_count >= 2 * 2 * N  # VecMonitor saw every robot of both worlds end twice or more
    wrapped.close()


def test_errors():
    venv = SearchVecEnv(PRESET, num_worlds=1)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((N, 3), np.float32))
    venv.reset()
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((N, 2), np.float32))
    with pytest.raises(ValueError, match="seed"):
        venv.seed(-1)
        venv.reset()
    with pytest.raises(ValueError, match="num_worlds"):
        SearchVecEnv(PRESET, num_worlds=0)


def test_seeding():
    a, b = make_sb3_vec_env(PRESET, num_worlds=2), make_sb3_vec_env(PRESET, num_worlds=2)
    assert a.seed(7) == [7] * N + [8] * N
    b.seed(7)
    assert np.array_equal(a.reset(), b.reset()) and list(a.episode_seeds) == [7, 8]
    a.reset()  # without seed(): the worlds' generators draw the next seeds
    assert list(a.episode_seeds) == [int(np.random.default_rng(7 + w).integers(2**31)) for w in range(2)]
    assert len(set(a.seed())) == 2  # a random seed, as SB3's seed(None)


def compare_with_parallel_envs(venv: SearchVecEnv, seed: int, steps: int, **overrides) -> tuple[int, int]:
    """Step ``venv`` and, for each world b, ``parallel_env(frozen_agents=True)`` reset with ``seed + b`` (then
    without a seed), with the same random actions; assert both agree exactly. Returns (episodes ended, of
    them by the step limit)."""
    worlds = venv.num_worlds
    pars = [parallel_env(PRESET, frozen_agents=True, **overrides) for _ in range(worlds)]
    venv.seed(seed)
    obs = venv.reset()
    par_obs = [par.reset(seed=seed + b)[0] for b, par in enumerate(pars)]
    rng = np.random.default_rng(seed)
    ended = by_limit = 0
    for t in range(steps):
        for b, par in enumerate(pars):
            assert np.array_equal(obs[b * N : (b + 1) * N], np.stack([par_obs[b][a] for a in par.possible_agents]))
            assert venv.episode_seeds[b] == par.episode_seed
        actions = random_actions(rng, venv)
        obs, rewards, dones, infos = venv.step(actions)
        for b, par in enumerate(pars):
            out = par.step({a: actions[b * N + i] for i, a in enumerate(par.possible_agents)})
            p_obs, p_rew, p_term, p_trunc, p_info = out
            for i, a in enumerate(par.possible_agents):
                k = b * N + i
                assert rewards[k] == np.float32(p_rew[a]), (t, b, a)
                assert dones[k] == (p_term[a] or p_trunc[a]), (t, b, a)
                if dones[k]:
                    assert np.array_equal(infos[k]["terminal_observation"], p_obs[a])
                    assert infos[k]["TimeLimit.truncated"] == (p_trunc[a] and not p_term[a])
                    for key in INFO_KEYS:
                        assert np.array_equal(infos[k][key], p_info[a][key], equal_nan=True), key
            if not par.agents:  # the episode is over: the VecEnv has started the next one
                ended += 1
                by_limit += any(p_trunc.values())
                p_obs = par.reset()[0]
            par_obs[b] = p_obs
    return ended, by_limit


def test_trajectories_equal_the_frozen_parallel_env():
    """Three worlds, 130 steps of the 100-step preset: every world crosses an auto-reset."""
    ended, _ = compare_with_parallel_envs(make_sb3_vec_env(PRESET, num_worlds=3), seed=11, steps=130)
    assert ended >= 3


def test_trajectories_equal_across_several_resets():
    """A 10-step limit: episodes end by truncation, worlds reset several times, in cohorts that split."""
    venv = make_sb3_vec_env(PRESET, num_worlds=2, max_steps=10)
    ended, by_limit = compare_with_parallel_envs(venv, seed=3, steps=35, max_steps=10)
    assert ended >= 6 and by_limit > 0


def test_equals_supersuit_vec_env():
    """The same seeds give SuperSuit's vec env (frozen agents) exactly, auto-resets included."""
    ss = pytest.importorskip("supersuit")
    venv = make_sb3_vec_env(PRESET, num_worlds=2, seed=5, max_steps=10)
    sup = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(parallel_env(PRESET, frozen_agents=True, max_steps=10)),
                                2, num_cpus=0, base_class="stable_baselines3")  # fmt: skip
    assert np.array_equal(venv.reset(), sup.venv.reset(seed=5)[0])
    rng = np.random.default_rng(0)
    for _ in range(25):
        actions = random_actions(rng, venv)
        for mine, theirs in zip(venv.step(actions)[:3], sup.step(actions)[:3], strict=True):
            assert np.array_equal(mine, theirs)
    sup.close()


def test_check_finite_losses_raises_on_nan():
    model = PPO("MlpPolicy", make_sb3_vec_env(PRESET, num_worlds=1), n_steps=8, batch_size=8)
    check = CheckFiniteLosses()
    model.set_logger(configure(None, []))
    check.init_callback(model)
    model.logger.record("train/value_loss", 1.5)
    check.on_rollout_start()
    assert check.losses == {"train/value_loss": 1.5}
    model.logger.record("train/value_loss", float("nan"))
    with pytest.raises(FloatingPointError, match="value_loss"):
        check.on_rollout_start()



@pytest.mark.parametrize(
    "name, argv",
    [
        ("sb3_ppo_batched", ["--timesteps", "1024", "--num-worlds", "2"]),
        ("sb3_ppo_supersuit", ["--timesteps", "1024", "--num-worlds", "2"]),
        ("sb3_sac_single", ["--timesteps", "200", "--learning-starts", "100"]),
    ],
)
@pytest.mark.filterwarnings("ignore:The `render_mode` attribute is not defined")  # SuperSuit's ConcatVecEnv
def test_example_smoke(name, argv, capsys, load_example):
    if name == "sb3_ppo_supersuit":
        pytest.importorskip("supersuit")
    assert load_example(name).main(argv) == 0
    out = capsys.readouterr().out
    assert "mean episode reward" in out and "loss" in out
