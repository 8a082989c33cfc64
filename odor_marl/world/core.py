"""The rule book: robot dynamics, sensing, rewards and terminations for B worlds x N robots at once.

The PettingZoo and Gymnasium envs are B = 1 views of ``SearchCore``; the Monte Carlo evaluator and the
trainers drive it directly with hundreds of worlds, so all of them follow one code path.

One robot step, for every robot still running:

1. the action (clipped to [-1, 1]) gives a new heading and step length (``actions.decode``), the Levy
   model using the upwind direction theta_u = atan2(-v, -u) of the wind at the robot;
2. the robot turns and moves; the plume advances by ``step_duration``;
3. it senses the concentration at its new position (sensor scale, noise, detection threshold);
4. reward (Eq. 14) and outcome: within ``success_radius`` of a source not yet found -> ``success_reward``
   and done; outside the area -> ``boundary_penalty`` and done; else the shaping term
   step_penalty + C_{t+1} / C_0 * cos(theta_u - theta_a) (C_{t+1} the new reading, theta_a the new
   heading, theta_u as in 1; times the step length for the "authors" variant, none for "no shaping"); after
   ``max_steps`` steps the robot is truncated. With ``end_when_all_found``, the robots still running when the last
   source is found end too (status "all_found").

Finished robots keep their pose, readings and last observation, and receive zero reward.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Sequence

import numpy as np

from odor_marl.plume import PlumeModel, compiled, make_plume
from odor_marl.plume.filament import world_seeds
from odor_marl.plume.rng import normal, stream_keys, uniform
from odor_marl.world import core_kernel
from odor_marl.world.actions import decode, rescale, upwind_direction
from odor_marl.world.belief import BELIEF_FEATURES, world_belief
from odor_marl.world.config import REWARDS, SearchConfig
from odor_marl.world.core_kernel import ALL_FOUND, FOUND, LEFT, RUNNING, STATUS, TRUNCATED  # noqa: F401  (exported)
from odor_marl.world.observations import (
    MEMORY_FEATURES,
    feature_bounds,
    feature_names,
    memory_start,
    memory_update,
    observe,
)
from odor_marl.world.sources import draw_offsets

_START, _LEVY, _SENSOR = range(3)  # robot random streams (global stream numbers 3-5)
#: The arrays the numpy step binds anew after the plume step (the compiled one copies them, then writes in place).
_REBOUND = ("reading", "prev_reading", "wind", "obs", "found_by", "found_step", "found_source")
_MEMORY = ("since", "trace", "travel", "travel_start")


def state_bounds(config: SearchConfig) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 vectors of ``SearchCore.state()`` (size 6 N + K + 1); robots may overshoot the area
    by one step before they are stopped."""
    p, n, k, reach = config.plume, config.n_robots, config.plume.n_sources, config.max_step
    low = [p.x_min - reach, p.y_min - reach, -1.0, -1.0, 0.0, 0.0] * n + [0.0] * k
    high = [p.x_max + reach, p.y_max + reach, 1.0, 1.0, config.reading_max, 1.0] * n + [1.0] * k
    return np.array(low + [0.0], np.float32), np.array(high + [1.0], np.float32)


def kernel_arguments(config: SearchConfig) -> tuple:
    """The config as the compiled step's arguments (``odor_marl.world.core_kernel``): the action model's code, the Levy
    bounds (3, 2), (L_min, max step, max turn), the feature codes, the float scalars and the integer flags."""
    p = config.plume
    bounds = np.array([config.mu_bounds, config.alpha_bounds, config.beta_bounds], dtype=float)
    features = np.array([core_kernel.FEATURE_CODES[f] for f in config.observations], dtype=np.int64)
    scalars = np.array([config.memory_threshold, config.step_duration, config.memory_horizon,
                        np.exp(-config.step_duration / config.trace_tau), config.success_radius, p.x_min, p.x_max,
                        p.y_min, p.y_max, config.reward_c0, config.success_reward, config.boundary_penalty,
                        config.step_penalty], dtype=float)  # fmt: skip
    flags = np.array([REWARDS.index(config.reward), config.end_when_all_found, config.max_steps], dtype=np.int64)
    levy = (float(config.levy_min_step), float(config.max_step), float(config.max_turn))
    return core_kernel.MODEL_CODES[config.action_model], bounds, levy, features, scalars, flags


