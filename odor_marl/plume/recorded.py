"""A recorded plume: the states of a ``FilamentPlume`` at fixed times, replayed through ``PlumeModel``.

The plume does not depend on the robots, so a Monte Carlo comparison can simulate each plume
realisation once and replay it for every policy: common random numbers at a fraction of the cost. The
replay answers every query with the recorded arrays and the same code as the live plume, so results are
bit-identical to running the live plume (tested).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odor_marl.plume.config import PlumeConfig, steps
from odor_marl.plume.filament import FilamentPlume, PuffQueries, world_seeds
from odor_marl.plume.puffs import PuffSet
from odor_marl.plume.wind import WindField


class RecordedPlume(PuffQueries):
    """``n_intervals`` + 1 snapshots, ``interval`` s apart, of B worlds reset with ``seed``.

    Memory: 5 x 8 bytes x B x (live puffs) per snapshot: ~3 MB for B = 200 at the paper's settings, so
    ~170 MB for a 60-step recording.
    """

    def __init__(self, config: PlumeConfig, batch_size: int, seed: int | Sequence[int], n_intervals: int,
                 interval: float) -> None:  # fmt: skip
        live = FilamentPlume(config, batch_size)
        live.reset(seed=seed)
        self.config = config
        self.batch_size = batch_size
        self.seeds = world_seeds(seed, batch_size)
        self.interval = float(interval)
        self._frames = [self._snapshot(live)]
        for _ in range(n_intervals):
            live.advance(interval)
            self._frames.append(self._snapshot(live))
        self.puffs = PuffSet(config)
        self.wind = WindField(config)
        self.index = 0
        self._load()

    @staticmethod
    def _snapshot(live: FilamentPlume) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = live.puffs
        return p.data[:, :, : p.width].copy(), p.n_live.copy(), live.wind.grid.copy()

    def _load(self) -> None:
        data, n_live, grid = self._frames[self.index]
        self.puffs.data = data
        self.puffs.x, self.puffs.y, self.puffs.z, self.puffs.r_sq, self.puffs.source = data
        self.puffs.n_live = n_live
        self.wind.grid = grid

    @property
    def time(self) -> float:
        return self.index * self.interval

    @property
    def duration(self) -> float:
        """Length of the recording (s)."""
        return (len(self._frames) - 1) * self.interval

    def reset(self, seed: int | Sequence[int]) -> None:
        """Rewind; the seeds must be the recorded ones (a recording is one set of plume realisations)."""
        if not np.array_equal(world_seeds(seed, self.batch_size), self.seeds):
            raise ValueError("RecordedPlume.reset: these seeds were not recorded; record a plume for them")
        self.index = 0
        self._load()

    def advance(self, duration: float) -> None:
        k = steps("duration", duration, "interval", self.interval)
        if self.index + k >= len(self._frames):
            raise ValueError(f"advance past the end of the recording ({self.duration:.1f} s)")
        self.index += k
        self._load()
