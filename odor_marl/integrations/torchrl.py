"""The search as a natively batched TorchRL env: B worlds, the N robots one agent group ``"robots"``.

    env = make_torchrl_env("multi_4x2", num_worlds=64, seed=0)
    td = env.reset()                                   # batch (B,)
    td = env.rand_step(td)                             # or a policy writing ("robots", "action")

Keys, all float32 or bool tensors on the CPU (D observation size, A action size, S state size):

``("robots", "observation")`` (B, N, D)   each robot's observation (a finished robot keeps its last one)
``("robots", "mask")``        (B, N)      robots still running (they act at this step)
``("robots", "action")``      (B, N, A)   in [-1, 1] (clipped); finished robots' actions are ignored
``("robots", "reward")``      (B, N, 1)   0 for finished robots
``("robots", "done" | "terminated" | "truncated")`` (B, N, 1)  each robot's own outcome, set when it
                                          finishes and kept until its world resets
``"done" | "terminated" | "truncated"``   (B, 1)  per world: done once every robot has finished;
                                          truncated if the step limit stopped a robot, else terminated
``"state"``                   (B, S)      ``SearchCore.state()``, for centralised critics

Resets are partial: a ``"_reset"`` (B, 1) mask resets those worlds only (TorchRL's collectors pass the
done ones). Seeding: ``set_seed(s)``; world b then runs seed ``s + b`` first and afterwards seeds drawn
from ``np.random.default_rng(s + b).integers(2**31)``, so world b replays exactly the episodes of
``odor_marl.parallel_env(config)`` reset with ``seed=s + b`` and then without a seed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from odor_marl.seeds import EpisodeSeeds
from odor_marl.world.config import SearchConfig, make_config
from odor_marl.world.core import SearchCore, state_bounds

GROUP = "robots"


class OdorSearchTorchRLEnv(EnvBase):
    """``num_worlds`` worlds of the search for ``config`` (see the module docstring for keys and seeding)."""

    def __init__(self, config: str | Path | SearchConfig | dict = "multi_4x2", num_worlds: int = 1,
                 seed: int | None = None, device: str | torch.device = "cpu", **overrides: Any) -> None:  # fmt: skip
        if isinstance(num_worlds, bool) or not isinstance(num_worlds, int | np.integer) or num_worlds < 1:
            raise ValueError(f"num_worlds must be an integer >= 1, got {num_worlds!r}")
        num_worlds = int(num_worlds)
        super().__init__(device=device, batch_size=torch.Size([num_worlds]))
        self.num_worlds = num_worlds
        self.config = make_config(config, **overrides)
        self.core = SearchCore(self.config, num_worlds)  # one core: worlds restart alone (partial resets)
        self._started = False
        shape = (num_worlds, self.config.n_robots)
        self._terminated, self._truncated = np.zeros(shape, bool), np.zeros(shape, bool)
        self.episode_seeds = np.zeros(num_worlds, np.int64)  # each world's current episode seed
        self._make_specs()
        self._set_seed(seed)

    def _make_specs(self) -> None:
        b, n, d = self.num_worlds, self.config.n_robots, self.core.obs_size
        a, dev = self.config.action_size, self.device
        low, high = (torch.as_tensor(x).expand(b, n, d) for x in self.core.obs_bounds)
        s_low, s_high = (torch.as_tensor(x).expand(b, x.size) for x in state_bounds(self.config))

        def flags(*shape: int) -> Categorical:
            return Categorical(2, shape=shape, dtype=torch.bool, device=dev)

        def done_keys(*shape: int) -> dict[str, Categorical]:
            return {k: flags(*shape, 1) for k in ("done", "terminated", "truncated")}

        robots = {"observation": Bounded(low, high, shape=(b, n, d), dtype=torch.float32, device=dev),
                  "mask": flags(b, n)}  # fmt: skip
        self.full_observation_spec = Composite(
            {GROUP: Composite(robots, shape=(b, n)), "state": Bounded(s_low, s_high, dtype=torch.float32, device=dev)},
            shape=(b,), device=dev,
        )  # fmt: skip
        action = Bounded(-1.0, 1.0, shape=(b, n, a), dtype=torch.float32, device=dev)
        self.full_action_spec = Composite({GROUP: Composite(action=action, shape=(b, n))}, shape=(b,), device=dev)
        reward = Unbounded(shape=(b, n, 1), dtype=torch.float32, device=dev)
        self.full_reward_spec = Composite({GROUP: Composite(reward=reward, shape=(b, n))}, shape=(b,), device=dev)
        self.full_done_spec = Composite(
            {**done_keys(b), GROUP: Composite(done_keys(b, n), shape=(b, n))}, shape=(b,), device=dev
        )

    # ------------------------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        """World b's next episode runs seed ``seed + b``, later ones draw from ``default_rng(seed + b)``."""
        if seed is None:
            seed = int(np.random.default_rng().integers(2**31))
        self._seeds = EpisodeSeeds(int(seed) if isinstance(seed, np.integer) else seed, self.num_worlds)

    # ------------------------------------------------------------------------------- reset, step
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        """Reset the worlds ``tensordict["_reset"]`` (B, 1) marks, or all of them."""
        mask = None if tensordict is None else tensordict.get("_reset", None)
        worlds = np.arange(self.num_worlds)
        if mask is not None:
            worlds = worlds[mask.reshape(self.num_worlds, -1).any(-1).cpu().numpy()]
        if not self._started:  # the first reset starts every world
            worlds, self._started = np.arange(self.num_worlds), True
        if len(worlds):
            self.episode_seeds[worlds] = self._seeds.next(worlds)
            full = len(worlds) == self.num_worlds
            self.core.reset(self.episode_seeds[worlds], worlds=None if full else worlds)
            self._terminated[worlds] = self._truncated[worlds] = False
        return self._output()

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        _, reward, terminated, truncated = self.core.step(np.clip(actions, -1.0, 1.0))
        self._terminated |= terminated
        self._truncated |= truncated
        return self._output(reward)

    def _output(self, reward: np.ndarray | None = None) -> TensorDict:
        """The observation, mask, state and done flags of every world (and the step's reward)."""
        core, (b, n) = self.core, self.core.active.shape
        term, trunc = self._terminated.copy(), self._truncated.copy()
        done = (term | trunc).all(1, keepdims=True)
        world_trunc = done & trunc.any(1, keepdims=True)
        robots = {"observation": core.obs.copy(), "mask": core.active.copy(), "done": (term | trunc)[..., None],
                  "terminated": term[..., None], "truncated": trunc[..., None]}  # fmt: skip
        if reward is not None:
            robots["reward"] = reward[..., None].astype(np.float32)
        out = {GROUP: TensorDict(_tensors(robots), batch_size=(b, n)), "state": torch.from_numpy(core.state()),
               **_tensors({"done": done, "terminated": done & ~world_trunc, "truncated": world_trunc})}  # fmt: skip
        return TensorDict(out, batch_size=(b,), device=self.device)