class SearchCore:
    """B worlds of N robots over one batched plume. Arrays have leading shape (B, N)."""

    def __init__(self, config: SearchConfig, batch_size: int = 1, plume: PlumeModel | None = None) -> None:
        """``plume``: a plume model of ``batch_size`` worlds; default the one ``config.plume.model`` names."""
        self.config = config
        if plume is None:
            plume = make_plume(config.plume_domain, batch_size, config.max_steps, config.step_duration)
        self.plume = plume
        # a plume that can leave worlds standing (``PlumeModel.advance``'s optional ``worlds``) advances only those
        # with a robot still running: a finished world's plume is never read again before its reset
        self._advance_some = "worlds" in inspect.signature(plume.advance).parameters
        if self.plume.batch_size != batch_size:
            raise ValueError(f"plume.batch_size = {self.plume.batch_size} differs from batch_size = {batch_size}")
        self.batch_size = batch_size
        self.n_robots = config.n_robots
        self.sources = np.asarray(self.plume.source_positions, dtype=float)  # (K, 2), where the plume releases
        self.region = None if config.source_region is None else np.asarray(config.source_region, dtype=float)
        self.obs_bounds = feature_bounds(config)
        self.memory = bool(set(MEMORY_FEATURES) & set(config.observations))  # kept only if observed
        # the "belief" feature's state (odor_marl.world.belief), a twin that only ever misses (blind observations,
        # sharing its map and grid) and the feature's columns of the observation
        self.belief = world_belief(config) if "belief" in config.observations else None
        self.blind_belief = copy.copy(self.belief)
        if self.belief is not None:
            first = feature_names(config).index(BELIEF_FEATURES[0])
            self._belief_cols = slice(first, first + len(BELIEF_FEATURES))
        self.obs_size = self.obs_bounds[0].size
        self.t = np.zeros(batch_size, dtype=np.int64)  # (B,) steps since each world's reset
        self._kernel_args: tuple | None = None  # the config as the compiled step's arguments, made on first use

    # ----------------------------------------------------------------------------------------- reset
    def reset(self, seed: int | Sequence[int], plume_seed: int | Sequence[int] | None = None,
              worlds: Sequence[int] | None = None) -> np.ndarray:  # fmt: skip
        """Start every world from its seed (plus ``seed_offset``); returns the first observations (B, N, D).

        ``plume_seed`` (default: ``seed``) seeds the plume alone, so episodes can share one plume
        realisation (the authors' training replays one pre-generated plume) while starts and Levy steps
        differ. ``worlds``: restart only these worlds (indices; ``seed`` and ``plume_seed`` then give one
        seed per listed world) while the others go on, each world on its own clock; a world restarted so
        equals the same seed in a whole-batch reset (tested), which batched envs for RL libraries need.
        """
        if worlds is None:
            rows, self.t = np.arange(self.batch_size), np.zeros(self.batch_size, dtype=np.int64)
            self._keys = np.zeros((self.batch_size, 3), dtype=np.uint64)
            self._robot_arrays()
        else:
            rows = np.asarray(worlds, dtype=np.int64)
            if rows.ndim != 1 or rows.size == 0 or rows.min() < 0 or rows.max() >= self.batch_size:
                raise ValueError(f"worlds must list indices in [0, {self.batch_size}), got {worlds!r}")
        offset = self.config.seed_offset
        seeds = world_seeds(seed, len(rows)) + offset
        plume_seeds = seeds if plume_seed is None else world_seeds(plume_seed, len(rows)) + offset
        if worlds is None:
            self.plume.reset(seed=plume_seeds)
        else:
            try:
                self.plume.reset(seed=plume_seeds, worlds=rows)
            except TypeError:
                raise ValueError(f"{type(self.plume).__name__} cannot restart some worlds alone (its reset takes "
                                 "no worlds=...)") from None  # fmt: skip
        self._keys[rows] = stream_keys(seeds, 3, first=3)
        self.t[rows] = 0
        self._start_robots(rows)
        return self.obs

    def _robot_arrays(self) -> None:
        """Allocate the (B, N) and (B, K) state of the robots and sources."""
        b, n, k = self.batch_size, self.n_robots, len(self.sources)
        # each world's sources in the area (B, K, 2) and its plume's offset d (B, 2): a robot at r reads the plume
        # at r - d (``source_region``; without it d = 0 and the sources are the plume's)
        self.offset, self.source_pos = np.zeros((b, 2)), np.repeat(self.sources[None], b, axis=0)
        self.pos, self.start, self.heading = np.zeros((b, n, 2)), np.zeros((b, n, 2)), np.zeros((b, n))
        self.path = np.zeros((b, n))
        self.steps = np.zeros((b, n), dtype=np.int64)
        self.status = np.full((b, n), RUNNING, dtype=np.int8)
        self.found_source = np.full((b, n), -1, dtype=np.int64)  # which source a robot found
        self.found_by = np.full((b, k), -1, dtype=np.int64)  # which robot found a source
        self.found_step = np.full((b, k), -1, dtype=np.int64)  # at which step
        self.reading, self.prev_reading, self.wind = np.zeros((b, n)), np.zeros((b, n)), np.zeros((b, n, 2))
        self.since, self.trace = np.zeros((b, n)), np.zeros((b, n))  # memory features (odor_marl.world.observations)
        self.travel, self.travel_start = np.zeros((b, n, 2)), np.zeros((b, n, 2))
        self.obs = np.zeros((b, n, self.obs_size), dtype=np.float32)

    def _start_robots(self, rows: np.ndarray) -> None:
        """Put the robots of worlds ``rows`` at their starts (drawn from the worlds' start streams)."""
        cfg, n = self.config, self.n_robots
        u = uniform(self._keys[rows, _START, None], np.arange(3 * n, dtype=np.uint64)).reshape(len(rows), n, 3)
        pos = np.stack([rescale(2 * u[..., 0] - 1, cfg.start_x), rescale(2 * u[..., 1] - 1, cfg.start_y)], -1)
        if cfg.start_mirror:  # a fourth number per robot (drawn only here, so other tasks' starts are unchanged)
            flip = uniform(self._keys[rows, _START, None], 3 * n + np.arange(n, dtype=np.uint64)) < 0.5
            pos[..., 1] = np.where(flip, -pos[..., 1], pos[..., 1])
        heading = 2 * np.pi * u[..., 2] - np.pi if cfg.start_heading is None else float(cfg.start_heading)
        if self.region is not None:
            self.offset[rows] = draw_offsets(cfg, self._keys[rows, _START])
            self.source_pos[rows] = self.sources[None] + self.offset[rows, None]
        self.pos[rows], self.heading[rows], self.path[rows], self.steps[rows] = pos, heading, 0.0, 0
        self.status[rows], self.found_source[rows] = RUNNING, -1
        self.found_by[rows], self.found_step[rows] = -1, -1
        self.start[rows] = pos
        reading = self._sense()
        self.reading[rows], self.prev_reading[rows] = reading[rows], reading[rows]
        self.wind[rows] = self.plume.wind_at(self._in_plume(self.pos))[rows]
        if self.memory:
            memory_start(self, rows)
        self._check_finite()  # a damaged plume (a bank with NaN puffs) is refused at reset, not after a step
        if self.belief is not None:
            for belief in (self.belief, self.blind_belief):
                if "p" not in vars(belief) or len(rows) == self.batch_size:
                    belief.reset(self.batch_size, self.n_robots)
                else:
                    belief.restart(rows)
            self._update_beliefs(rows)
        self.obs[rows] = observe(self)[rows]

    @property
    def active(self) -> np.ndarray:
        """(B, N) robots still running."""
        return self.status == RUNNING

    def _require_reset(self, what: str) -> None:
        if "status" not in vars(self):  # the robots' arrays are made by the first reset
            raise RuntimeError(f"call reset(seed) before {what}()")

    # ------------------------------------------------------------------------------------------ step
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Apply actions (B, N, A); return observations (B, N, D), rewards, terminated, truncated (B, N).

        Actions of finished robots are ignored; their reward is 0 and their flags are False.
        """
        cfg = self.config
        self._require_reset("step")
        act = self.active
        if np.iscomplexobj(actions):
            raise ValueError("actions must be real numbers (complex given)")
        actions = np.asarray(actions, dtype=float)
        if actions.shape != (self.batch_size, self.n_robots, cfg.action_size):
            raise ValueError(f"actions must have shape {(self.batch_size, self.n_robots, cfg.action_size)}, "
                             f"got {actions.shape}")  # fmt: skip
        if not np.isfinite(actions).all() and not np.isfinite(actions[act]).all():  # finished robots' may be NaN
            raise ValueError("actions of running robots must be finite (NaN or inf given)")
        if compiled.USE_NUMBA:
            return self._step_compiled(actions, act)
        return self._step_numpy(actions, act)

    def _advance_plume(self, act: np.ndarray) -> None:
        """The plume's step: every world, or those where a robot acts (``act`` (B, N)) when the plume can."""
        if self._advance_some:
            self.plume.advance(self.config.step_duration, worlds=act.any(axis=1))
        else:
            self.plume.advance(self.config.step_duration)

    def _step_numpy(self, actions: np.ndarray, act: np.ndarray) -> tuple[np.ndarray, ...]:
        """``step`` in numpy: the readable statement, and the oracle of its compiled twin (``core_kernel``)."""
        cfg = self.config
        actions = np.minimum(np.maximum(np.where(act[..., None], actions, 0.0), -1.0), 1.0)  # np.clip, faster
        upwind = upwind_direction(self.wind)
        counters = self._robot_counters()[..., None]  # (B, N, 1)
        rnd = uniform(self._keys[:, _LEVY, None, None], counters * np.uint64(2) + np.arange(2, dtype=np.uint64))
        heading, length = decode(actions, self.heading, upwind, rnd, cfg)
        length = np.where(act, length, 0.0)
        self.heading = np.where(act, heading, self.heading)
        moved = length[..., None] * np.stack([np.cos(self.heading), np.sin(self.heading)], -1)
        self.pos = self.pos + moved
        self.path += length
        self.steps += act
        self._advance_plume(act)
        self.t = self.t + 1

        reading = self._sense()
        self.prev_reading = np.where(act, self.reading, self.prev_reading)
        self.reading = np.where(act, reading, self.reading)
        self.wind = np.where(act[..., None], self.plume.wind_at(self._in_plume(self.pos)), self.wind)
        if self.memory:
            memory_update(self, moved, upwind, act)

        self._check_finite()
        reached, outside = self._outcomes(act)
        gain = self.reading / cfg.reward_c0 * np.cos(upwind - self.heading)
        if cfg.reward == "authors":
            gain = gain * length
        elif cfg.reward == "no shaping":
            gain = np.zeros_like(gain)
        reward = np.where(reached, cfg.success_reward, np.where(outside, cfg.boundary_penalty, cfg.step_penalty + gain))
        reward = np.where(act, reward, 0.0)

        self.status[reached] = FOUND
        self.status[outside] = LEFT
        if cfg.end_when_all_found:
            done = (self.found_by >= 0).all(axis=1)
            self.status[(self.status == RUNNING) & done[:, None]] = ALL_FOUND
        self.status[(self.status == RUNNING) & (self.steps >= cfg.max_steps)] = TRUNCATED
        finished = act & (self.status != RUNNING)
        truncated = finished & (self.status == TRUNCATED)
        if self.belief is not None:
            self._update_beliefs(np.flatnonzero(act.any(axis=1)))
        self.obs = np.where(act[..., None], observe(self), self.obs)  # finished robots keep their last one
        return self.obs, reward, finished & ~truncated, truncated

    def _step_compiled(self, actions: np.ndarray, act: np.ndarray) -> tuple[np.ndarray, ...]:
        """``step`` through the compiled kernels of ``odor_marl.world.core_kernel``, bit-identical to
        ``_step_numpy``."""
        cfg, (b, n) = self.config, act.shape
        if self._kernel_args is None:
            self._kernel_args = kernel_arguments(cfg)
        model, bounds, levy, features, scalars, flags = self._kernel_args
        # new arrays where the numpy step binds new ones (a caller may hold the old observations or positions);
        # path, steps and status change in place in both
        self.heading, self.pos = self.heading.copy(), self.pos.copy()
        upwind, moved, length = np.empty((b, n)), np.empty((b, n, 2)), np.empty((b, n))
        core_kernel.move(actions, act, self.heading, self.pos, self.path, self.steps, self.wind, self._keys[:, _LEVY],
                         self.t, model, bounds, *levy, upwind, moved, length)  # fmt: skip
        self._advance_plume(act)
        self.t = self.t + 1
        new_reading, new_wind = self._sense(), self.plume.wind_at(self._in_plume(self.pos))
        for name in _REBOUND + (_MEMORY if self.memory else ()):
            setattr(self, name, getattr(self, name).copy())
        reward, terminated, truncated = np.empty((b, n)), np.empty((b, n), bool), np.empty((b, n), bool)
        bad = core_kernel.settle(act, new_reading, new_wind, upwind, moved, length, self.pos, self.heading,
                                 self.reading, self.prev_reading, self.wind, self.memory, self.since, self.trace,
                                 self.travel, self.travel_start, self.source_pos, self.found_by, self.found_step,
                                 self.found_source, self.status, self.steps, self.t, self.obs, features,
                                 cfg.n_neighbours, *self.obs_bounds, scalars, flags, reward, terminated,
                                 truncated)  # fmt: skip
        if bad >= 0:
            self._check_finite()
        if self.belief is not None:  # the kernel leaves the belief's columns to numpy
            self._update_beliefs(np.flatnonzero(act.any(axis=1)))
            cols = self._belief_cols
            low, high = self.obs_bounds[0][cols], self.obs_bounds[1][cols]
            value = np.clip(self.belief.features(self.pos, self.heading), low, high).astype(np.float32)
            self.obs[..., cols] = np.where(act[..., None], value, self.obs[..., cols])
        return self.obs, reward, terminated, truncated

    def _update_beliefs(self, rows: np.ndarray) -> None:
        """Bayes' rule in worlds ``rows`` with the robots' readings now (a hit: above ``belief_threshold``), and
        the blind twin's with misses only."""
        if rows.size:
            hit = self.reading > self.config.belief_threshold
            self.belief.update(self.pos, self.active, hit, rows)
            self.blind_belief.update(self.pos, self.active, np.zeros_like(hit), rows)

    def blind_observation(self) -> np.ndarray:
        """(B, N, D) the observations a robot that has never smelled anything would have now (``observe``)."""
        return observe(self, blind=True)

    def _robot_counters(self) -> np.ndarray:
        """(B, N) uint64 counters of this step's random numbers: t * N + robot, per world."""
        n = self.n_robots
        return self.t.astype(np.uint64)[:, None] * np.uint64(n) + np.arange(n, dtype=np.uint64)

    def _check_finite(self) -> None:
        """The runtime guard: a non-finite position, reading or wind is an error, never a NaN result."""
        bad = ~(np.isfinite(self.pos).all(-1) & np.isfinite(self.reading) & np.isfinite(self.wind).all(-1))
        if bad.any():
            b, n = np.argwhere(bad)[0]
            raise FloatingPointError(
                f"the simulation became non-finite at step {self.t[b]} (world {b}, robot {n}: position "
                f"{self.pos[b, n]}, reading {self.reading[b, n]}, wind {self.wind[b, n]}); the config is outside what "
                "the model can run"
            )

    def _outcomes(self, act: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, N) robots that reached a source not yet found (every robot there now finds it) and robots
        that left the area; records who found which source at which step."""
        cfg = self.config
        offset = self.pos[:, :, None, :] - self.source_pos[:, None]
        dist = np.sqrt((offset * offset).sum(axis=-1))  # (B, N, K), as np.linalg.norm computes it
        near = (dist <= cfg.success_radius) & (self.found_by[:, None, :] < 0) & act[..., None]
        reached = near.any(axis=-1)
        first_robot = np.argmax(near, axis=1)  # (B, K)
        newly = near.any(axis=1) & (self.found_by < 0)
        self.found_by = np.where(newly, first_robot, self.found_by)
        self.found_step = np.where(newly, self.t[:, None], self.found_step)
        self.found_source = np.where(reached, np.argmax(near, axis=-1), self.found_source)
        p = cfg.plume
        x, y = self.pos[..., 0], self.pos[..., 1]
        outside = act & ~reached & ((x < p.x_min) | (x > p.x_max) | (y < p.y_min) | (y > p.y_max))
        return reached, outside

    # ------------------------------------------------------------------------------------- sensing
    def _in_plume(self, points: np.ndarray) -> np.ndarray:
        """(B, Q, 2) points of the area -> where each world's plume is read for them, r - d (``source_region``)."""
        return points if self.region is None else points - self.offset[:, None]

    def _sense(self) -> np.ndarray:
        """(B, N) readings at the robots: scaled concentration, additive noise, detection threshold."""
        cfg = self.config
        reading = self.plume.concentration_at(self._in_plume(self.pos)) * self.plume.sensor_scale
        if cfg.sensor_noise > 0:
            reading = np.maximum(reading + cfg.sensor_noise * normal(self._keys[:, _SENSOR, None],
                                                                     self._robot_counters()), 0.0)  # fmt: skip
        return np.where(reading < cfg.detection_threshold, 0.0, reading)

    # ------------------------------------------------------------------------------- global state
    def state(self) -> np.ndarray:
        """(B, S) float32 global state: per robot (x, y, cos, sin, reading, running), per source found,
        and the elapsed fraction of the step limit."""
        self._require_reset("state")
        per_robot = np.stack(
            [self.pos[..., 0], self.pos[..., 1], np.cos(self.heading), np.sin(self.heading),
             np.minimum(self.reading, self.config.reading_max), self.active.astype(float)], axis=-1,
        )  # fmt: skip
        found = (self.found_by >= 0).astype(float)
        elapsed = np.minimum(self.t / self.config.max_steps, 1.0)[:, None]
        return np.concatenate([per_robot.reshape(self.batch_size, -1), found, elapsed], axis=1).astype(np.float32)

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of ``state()`` (``state_bounds(config)``)."""
        return state_bounds(self.config)

    def distance_overhead(self) -> tuple[np.ndarray, np.ndarray]:
        """(B, N) straight-line distance from start to the current position, and path length / that
        (the paper's distance overhead; NaN where the straight line is 0)."""
        d = self.pos - self.start
        straight = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])  # np.linalg.norm's sum, without its cost
        overhead = np.divide(self.path, straight, out=np.full_like(straight, np.nan), where=straight > 0)
        return straight, overhead
