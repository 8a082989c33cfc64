"""The small interface the env uses to query a plume, so any simulator or recorded data can stand in.

A plume model holds B independent worlds (B = 1 is the plain case). Positions are (B, Q, 2) arrays in
metres on the sensor plane; every world is advanced together.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PlumeModel(Protocol):
    """What a plume must offer: reset, advance by dt, wind and concentration at points."""

    batch_size: int
    #: Sensor readings per unit of ``concentration_at`` (readings = sensor_scale * concentration).
    sensor_scale: float

    @property
    def n_sources(self) -> int:
        """Number of sources K."""

    @property
    def source_positions(self) -> np.ndarray:
        """(K, 2) source positions (m)."""

    def reset(self, seed: int | Sequence[int]) -> None:
        """Start all worlds afresh: an int gives worlds seeds seed, seed + 1, ...; or one seed per world.

        Optional: ``reset(seed, worlds=indices)`` restarts only the listed worlds (one seed each), which
        ``SearchCore.reset(..., worlds=...)`` and the batched envs for RL libraries use."""

    def advance(self, duration: float) -> None:
        """Advance all worlds by ``duration`` seconds.

        Optional: ``advance(duration, worlds=mask)`` may leave the worlds where ``mask`` (B,) is False as they
        are; ``SearchCore`` passes the worlds with a robot still running (a finished world is not read again
        before its reset), which saves the plume steps of an episode batch's long tail."""

    def wind_at(self, points: np.ndarray) -> np.ndarray:
        """Wind velocity (m/s) at ``points`` (B, Q, 2) -> (B, Q, 2)."""

    def concentration_at(self, points: np.ndarray, per_source: bool = False) -> np.ndarray:
        """Concentration at ``points`` (B, Q, 2) -> (B, Q), or (B, Q, K) split by source."""
