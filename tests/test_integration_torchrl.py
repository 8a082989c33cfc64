"""The TorchRL view (odor_marl.integrations.torchrl) and the TorchRL examples."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.integration

pytest.importorskip("torchrl")

import torch  # noqa: E402
from torchrl.envs.utils import check_env_specs, step_mdp  # noqa: E402

from odor_marl import parallel_env  # noqa: E402
from odor_marl.integrations.torchrl import GROUP, make_torchrl_env  # noqa: E402

PRESET = "multi_4x2"


def world_seeds(seed: int, world: int, n: int) -> list[int]:
    """The documented seeds of world ``world``'s first ``n`` episodes after ``set_seed(seed)``."""
    rng = np.random.default_rng(seed + world)
    return [seed + world] + [int(rng.integers(2**31)) for _ in range(n - 1)]


def random_rollout(env, steps: int, reset_done: bool) -> torch.Tensor:
    """``steps`` steps of uniform random actions; done worlds are reset (partially) if ``reset_done``."""
    torch.manual_seed(0)
    td, out = env.reset(), []
    for _ in range(steps):
        td[GROUP, "action"] = torch.rand(env.full_action_spec[GROUP, "action"].shape) * 2 - 1
        if reset_done:
            td, nxt = env.step_and_maybe_reset(td)
        else:
            td = env.step(td)
            nxt = step_mdp(td, reward_keys=env.reward_keys, done_keys=env.done_keys, action_keys=env.action_keys)
        out.append(td)
        td = nxt
    return torch.stack(out, dim=1)  # (B, T)


def check_world(data, b: int, seeds: list[int], **overrides) -> int:
    """World b of ``data`` (B, T) equals the ParallelEnv's episodes of ``seeds``; returns the episode count."""
    pz, t, episodes, steps = parallel_env(PRESET, **overrides), 0, 0, data.shape[1]
    while t < steps:
        obs, _ = pz.reset(seed=seeds[episodes])
        episodes += 1
        assert np.array_equal(np.stack(list(obs.values())), data[GROUP, "observation"][b, t].numpy())
        while t < steps and pz.agents:
            action = data[GROUP, "action"][b, t].numpy()
            names = list(pz.agents)
            obs, reward, term, trunc, _ = pz.step({a: action[int(a.split("_")[1])] for a in names})
            nxt = data["next"][b, t]
            for i, a in enumerate(pz.possible_agents):
                r = nxt[GROUP, "reward"][i, 0].item()
                if a in names:
                    assert np.array_equal(obs[a], nxt[GROUP, "observation"][i].numpy())
                    assert r == np.float32(reward[a])
                    assert nxt[GROUP, "terminated"][i, 0].item() == term[a]
                    assert nxt[GROUP, "truncated"][i, 0].item() == trunc[a]
                else:  # finished earlier: zero reward, done stays set
                    assert r == 0.0 and nxt[GROUP, "done"][i, 0].item()
                assert nxt[GROUP, "mask"][i].item() == (a in pz.agents)
            assert np.array_equal(pz.state(), nxt["state"].numpy())
            assert nxt["done"].item() == (not pz.agents)
            t += 1
    return episodes


def test_check_env_specs():
    check_env_specs(make_torchrl_env(PRESET, num_worlds=3, seed=0))


def test_episodes_equal_parallel_env_without_resets():
    env = make_torchrl_env(PRESET, num_worlds=3, seed=11, max_steps=25)
    data = random_rollout(env, 25, reset_done=False)
    assert data["next", "done"][:, -1].all()
    for b in range(3):
        assert check_world(data, b, world_seeds(11, b, 1), max_steps=25) == 1


def test_episodes_equal_parallel_env_with_partial_resets():
    env = make_torchrl_env(PRESET, num_worlds=3, seed=0)
    data = random_rollout(env, 170, reset_done=True)
    ended = data["next", "done"].squeeze(-1)  # (B, T)
    assert ((ended.sum(0) > 0) & (ended.sum(0) < 3)).any(), "no partial reset happened"
    for b in range(3):
        n = check_world(data, b, world_seeds(0, b, 4))
        assert n == int(ended[b].sum()) + (not ended[b, -1])
        assert env.episode_seeds[b] == world_seeds(0, b, n + ended[b, -1].item())[-1]


def test_reset_mask_resets_only_those_worlds():
    env = make_torchrl_env(PRESET, num_worlds=2, seed=0)
    td = env.reset()
    td[GROUP, "action"] = torch.zeros(2, 4, 3)
    td = env.step(td)["next"]
    before = td.clone()
    td["_reset"] = torch.tensor([[True], [False]])
    out = env.reset(td)
    seed = world_seeds(0, 0, 2)[1]
    obs, _ = parallel_env(PRESET).reset(seed=seed)
    assert np.array_equal(out[GROUP, "observation"][0].numpy(), np.stack(list(obs.values())))
    assert torch.equal(out[GROUP, "observation"][1], before[GROUP, "observation"][1])
    assert np.array_equal(env.core.obs[1], before[GROUP, "observation"][1].numpy())
    assert env.episode_seeds.tolist() == [seed, 1]



@pytest.mark.parametrize(
    "example, argv",
    [
        ("torchrl_mappo", ["--algo", "mappo", "--worlds", "4", "--frames", "3200", "--frames-per-batch", "800"]),
        ("torchrl_mappo", ["--algo", "ippo", "--worlds", "4", "--frames", "1600", "--frames-per-batch", "800"]),
        ("torchrl_wrapper", ["--algo", "mappo", "--frames", "1200", "--frames-per-batch", "300"]),
    ],
)
@pytest.mark.slow
def test_example_smoke_training(example, argv, load_example):
    history = load_example(example).main([*argv, "--epochs", "2", "--minibatch", "200"])
    assert history and all(math.isfinite(h["loss"]) for h in history)
    assert sum(h["episodes"] for h in history) > 0
