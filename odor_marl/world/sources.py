"""Where each episode's sources are (``SearchConfig.source_region``, ours): the first drawn uniformly in the region,
the others at their offsets from it, the plume moved by the same offset d (a robot at r reads it at r - d).

The draw uses the robots' start stream (global stream 3, ``odor_marl.plume.rng``) after the numbers the starts
take (3 N, then N for the mirror), so a world's starts do not depend on its region.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odor_marl.plume.rng import stream_keys, uniform
from odor_marl.world.config import SearchConfig

#: The global stream number of the robots' start poses, which the draw continues.
START_STREAM = 3


def draw_offsets(config: SearchConfig, start_keys: np.ndarray) -> np.ndarray:
    """(B, 2) the plume offsets d (m) of worlds with start-stream keys ``start_keys`` (B,): the drawn source
    (uniform in ``source_region``) minus the plume's first source."""
    n, (x_lo, x_hi, y_lo, y_hi) = config.n_robots, config.source_region
    v = uniform(start_keys[:, None], 4 * n + np.arange(2, dtype=np.uint64))
    lo, hi = np.array([x_lo, y_lo]), np.array([x_hi, y_hi])
    return lo + v * (hi - lo) - np.asarray(config.plume.sources[0], dtype=float)


def source_offsets(config: SearchConfig, seeds: Sequence[int]) -> np.ndarray:
    """(B, 2) the plume offsets d (m) of the episodes with seeds ``seeds`` (as ``SearchCore.reset`` takes them,
    before ``seed_offset``); zeros without ``source_region``. For drawing a trial without running it again."""
    seeds = np.asarray(seeds, dtype=np.int64)
    if config.source_region is None:
        return np.zeros((len(seeds), 2))
    return draw_offsets(config, stream_keys(seeds + config.seed_offset, 1, first=START_STREAM)[:, 0])
