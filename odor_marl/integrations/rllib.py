"""An RLlib policy (new API stack: an ``RLModule``) as a batched ``Controller``, to score it on the benchmark.

    >>> from odor_marl.benchmark import score
    >>> from odor_marl.integrations.rllib import RLlibPolicy
    >>> result = score(RLlibPolicy.from_algorithm(algo, "shared"), tasks=["search_lateral_v0"])

Every robot of every world goes through one ``forward_inference`` call; the action is the inference
distribution's deterministic one (``to_deterministic().sample()``: a Gaussian's mean), clipped to the env's
[-1, 1] box as RLlib's env runner clips it. Observations go through the same normalisation as in training where
the algorithm's env-to-module pipeline holds a ``MeanStdFilter`` (``from_algorithm`` reads its running means and
standard deviations, per agent, and applies them without updating them: x' = clip((x - mean) / (std +
SMALL_NUMBER), -clip, clip), RLlib's own arithmetic, equal to the filter's output with ``update=False``). Other
env-to-module connectors are not replayed: ``from_algorithm`` refuses a pipeline that holds one beyond RLlib's
defaults. Recurrent (stateful) modules, a policy mapping other than one module for every robot, and module-to-env
connectors are not covered. RLlib pins its own gymnasium, so this runs in the ``rllib``
extra's venv (``scripts/test_rllib.sh`` makes it and scores a trained policy).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch

from odor_marl.evaluation.controller import Sensed

#: The connectors RLlib's default env-to-module pipeline holds (they batch and move data, and change no value).
DEFAULT_CONNECTORS = ("AddObservationsFromEpisodesToBatch", "AddStatesFromEpisodesToBatch",
                      "AddTimeDimToBatchAndZeroPad", "AgentToModuleMapping", "BatchIndividualItems",
                      "NumpyToTensor", "TensorToNumpy")  # fmt: skip


class RLlibPolicy:
    """``module`` (an RLModule; e.g. ``algo.get_module("shared")``) acting for every robot; ``normalisers``: per
    agent id (``"robot_0"``, ...; key None: every robot) a ``MeanStdFilter``'s (mean, divisor, clip): x' =
    clip((x - mean) / divisor, -clip, clip), no clip where it is 0.
    ``action_model``: the one the module was trained for (the task's, "levy" on the v0 tasks)."""

    def __init__(self, module, action_model: str = "levy", normalisers: Mapping[str | None, tuple] | None = None):
        self.module, self.action_model, self.normalisers = module, action_model, dict(normalisers or {})

    @classmethod
    def from_algorithm(cls, algo, module_id: str = "default_policy", action_model: str = "levy") -> RLlibPolicy:
        """The algorithm's module ``module_id`` with the observation normalisation of its local env runner."""
        pipeline = algo.env_runner._env_to_module  # the local runner's pipeline (RLlib 2.61: no public accessor)
        normalisers: dict = {}
        for connector in pipeline.connectors:
            kind = type(connector).__name__
            if kind == "MeanStdFilter":
                normalisers.update(_mean_std(connector.get_state()))
            elif kind not in DEFAULT_CONNECTORS:
                raise ValueError(f"the env-to-module connector {kind} changes observations in a way RLlibPolicy "
                                 "does not replay; apply it in a Controller of your own")  # fmt: skip
        return cls(algo.get_module(module_id), action_model, normalisers)

    def reset(self, batch_size: int, n_robots: int) -> None:
        pass

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        """(B, N, D) observations as the module saw them in training."""
        if not self.normalisers:
            return obs
        out = np.empty_like(obs)
        for n in range(obs.shape[1]):
            found = self.normalisers.get(f"robot_{n}", self.normalisers.get(None))
            if found is None:
                known = sorted(map(str, self.normalisers))
                raise ValueError(f"no observation filter for robot_{n} (filters for {known}): score the policy on "
                                 "tasks with the agents it was trained with")  # fmt: skip
            mean, divisor, clip = found
            x = (obs[:, n] - mean) / divisor  # in the statistics' dtypes, then float32: the filter's order
            out[:, n] = np.clip(x, -clip, clip) if clip else x
        return out

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        b, n, d = obs.shape
        x = torch.as_tensor(self.normalise(np.asarray(obs, np.float32)).reshape(b * n, d))
        with torch.no_grad():
            out = self.module.forward_inference({"obs": x})
            dist = self.module.get_inference_action_dist_cls().from_logits(out["action_dist_inputs"])
            actions = dist.to_deterministic().sample()
        return np.clip(actions.numpy().astype(float), -1.0, 1.0).reshape(b, n, -1)


def _mean_std(state: Mapping) -> dict:
    """A ``MeanStdFilter``'s state as {agent id: (mean, divisor, clip)}: its running mean (0 where it does not
    demean) and std + RLlib's ``SMALL_NUMBER`` (1e-6 in RLlib 2.61; 1 where it does not destd)."""
    from ray.rllib.utils.filter import RunningStat
    from ray.rllib.utils.numpy import SMALL_NUMBER

    out = {}
    for agent, s in state.items():
        (stat,) = (RunningStat.from_state(r) for r in s["running_stats"])  # a Box observation: one running stat
        mean = stat.mean if s["de_mean_to_zero"] else 0.0  # RLlib's own dtypes (a float64 mean, a float32 std)
        divisor = stat.std + SMALL_NUMBER if s["de_std_to_one"] else 1.0
        out[agent] = (mean, divisor, float(s["clip_by_value"] or 0.0))
    return out
