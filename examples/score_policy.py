"""Score your own policy on the benchmark: a hand-written PettingZoo-style callable, judged as the baselines are.

    odor-marl --allow-import benchmark --policy examples.score_policy:act --name "upwind on a hit"
    python examples/score_policy.py            # the same from Python, 40 test trials per task

``act`` maps the running robots' observations ({"robot_0": array, ...}; on the v0 tasks: C_t, dC_t, the wind
along and left of the heading, cos and sin of the heading, then any neighbours) to Levy actions in [-1, 1]:
straight upwind while the reading is above 0.1, a weakly biased Levy walk otherwise.
"""

from __future__ import annotations

import odor_marl  # noqa: F401  isort: skip  (first: it pins numpy's and torch's code paths)
import numpy as np

from odor_marl.world.actions import levy_action

UPWIND, SEARCH = levy_action(1.02, 1.0, 1.0), levy_action(2.0, 0.6, 0.3)


def act(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {agent: UPWIND if o[0] > 0.1 else SEARCH for agent, o in obs.items()}


if __name__ == "__main__":
    from odor_marl.benchmark import result_table, score

    print(result_table(score(act, trials=40, name="upwind on a hit")))