def _tensors(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(v) for k, v in arrays.items()}


def make_torchrl_env(config: str | Path | SearchConfig | dict = "multi_4x2", num_worlds: int = 16,
                     seed: int | None = None, **overrides: Any) -> OdorSearchTorchRLEnv:  # fmt: skip
    """A TorchRL env of ``num_worlds`` worlds of ``config`` (a preset name, ``SearchConfig``, dict or file,
    with ``overrides`` as in ``make_config``), seeded with ``seed`` (None: from the OS)."""
    return OdorSearchTorchRLEnv(config, num_worlds=num_worlds, seed=seed, **overrides)


class TorchRLPolicy:
    """A TorchRL policy (a ``TensorDictModule`` or any module of a TensorDict) as a batched ``Controller``, to score
    it on the benchmark (``odor_marl.benchmark.score``). It reads ``obs_key`` and writes ``action_key``, by default
    this env's (GROUP, "observation") and (GROUP, "action") with the robots as a dimension (B, N, D), as
    ``MultiAgentMLP`` expects; ``agent_dim=False`` flattens the robots into the batch (B x N, D). Deterministic
    (``ExplorationType.DETERMINISTIC``). ``action_model``: the one it was trained for."""

    def __init__(self, policy, action_model: str = "levy", obs_key=(GROUP, "observation"),
                 action_key=(GROUP, "action"), agent_dim: bool = True) -> None:  # fmt: skip
        self.policy, self.action_model = policy, action_model
        self.obs_key, self.action_key, self.agent_dim = obs_key, action_key, agent_dim

    def reset(self, batch_size: int, n_robots: int) -> None:
        pass

    def act(self, obs: np.ndarray, sensed) -> np.ndarray:
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        b, n, d = obs.shape
        x = torch.as_tensor(np.asarray(obs, np.float32))
        td = TensorDict({self.obs_key: x if self.agent_dim else x.reshape(b * n, d)},
                        batch_size=[b, n] if self.agent_dim else [b * n])  # fmt: skip
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            out = self.policy(td)
        return out.get(self.action_key).numpy().astype(np.float64).reshape(b, n, -1)
