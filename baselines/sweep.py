"""Blind searches that know their position and the arena: a boustrophedon (lawnmower) sweep and a walk that
reflects off the walls. They never read odour; they are the blind policies of a task whose robots know where
they are (a position-aware blind ceiling), as space-aware infotaxis knows it.

The arena is the plume's rectangle, its x axis along the mean wind (the wind blows towards +x, so upwind is -x,
as in every preset). Both act in the ``direct`` model (a turn from the heading, a step) and need
``Sensed.position``. Each world may have its own parameters (arrays of shape (B,)), so a search scores all its
candidates in one batch, as ``ConstantAction`` does.

- ``Boustrophedon``: crosswind lanes ``lane`` m apart, from the team's mean start x, progressing upwind
  (``upwind`` True) or downwind, turning back at the walls (the lane positions reflect between the walls'
  margins); the first lane is swept towards +y (``first`` +1) or -y (-1). Robot n of a team of N sweeps its
  lanes ``n * lane / N`` further along, so a team's lanes interleave. Waypoints: the end of lane k, then the same
  end of lane k + 1, then its other end, ...; each step heads for the current waypoint at up to ``max_step``.
- ``WallBilliard``: a straight walk at ``angle`` rad from upwind (the heading counter-clockwise from -x) that
  reflects specularly off the arena's walls ``margin`` m inside them (a billiard: deterministic, and it never
  leaves the arena). A robot that starts outside the margins walks on until it meets them going outward.

A heading more than ``max_turn`` away is turned towards without a step (a robot never steps the wrong way).
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import direct_action, wrap_angle

#: Waypoints closer than this (m) count as reached.
REACHED = 1e-6


class _Positioned:
    """What both walks share: the arena, the robot's limits, the walls' ``margin`` (m, scalar or (B,)), per-world
    parameters broadcast to (B, 1)."""

    action_model = "direct"

    def __init__(self, area: tuple[float, float, float, float], max_turn: float, max_step: float,
                 margin: np.ndarray) -> None:  # fmt: skip
        self.x_min, self.x_max, self.y_min, self.y_max = (float(v) for v in area)
        self.max_turn, self.max_step, self.margins = float(max_turn), float(max_step), np.asarray(margin, float)
        if not ((self.margins >= 0) & (2 * self.margins < min(self.x_max - self.x_min, self.y_max - self.y_min))).all():
            raise ValueError(f"margin = {margin} m leaves no arena inside the walls {area}")

    def _walls(self, batch: int) -> None:
        self.margin = self._per_world(self.margins, batch)  # (B, 1)

    @staticmethod
    def _per_world(value: np.ndarray, batch: int) -> np.ndarray:
        v = np.asarray(value, dtype=float)
        if v.ndim == 1 and len(v) != batch:
            raise ValueError(f"{len(v)} per-world parameters for {batch} worlds")
        return (v if v.ndim == 1 else np.full(batch, float(v)))[:, None]

    def _head_for(self, target: np.ndarray, sensed: Sensed) -> np.ndarray:
        """(B, N, 2) direct actions heading for ``target`` (B, N, 2) m at up to ``max_step``."""
        delta = target - sensed.position
        distance = np.hypot(delta[..., 0], delta[..., 1])
        wanted = wrap_angle(np.arctan2(delta[..., 1], delta[..., 0]) - sensed.heading)
        turn = np.clip(wanted, -self.max_turn, self.max_turn)
        step = np.where(turn == wanted, np.minimum(distance, self.max_step), 0.0)  # out of reach: turn in place
        return direct_action(turn, step, self.max_turn, self.max_step)


class Boustrophedon(_Positioned):
    """``lane`` (m), ``upwind`` (bool), ``first`` (+1 or -1), ``margin`` (m): scalars or (B,) per world."""

    def __init__(self, area: tuple[float, float, float, float], lane: np.ndarray, upwind: np.ndarray,
                 first: np.ndarray, max_turn: float = np.pi, max_step: float = 1.0,
                 margin: np.ndarray = 1.0) -> None:  # fmt: skip
        super().__init__(area, max_turn, max_step, margin)
        self.lane, self.upwind, self.first = (np.asarray(v, dtype=float) for v in (lane, upwind, first))
        if (self.lane <= 0).any() or not np.isin(self.first, (-1.0, 1.0)).all():
            raise ValueError("lane must be > 0 m and first +1 or -1")

    def reset(self, batch_size: int, n_robots: int) -> None:
        self._walls(batch_size)
        self.lanes = self._per_world(self.lane, batch_size)
        self.direction = np.where(self._per_world(self.upwind, batch_size) > 0, -1.0, 1.0)  # upwind is -x
        self.side = self._per_world(self.first, batch_size)
        self.offset = np.arange(n_robots)[None, :] / n_robots  # a team's lanes interleave
        self.x0: np.ndarray | None = None
        self.waypoint = np.zeros((batch_size, n_robots), dtype=np.int64)

    def lane_x(self, k: np.ndarray) -> np.ndarray:
        """x (m) of lane ``k`` (B, N): from the start x, ``lane`` apart, reflected between the walls' margins."""
        low, high = self.x_min + self.margin, self.x_max - self.margin
        s = self.x0 - low + self.direction * (k + self.offset) * self.lanes  # along the unfolded axis
        period = 2 * (high - low)
        s = np.mod(s, period)
        return low + np.where(s > high - low, period - s, s)

    def target(self) -> np.ndarray:
        """(B, N, 2) the current waypoint: lane k's end for waypoint 2k, the same end of lane k + 1 for 2k + 1."""
        k, across = np.divmod(self.waypoint, 2)
        end = np.where((k % 2 == 0) == (self.side > 0), self.y_max - self.margin, self.y_min + self.margin)
        return np.stack([self.lane_x(k + across), end], axis=-1)

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        if self.x0 is None:  # the team's mean start x: one origin per world, so the robots' lanes interleave
            self.x0 = sensed.position[..., 0].mean(axis=1, keepdims=True)
        for _ in range(2):  # a reached waypoint gives way to the next (a lane change can be of length 0)
            delta = self.target() - sensed.position
            self.waypoint += np.hypot(delta[..., 0], delta[..., 1]) < REACHED
        return self._head_for(self.target(), sensed)


