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
from odor_marl.plume.filament import FilamentPlume, check_points, world_seeds
from odor_marl.plume.puffs import PuffSet
from odor_marl.plume.wind import WindField


class RecordedPlume:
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
        self.sensor_scale = config.sensor_scale
        self.seeds = world_seeds(seed, batch_size)
        self.interval = float(interval)
        self._frames = [self._snapshot(live)]
        for _ in range(n_intervals):
            live.advance(interval)
            self._frames.append(self._snapshot(live))
        self._puffs = PuffSet(config)
        self._wind = WindField(config)
        self.index = 0
        self._load()

    @staticmethod
    def _snapshot(live: FilamentPlume) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = live.puffs
        return p.data[:, :, : p.width].copy(), p.n_live.copy(), live.wind.grid.copy()

    def _load(self) -> None:
        data, n_live, grid = self._frames[self.index]
        self._puffs.data = data
        self._puffs.x, self._puffs.y, self._puffs.z, self._puffs.r_sq, self._puffs.source = data
        self._puffs.n_live = n_live
        self._wind.grid = grid

    @property
    def n_sources(self) -> int:
        return self.config.n_sources

    @property
    def source_positions(self) -> np.ndarray:
        return np.array(self.config.sources, dtype=float)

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

    def wind_at(self, points: np.ndarray) -> np.ndarray:
        points = check_points(points, self.batch_size)
        return self._wind.velocity_at(points[..., 0], points[..., 1])

    def concentration_at(self, points: np.ndarray, per_source: bool = False) -> np.ndarray:
        points = check_points(points, self.batch_size)
        return self._puffs.concentration_at(points[..., 0], points[..., 1], per_source)

    def concentration_grid(self, xs: np.ndarray, ys: np.ndarray, world: int = 0) -> np.ndarray:
        """Concentration of one world on the grid ys x xs (for pictures)."""
        return self._puffs.concentration_grid(world, np.asarray(xs, float), np.asarray(ys, float))
