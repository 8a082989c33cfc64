"""Observation features: each a few float32 numbers per robot with finite bounds.

``concentration``       C_t, the reading (sensor units), in [0, reading_max]
``concentration_change`` C_t - C_{t-1} (0 at the first step), in [-reading_max, reading_max]
``wind``                local wind in the robot frame (along, left of the heading), m/s, in +-wind_max
``heading``             (cos, sin) of the heading
``position``            (x, y) in the area
``neighbours``          per nearest other robot: its offset in the robot frame (m) and its reading
``since_detection``     time since the robot's last detection (a reading above ``memory_threshold``) or,
                        before its first, since its start (the start counts as the plume just lost), s,
                        capped at ``memory_horizon``
``travel``              its displacement since that moment, m, each step's move split along the upwind
                        direction it read and across it (to its left)
``trace``               a leaky trace of its readings, m_t = l m_{t-1} + (1 - l) C_t, l = exp(-dt / trace_tau)
``upwind_heading``      (cos, sin) of its heading relative to the upwind direction (sin > 0: left of upwind)
``belief``              the Bayesian belief over the source position that infotaxis keeps (per team or robot),
                        summarised in the robot's frame: entropy (bits), the mean's offset along and left (m),
                        the spread (m), the mass ahead / left / behind / right, the hit chance here
                        (``odor_marl.world.belief``); blind, the belief of a robot that only ever missed

The paper's observation is the first two, in that order. The three memory features are the robot's own
state, kept by ``SearchCore`` (``memory_update``); with them a memoryless policy of the observation can
surge on a detection and cast once the odour is lost. ``blind`` observations are what a robot that has
never smelled anything would observe: readings 0, its clock and travel since the start, a trace of 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from odor_marl.plume.config import PlumeConfig
from odor_marl.world.actions import upwind_direction


class FeatureSettings(Protocol):
    """What the features read of an ``odor_marl.world.config.SearchConfig`` (typed structurally: the config checks its
    ``observations`` against ``FEATURES``, so the two modules must not import each other)."""

    observations: tuple[str, ...]
    plume: PlumeConfig
    reading_max: float
    wind_max: float
    n_neighbours: int
    memory_horizon: float
    memory_threshold: float
    step_duration: float
    trace_tau: float


class RobotState(Protocol):
    """The robots' state the features read and the memory features update: an ``odor_marl.world.core.SearchCore``
    (arrays (B, N, ...); typed structurally, as the core builds on this module)."""

    config: FeatureSettings
    t: np.ndarray
    pos: np.ndarray
    heading: np.ndarray
    reading: np.ndarray
    prev_reading: np.ndarray
    wind: np.ndarray
    since: np.ndarray
    travel: np.ndarray
    travel_start: np.ndarray
    trace: np.ndarray
    obs_bounds: tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Feature:
    """One observation feature. ``names(config)``: its components' names (their number is its width);
    ``bounds(config)``: their (low, high) lists; ``value(core, reading, blind)``: its (B, N, width) values, the numpy
    statement that the compiled kernel (``odor_marl.world.core_kernel._observe``, by the feature's position in
    ``FEATURES``) follows; ``odour(name)``: whether a component comes from odour readings (``blind``
    observations replace those)."""

    names: Callable[[FeatureSettings], list[str]]
    bounds: Callable[[FeatureSettings], tuple[list[float], list[float]]]
    value: Callable[[RobotState, np.ndarray, bool], np.ndarray]
    odour: Callable[[str], bool] = lambda name: False


def _span(config: FeatureSettings) -> float:
    p = config.plume
    return float(np.hypot(p.x_max - p.x_min, p.y_max - p.y_min))


def _pair(cos_sin: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(cos_sin), np.sin(cos_sin)], axis=-1)


def _since(core: RobotState, reading: np.ndarray, blind: bool) -> np.ndarray:
    cfg = core.config
    start = np.minimum(core.t[:, None] * cfg.step_duration, cfg.memory_horizon) + 0.0 * reading
    return (start if blind else core.since)[..., None]


def _always(name: str) -> bool:
    return True


#: Every observation feature, by name; a config's ``observations`` concatenates the ones it names, in its order.
FEATURES: dict[str, Feature] = {
    "concentration": Feature(lambda c: ["C_t"], lambda c: ([0.0], [c.reading_max]),
                             lambda core, reading, blind: reading[..., None], _always),
    "concentration_change": Feature(
        lambda c: ["dC_t"], lambda c: ([-c.reading_max], [c.reading_max]),
        lambda core, reading, blind: (reading - (0.0 if blind else core.prev_reading))[..., None], _always),
    "wind": Feature(lambda c: ["wind_along", "wind_left"], lambda c: ([-c.wind_max] * 2, [c.wind_max] * 2),
                    lambda core, reading, blind: to_robot_frame(core.wind, core.heading)),
    "heading": Feature(lambda c: ["cos_heading", "sin_heading"], lambda c: ([-1.0, -1.0], [1.0, 1.0]),
                       lambda core, reading, blind: _pair(core.heading)),
    "position": Feature(lambda c: ["x", "y"],
                        lambda c: ([c.plume.x_min, c.plume.y_min], [c.plume.x_max, c.plume.y_max]),
                        lambda core, reading, blind: core.pos),
    "neighbours": Feature(
        lambda c: [f"neighbour{k}_{v}" for k in range(c.n_neighbours) for v in ("along", "left", "C")],
        lambda c: ([-_span(c), -_span(c), 0.0] * c.n_neighbours, [_span(c), _span(c), c.reading_max] * c.n_neighbours),
        lambda core, reading, blind: _neighbours(core, reading), lambda name: name.endswith("_C")),
    "since_detection": Feature(lambda c: ["t_since"], lambda c: ([0.0], [c.memory_horizon]), _since, _always),
    "travel": Feature(lambda c: ["travel_up", "travel_cross"], lambda c: ([-_span(c)] * 2, [_span(c)] * 2),
                      lambda core, reading, blind: core.travel_start if blind else core.travel, _always),
    "trace": Feature(lambda c: ["C_trace"], lambda c: ([0.0], [c.reading_max]),
                     lambda core, reading, blind: (0.0 * core.trace if blind else core.trace)[..., None], _always),
    "upwind_heading": Feature(lambda c: ["cos_rel", "sin_rel"], lambda c: ([-1.0, -1.0], [1.0, 1.0]),
                              lambda core, reading, blind: _pair(core.heading - upwind_direction(core.wind))),
    "belief": Feature(lambda c: list(_belief_names()), lambda c: _belief_bounds(c),
                      lambda core, reading, blind: (core.blind_belief if blind else core.belief).features(
                          core.pos, core.heading), _always),
}


#: The features that are the robot's own memory (``memory_update`` keeps them).
MEMORY_FEATURES = ("since_detection", "travel", "trace")


def _belief_names() -> tuple[str, ...]:
    from odor_marl.world.belief import BELIEF_FEATURES  # the belief needs the config and the detection maps

    return BELIEF_FEATURES


def _belief_bounds(config: FeatureSettings) -> tuple[list[float], list[float]]:
    from odor_marl.world.belief import world_belief

    low, high = world_belief(config).feature_bounds()
    return low.tolist(), high.tolist()


def feature_bounds(config: FeatureSettings) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 vectors of the concatenated observation."""
    bounds = [FEATURES[f].bounds(config) for f in config.observations]
    low = np.concatenate([b[0] for b in bounds]).astype(np.float32)
    high = np.concatenate([b[1] for b in bounds]).astype(np.float32)
    return low, high