class WallBilliard(_Positioned):
    """``angle`` (rad from upwind, counter-clockwise), ``margin``: scalars or (B,) per world."""

    def __init__(self, area: tuple[float, float, float, float], angle: np.ndarray, max_turn: float = np.pi,
                 max_step: float = 1.0, margin: np.ndarray = 1.0) -> None:  # fmt: skip
        super().__init__(area, max_turn, max_step, margin)
        self.angle = np.asarray(angle, dtype=float)

    def reset(self, batch_size: int, n_robots: int) -> None:
        self._walls(batch_size)
        a = np.pi + self._per_world(self.angle, batch_size)  # upwind is heading pi
        self.velocity = np.broadcast_to(np.stack([np.cos(a), np.sin(a)], axis=-1), (batch_size, n_robots, 2)).copy()

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        """A step of ``max_step`` along the velocity, folded back inside the margins (the walls reflect it)."""
        low = np.array([self.x_min, self.y_min]) + self.margin[..., None]  # (B, 1, 2)
        high = np.array([self.x_max, self.y_max]) - self.margin[..., None]
        end = sensed.position + self.max_step * self.velocity
        for _ in range(2):  # a step shorter than the inner arena reflects at most once per axis
            over, under = (end > high) & (self.velocity > 0), (end < low) & (self.velocity < 0)  # outward only
            end = np.where(over, 2 * high - end, np.where(under, 2 * low - end, end))
            self.velocity = np.where(over | under, -self.velocity, self.velocity)
        # the robot heads straight for the folded end point (its distance is at most max_step)
        return self._head_for(end, sensed)
