"""Scores an RLlib PPO policy on the benchmark through ``odor_marl.integrations.rllib.RLlibPolicy``: one training
iteration on ``search_lateral_v0`` (through RLlib's ``ParallelPettingZooEnv``, a ``MeanStdFilter`` on the
observations), then ``odor_marl.benchmark.score`` on 4 test trials of two tasks. Checks that the adapter's
normalisation is the filter's own (``update=False``), bit for bit, that the result passes
``check_result``, and that the policy's action for an observation is the module's deterministic action on the
normalised observation. Run in the RLlib venv (``scripts/test_rllib.sh`` does); exits 1 on a failed check.
"""

from __future__ import annotations

import sys

import odor_marl  # isort: skip  (first: it pins the numeric code paths)

import numpy as np
import ray
import torch
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.connectors.env_to_module import MeanStdFilter
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

from odor_marl.benchmark import check_result, result_table, score
from odor_marl.evaluation.controller import Sensed
from odor_marl.integrations.rllib import RLlibPolicy

TASK = "search_lateral_v0"


def main() -> int:
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, configure_logging=False)
    register_env("lateral", lambda cfg: ParallelPettingZooEnv(odor_marl.parallel_env(TASK)))
    config = (PPOConfig().environment("lateral")
              .env_runners(num_env_runners=0, env_to_module_connector=lambda env, spaces, device: MeanStdFilter(
                  multi_agent=True))
              .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, episode, **kw: "shared")
              .training(train_batch_size_per_learner=400, minibatch_size=100, num_epochs=1)
              .debugging(seed=0, log_level="ERROR"))  # fmt: skip
    algo = config.build_algo()
    try:
        algo.train()
        policy = RLlibPolicy.from_algorithm(algo, "shared")
        print("env-to-module connectors:", [type(c).__name__ for c in algo.env_runner._env_to_module.connectors])
        (filt,) = (c for c in algo.env_runner._env_to_module.connectors if type(c).__name__ == "MeanStdFilter")
        obs = np.random.default_rng(0).uniform(0, 5, (3, 1, policy.module.observation_space.shape[0]))
        obs = obs.astype(np.float32)
        theirs = filt._filters["robot_0"](obs[:, 0], update=False)
        ours = policy.normalise(obs)[:, 0]
        if not np.array_equal(ours, theirs):
            print(f"FAILED: normalisation differs from the filter's by {np.abs(ours - theirs).max():.3g}")
            return 1
        with torch.no_grad():
            out = policy.module.forward_inference({"obs": torch.as_tensor(theirs)})
        mean = out["action_dist_inputs"][:, : policy.module.action_space.shape[0]].numpy()
        acted = policy.act(obs, Sensed(None, None, None, None))[:, 0]
        if not np.allclose(acted, np.clip(mean, -1, 1), atol=1e-6):
            print("FAILED: the action is not the Gaussian's mean on the normalised observation")
            return 1
        result = check_result(score(policy, tasks=[TASK, "search_meander_v0"], trials=4, name="rllib ppo",
                                    progress=False))  # fmt: skip
        print(result_table(result))
    finally:
        algo.stop()
        ray.shutdown()
    print("rllib policy scored: passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
