"""One plume of T worlds serving C x T worlds: world ``c * T + t`` reads world t.

A search over controllers scores C candidates on the same T trials. Rather than replaying the plume
C times, one ``SearchCore`` of C x T worlds steps every candidate at once over a ``TiledPlume``: the
plume is advanced once per step and every copy of trial t queries the same puffs (common random
numbers, bit-identical to C separate runs, tested).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odor_marl.plume.protocol import PlumeModel


class TiledPlume:
    """``copies`` copies of every world of ``plume`` (batch ``copies * plume.batch_size``), copy-major."""

    def __init__(self, plume: PlumeModel, copies: int) -> None:
        if copies < 1:
            raise ValueError(f"copies = {copies!r} must be >= 1")
        self.plume, self.copies = plume, int(copies)
        self.trials = plume.batch_size
        self.batch_size = self.copies * self.trials
        self.sensor_scale = plume.sensor_scale

    @property
    def n_sources(self) -> int:
        return self.plume.n_sources

    @property
    def source_positions(self) -> np.ndarray:
        return self.plume.source_positions

    def reset(self, seed: int | Sequence[int]) -> None:
        """``seed``: one seed per tiled world; every copy must repeat the inner plume's seeds."""
        seeds = np.asarray(seed, dtype=np.int64).reshape(self.copies, self.trials)
        if not (seeds == seeds[0]).all():
            raise ValueError("a tiled plume's copies must share the seeds of its T worlds")
        self.plume.reset(seed=seeds[0])

    def advance(self, duration: float) -> None:
        self.plume.advance(duration)

    def _fold(self, points: np.ndarray) -> np.ndarray:
        """(C T, Q, 2) -> (T, C Q, 2)."""
        c, t, q = self.copies, self.trials, points.shape[1]
        return np.asarray(points, float).reshape(c, t, q, 2).transpose(1, 0, 2, 3).reshape(t, c * q, 2)

    def _unfold(self, values: np.ndarray, q: int) -> np.ndarray:
        """(T, C Q, ...) -> (C T, Q, ...)."""
        c, t, rest = self.copies, self.trials, values.shape[2:]
        return values.reshape(t, c, q, *rest).transpose(1, 0, 2, *range(3, 3 + len(rest))).reshape(c * t, q, *rest)

    def wind_at(self, points: np.ndarray) -> np.ndarray:
        return self._unfold(self.plume.wind_at(self._fold(points)), points.shape[1])

    def concentration_at(self, points: np.ndarray, per_source: bool = False) -> np.ndarray:
        return self._unfold(self.plume.concentration_at(self._fold(points), per_source), points.shape[1])