def feature_names(config: FeatureSettings) -> tuple[str, ...]:
    """Names of the observation's components, in order (the paper's: ``("C_t", "dC_t")``)."""
    return tuple(name for f in config.observations for name in FEATURES[f].names(config))


def odour_columns(config: FeatureSettings) -> list[int]:
    """Indices of the observation's components that come from odour readings (C_t, dC_t, the neighbours' C
    and the memory features); ``blind`` observations replace them."""
    names = [(name, FEATURES[f].odour) for f in config.observations for name in FEATURES[f].names(config)]
    return [i for i, (name, odour) in enumerate(names) if odour(name)]


def to_robot_frame(vec: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Rotate world-frame vectors (..., 2) into the frame of robots with ``heading`` (...)."""
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * vec[..., 0] + s * vec[..., 1], -s * vec[..., 0] + c * vec[..., 1]], axis=-1)


def observe(core: RobotState, blind: bool = False) -> np.ndarray:
    """(B, N, D) float32 observations of every robot, clipped to the bounds; ``blind``: as a robot that has
    never smelled anything would observe them."""
    reading = np.zeros_like(core.reading) if blind else core.reading
    parts = [FEATURES[name].value(core, reading, blind) for name in core.config.observations]
    low, high = core.obs_bounds
    return np.clip(np.concatenate(parts, axis=-1), low, high).astype(np.float32)


def memory_update(core: RobotState, moved: np.ndarray, upwind: np.ndarray, acted: np.ndarray) -> None:
    """Advance the memory features of the robots that ``acted`` (B, N) after a step: their move ``moved``
    (B, N, 2) (world frame, m) split along and across the ``upwind`` direction (B, N) they read before it,
    then the detection clock, the travel since the last detection and the trace from the new readings."""
    cfg = core.config
    u = np.stack([np.cos(upwind), np.sin(upwind)], -1)
    split = np.stack([(moved * u).sum(-1), moved[..., 1] * u[..., 0] - moved[..., 0] * u[..., 1]], -1)
    split = np.where(acted[..., None], split, 0.0)
    detected = acted & (core.reading > cfg.memory_threshold)
    core.travel_start = core.travel_start + split
    core.travel = np.where(detected[..., None], 0.0, core.travel + split)
    clock = np.minimum(core.since + cfg.step_duration, cfg.memory_horizon)
    core.since = np.where(detected, 0.0, np.where(acted, clock, core.since))
    decay = np.exp(-cfg.step_duration / cfg.trace_tau)
    core.trace = np.where(acted, decay * core.trace + (1.0 - decay) * core.reading, core.trace)


def memory_start(core: RobotState, rows: np.ndarray) -> None:
    """The memory features of robots starting in worlds ``rows``: the clock and travel at 0, the trace at the
    first reading."""
    core.since[rows], core.travel[rows], core.travel_start[rows] = 0.0, 0.0, 0.0
    core.trace[rows] = core.reading[rows]


def _neighbours(core: RobotState, reading: np.ndarray) -> np.ndarray:
    """(B, N, 3k): the k nearest other robots' offsets (robot frame) and readings, nearest first."""
    k = core.config.n_neighbours
    offset = core.pos[:, None, :, :] - core.pos[:, :, None, :]  # (B, N, N, 2): from robot i to robot j
    dist = np.hypot(offset[..., 0], offset[..., 1])
    n = dist.shape[-1]
    dist[:, np.arange(n), np.arange(n)] = np.inf
    nearest = np.argsort(dist, axis=-1, kind="stable")[..., :k]  # (B, N, k)
    rel = np.take_along_axis(offset, nearest[..., None], axis=2)
    rel = to_robot_frame(rel, core.heading[..., None])
    readings = np.take_along_axis(np.broadcast_to(reading[:, None, :], dist.shape), nearest, axis=2)
    return np.concatenate([rel, readings[..., None]], axis=-1).reshape(*core.heading.shape, 3 * k)
