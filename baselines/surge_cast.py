"""Surge and cast: moth-inspired anemotaxis (Kennedy & Marsh 1974; the robot version of Li, Farrell & Carde
2001; growing sweeps as in Balkovsky & Shraiman 2002).

On a detection (reading above ``threshold``) the robot surges upwind at full step, and keeps surging for
``surge_steps`` steps after its last detection; then it casts in a zigzag across the wind
(``cast_angle`` off upwind), switching sides after sweeps of ``cast_steps`` steps, each sweep
``cast_growth`` steps longer than the one before; a new detection starts a new surge. Its memory is the
time since the last detection (and the cast's phase, which that time gives). ``cast_at_start``: the
clock starts as if the plume had just been lost, so the first sweeps are short; otherwise (the default)
the robot starts in a long-lost state. ``direct`` action model: heading control plus step length.

Every parameter may be a number or a (B,) array, one value per world, so a search scores its
candidates in one batch. The defaults (one surge step, sweeps of 3 steps, no growth) are the fixed
controller of the paper studies; ``benchmark`` tunes them per task.
"""

from __future__ import annotations

import numpy as np

from odor_marl.evaluation.controller import Sensed
from odor_marl.world.actions import direct_action, wrap_angle

#: The "never detected" clock of a robot that starts lost.
LOST = 10**6
CAST_ANGLE = np.radians(75)


def per_world(value) -> np.ndarray:
    """A parameter as an array that broadcasts against (B, N): a number stays 0-d, a (B,) array becomes (B, 1)."""
    a = np.asarray(value, dtype=float)
    return a[:, None] if a.ndim == 1 else a


def sweep_index(u: np.ndarray, length: np.ndarray, growth: np.ndarray) -> np.ndarray:
    """Index k of the sweep that cast step u (u >= 0, 0 the first step) falls in, when sweep j lasts
    ``length + j * growth`` steps: the k with S_k <= u < S_{k+1}, S_k = k length + growth k (k - 1) / 2."""
    u = np.asarray(u, dtype=float)
    g = np.broadcast_to(growth, u.shape)
    b = length - g / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(g > 0, np.floor((-b + np.sqrt(b * b + 2 * g * u)) / g), np.floor(u / length))
    total = lambda j: j * length + g * j * (j - 1) / 2  # noqa: E731
    k = np.where(total(k) > u, k - 1, k)  # guard the square root's rounding, both ways
    return np.where(total(k + 1) <= u, k + 1, k)


class SurgeCast:
    action_model = "direct"

    def __init__(self, threshold=0.1, cast_steps=3, cast_angle=CAST_ANGLE, step=1.0, surge_steps=1,
                 cast_growth=0.0, cast_at_start: bool = False) -> None:  # fmt: skip
        self.threshold, self.cast_steps, self.cast_angle, self.step = threshold, cast_steps, cast_angle, step
        self.surge_steps, self.cast_growth, self.cast_at_start = surge_steps, cast_growth, cast_at_start

    def reset(self, batch_size: int, n_robots: int) -> None:
        start = per_world(self.surge_steps) - 1 if self.cast_at_start else LOST
        self.since = np.broadcast_to(start, (batch_size, n_robots)).astype(np.int64)  # steps since the last detection

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        detected = sensed.reading > per_world(self.threshold)
        self.since = np.where(detected, 0, self.since + 1)
        surge = self.since < per_world(self.surge_steps)
        # Cast: zigzag across the wind, +-cast_angle off upwind; cast step u = since - surge_steps + 1.
        u = np.maximum(self.since - per_world(self.surge_steps) + 1, 0)
        k = sweep_index(u, per_world(self.cast_steps), per_world(self.cast_growth))
        side = np.where(k % 2 == 0, 1.0, -1.0)
        target = np.where(surge, sensed.upwind, sensed.upwind + side * per_world(self.cast_angle))
        step = np.broadcast_to(per_world(self.step), target.shape)
        return direct_action(wrap_angle(target - sensed.heading), step)


class MemorySurgeCast:
    """Surge and cast whose memory is the env's memory features (``odor_marl.world.observations``): the time since
    the last detection (or the start) tau, the crosswind travel since then d and the heading relative to
    the wind; ``wind`` action model (heading as an offset from upwind).

    For tau < ``surge_time`` (s) it surges straight upwind; after, it casts straight across the wind
    (offset +-``cast_angle``, pi/2 by default) within +-A of the crosswind point where it lost the plume,
    A = ``amplitude`` + ``growth`` (tau - surge_time) m growing with the time lost (Balkovsky & Shraiman
    2002): it keeps its side (the sign of its heading's offset from upwind; just after a surge that offset
    is small and its sign set by the wind's last turn) until its crosswind travel on that side reaches A,
    then turns to the other. Full steps. Its parameters may be (B,) arrays, one per
    world. Needs the observations "since_detection", "travel" and "upwind_heading".
    """

    action_model = "wind"

    def __init__(self, config, surge_time=2.0, amplitude=2.0, growth=0.25, cast_angle=np.pi / 2,
                 step=1.0) -> None:  # fmt: skip
        from odor_marl.world.observations import feature_names

        names = feature_names(config)
        for need in ("t_since", "travel_cross", "sin_rel"):
            if need not in names:
                raise ValueError(f"MemorySurgeCast needs the observations since_detection, travel and upwind_heading; "
                                 f"this env observes {list(config.observations)}")  # fmt: skip
        self.columns = [names.index(n) for n in ("t_since", "travel_cross", "sin_rel")]
        self.surge_time, self.amplitude, self.growth = surge_time, amplitude, growth
        self.cast_angle, self.step, self.max_turn = cast_angle, step, config.max_turn

    def reset(self, batch_size: int, n_robots: int) -> None:
        """Stateless: its memory lives in the observation."""

    def act(self, obs: np.ndarray, sensed: Sensed) -> np.ndarray:
        tau, cross, side_sin = (obs[..., c].astype(float) for c in self.columns)
        surge = tau < per_world(self.surge_time)
        side = np.where(side_sin >= 0, 1.0, -1.0)
        reach = per_world(self.amplitude) + per_world(self.growth) * np.maximum(tau - per_world(self.surge_time), 0)
        side = np.where(side * cross >= reach, -side, side)
        offset = np.where(surge, 0.0, side * per_world(self.cast_angle))
        step = np.broadcast_to(per_world(self.step), offset.shape)
        return direct_action(offset, step, self.max_turn)
