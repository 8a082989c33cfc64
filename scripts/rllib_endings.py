"""RLlib's ``ParallelPettingZooEnv`` ends an episode only when every agent of the last step is terminated, or every
one truncated (it sets ``__all__`` from ``all(...)``); a last step that mixed the two left the episode running and
the next step crashed ("the episode is over: call reset() first"). This checks, through RLlib's own wrapper, that
every episode of the env now ends with ``__all__`` set, in both agent modes:

1. a forced mixed ending: robot_0 reaches a source at the step limit while the others are truncated;
2. 100 random episodes of ``multi_4x2`` per mode (about 1 in 150 met a mixed ending before the env's fix).

Run in the RLlib venv (``scripts/test_rllib.sh`` does); exits 1 on the first episode that does not end.
"""

from __future__ import annotations

import sys

import odor_marl  # isort: skip  (first: it pins the numeric code paths)

import numpy as np
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

from odor_marl.world.core import FOUND


def run_episode(wrapped: ParallelPettingZooEnv, seed: int, rng: np.random.Generator) -> int:
    """Steps until ``__all__``; returns the steps taken, or raises if the env's agents ran out first."""
    obs, _ = wrapped.reset(seed=seed)
    for step in range(1, 10_000):
        actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in obs}
        obs, _, terminated, truncated, _ = wrapped.step(actions)
        if terminated["__all__"] or truncated["__all__"]:
            return step
        if not wrapped.par_env.agents:
            raise AssertionError(f"seed {seed}: every robot has left but RLlib's __all__ is not set "
                                 f"(terminated {terminated}, truncated {truncated})")  # fmt: skip
    raise AssertionError(f"seed {seed}: no end after 10,000 steps")


def forced_mixed_ending(frozen: bool) -> None:
    env = odor_marl.parallel_env("multi_4x2", max_steps=8, frozen_agents=frozen)
    real = env.core.step

    def found_at_the_limit(actions):  # what the core returns when robot_0 reaches a source at the step limit
        obs, reward, terminated, truncated = real(actions)
        if truncated[0, 0]:
            env.core.status[0, 0] = FOUND
            terminated[0, 0], truncated[0, 0] = True, False
        return obs, reward, terminated, truncated

    env.core.step = found_at_the_limit
    steps = run_episode(ParallelPettingZooEnv(env), 1, np.random.default_rng(0))
    print(f"forced mixed ending ({'frozen' if frozen else 'native'} agents): ended with __all__ after {steps} steps")


def main() -> int:
    try:
        for frozen in (False, True):
            forced_mixed_ending(frozen)
            wrapped = ParallelPettingZooEnv(odor_marl.parallel_env("multi_4x2", frozen_agents=frozen))
            rng = np.random.default_rng(1)
            steps = [run_episode(wrapped, seed, rng) for seed in range(100)]
            print(f"100 random multi_4x2 episodes ({'frozen' if frozen else 'native'} agents) all ended with "
                  f"__all__ (median {int(np.median(steps))} steps)")  # fmt: skip
    except AssertionError as err:
        print(f"FAILED: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
