"""The filament-based plume (Farrell et al. 2002): wind field plus puffs, B worlds at once."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odor_marl.plume import compiled, kernel, rng
from odor_marl.plume.config import PlumeConfig, steps
from odor_marl.plume.puffs import PuffSet
from odor_marl.plume.wind import WindField

_WIND, _RELEASE, _TRANSPORT = range(3)  # random streams
#: World seeds lie in [0, 2**62), so a seed plus any ``seed_offset`` (at most 2**61) fits an int64.
MAX_SEED = 2**62


def world_seeds(seed: int | Sequence[int], batch_size: int) -> np.ndarray:
    """Seeds of the B worlds: ``seed`` gives seed, seed + 1, ...; a sequence gives one per world."""
    if np.ndim(seed) == 0:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise ValueError(f"seed must be an integer or a sequence of {batch_size} integers, got {seed!r}")
        seeds = [int(seed) + k for k in range(batch_size)]
    else:
        seeds = list(seed) if not isinstance(seed, np.ndarray) else seed.tolist()
        if len(seeds) != batch_size or not all(isinstance(s, int | np.integer) and not isinstance(s, bool)
                                               for s in seeds):  # fmt: skip
            raise ValueError(f"seed must be an integer or a sequence of {batch_size} integers, got {seed!r}")
    if min(seeds) < 0 or max(seeds) >= MAX_SEED:
        raise ValueError(f"seeds must lie in [0, 2**62), got {min(seeds)}..{max(seeds)}")
    return np.array(seeds, dtype=np.int64)


class SourcesFromConfig:
    """``n_sources``, ``source_positions`` and ``sensor_scale`` of a plume that holds a ``PlumeConfig``."""

    config: PlumeConfig

    @property
    def n_sources(self) -> int:
        return self.config.n_sources

    @property
    def source_positions(self) -> np.ndarray:
        """(K, 2) source positions (m)."""
        return np.array(self.config.sources, dtype=float)

    @property
    def sensor_scale(self) -> float:
        return self.config.sensor_scale


class PuffQueries(SourcesFromConfig):
    """The ``PlumeModel`` queries of a plume made of a ``WindField`` (``wind``) and a ``PuffSet`` (``puffs``)."""

    batch_size: int
    wind: WindField
    puffs: PuffSet

    def wind_at(self, points: np.ndarray) -> np.ndarray:
        """Wind (m/s) at ``points`` (B, Q, 2) -> (B, Q, 2)."""
        points = check_points(points, self.batch_size)
        return self.wind.velocity_at(points[..., 0], points[..., 1])

    def concentration_at(self, points: np.ndarray, per_source: bool = False) -> np.ndarray:
        """Concentration (model units) at ``points`` (B, Q, 2) on z = 0 -> (B, Q), or (B, Q, K) per source."""
        points = check_points(points, self.batch_size)
        return self.puffs.concentration_at(points[..., 0], points[..., 1], per_source)

    def concentration_grid(self, xs: np.ndarray, ys: np.ndarray, world: int = 0) -> np.ndarray:
        """Concentration (model units) of one world on the grid ys x xs -> (len(ys), len(xs))."""
        return self.puffs.concentration_grid(world, np.asarray(xs, float), np.asarray(ys, float))

    @property
    def n_live(self) -> np.ndarray:
        """(B,) live puffs per world."""
        return self.puffs.n_live


class FilamentPlume(PuffQueries):
    """B independent filament plumes sharing one config (the ``PlumeModel`` protocol).

    World b of a batch reset with seeds s gives bit-identical results to a batch of one reset with s[b].

    Example:
        >>> plume = FilamentPlume(PlumeConfig(), batch_size=4)
        >>> plume.reset(seed=0)           # worlds get seeds 0, 1, 2, 3; warm-up included
        >>> plume.advance(1.0)            # one robot step of plume time
        >>> c = plume.concentration_at(np.zeros((4, 1, 2)) + (20.0, 0.0))  # (4, 1)
    """

    def __init__(self, config: PlumeConfig | None = None, batch_size: int = 1) -> None:
        if isinstance(batch_size, bool) or not isinstance(batch_size, int | np.integer) or batch_size < 1:
            raise ValueError(f"batch_size = {batch_size!r} must be an integer >= 1")
        self.config = config if config is not None else PlumeConfig()
        self.batch_size = int(batch_size)
        self.wind = WindField(self.config)
        self.puffs = PuffSet(self.config)
        self.time = np.zeros(self.batch_size)  # (B,) s since each world's reset
        self._step = np.zeros(self.batch_size, dtype=np.int64)  # (B,) puff steps, warm-up included
        self._keys: np.ndarray | None = None

    def reset(self, seed: int | Sequence[int], worlds: Sequence[int] | None = None) -> None:
        """Start every world afresh from its seed and run the warm-up (``warmup_time`` s).

        ``worlds``: reset only these worlds (indices), with ``seed`` giving one seed per listed world; the
        others go on. A world reset alone equals the same seed reset in a whole batch (the warm-up runs
        in a batch of the listed worlds, whose state then replaces theirs).
        """
        if worlds is not None:
            self._reset_worlds(np.asarray(worlds, dtype=np.int64), seed)
            return
        seeds = world_seeds(seed, self.batch_size)
        self._keys = rng.stream_keys(seeds, 3)
        self.wind.reset(self._keys[:, _WIND])
        self.puffs.resize(self.batch_size)
        self._step = np.zeros(self.batch_size, dtype=np.int64)
        cfg = self.config
        self._run(steps("warmup_time", cfg.warmup_time, "puff_dt", cfg.puff_dt), cfg.puff_dt)
        self.time = np.zeros(self.batch_size)

    def _reset_worlds(self, worlds: np.ndarray, seed: int | Sequence[int]) -> None:
        if self._keys is None:
            raise RuntimeError("reset every world once before resetting some")
        if worlds.ndim != 1 or worlds.size == 0 or worlds.min() < 0 or worlds.max() >= self.batch_size:
            raise ValueError(f"worlds must list indices in [0, {self.batch_size}), got {worlds!r}")
        fresh = FilamentPlume(self.config, len(worlds))
        fresh.reset(seed)
        self._keys[worlds] = fresh._keys
        self.wind.replace_worlds(worlds, fresh.wind)
        self.puffs.replace_worlds(worlds, fresh.puffs)
        self._step[worlds], self.time[worlds] = fresh._step, fresh.time

    def advance(self, duration: float, worlds: np.ndarray | None = None) -> None:
        """Advance all worlds by ``duration`` s (a whole number of ``puff_dt``). ``worlds`` (B,) bool: the compiled
        path advances only these and leaves the others where they are (each world's plume is its own, so the
        advanced ones are the same either way); the numpy path advances all."""
        if self._keys is None:
            raise RuntimeError("call reset(seed) before advance()")
        self._run(steps("duration", duration, "puff_dt", self.config.puff_dt), self.config.puff_dt, worlds)

    def _run(self, n_steps: int, dt: float, worlds: np.ndarray | None = None) -> None:
        wind_steps = round(dt / self.config.wind_dt)
        keys = self._keys
        if compiled.USE_NUMBA:
            self._run_compiled(n_steps, dt, wind_steps, worlds)
            if worlds is not None:
                for _ in range(n_steps):
                    self.time = np.where(worlds, self.time + dt, self.time)
                return
        else:
            for _ in range(n_steps):
                self.wind.advance(wind_steps)
                self.puffs.release(keys[:, _RELEASE], self._step, dt)
                self.puffs.transport(keys[:, _TRANSPORT], self._step, dt, self.wind.velocity_at)
                self._step += 1
        for _ in range(n_steps):
            self.time += dt

    def _run_compiled(self, n_steps: int, dt: float, wind_steps: int, worlds: np.ndarray | None = None) -> None:
        """``_run``'s loop in one compiled call (``kernel.run_steps``), bit-identical to it."""
        cfg, wind, noise, puffs = self.config, self.wind, self.wind.noise, self.puffs
        scale = cfg.centre_rel_diff_scale * np.sqrt(cfg.centre_rel_diff_dt * dt)
        kernel.run_steps(
            n_steps,
            self._keys,
            self._step,
            (wind.grid, wind.mean, wind._ramp_x, wind._ramp_y, wind.coefficients, wind_steps, cfg.x_min, cfg.y_min,
             wind.dx, wind.dy),
            (noise.state, wind._noise_step, noise.m, noise.g, wind.substeps),
            (puffs.data, puffs.n_live, puffs._release_cdf(dt), puffs.src_xy, dt, float(scale),
             cfg.puff_spread_rate * dt, cfg.puff_init_r_sq, (cfg.x_min, cfg.x_max, cfg.y_min, cfg.y_max),
             cfg.vertical_dispersion),
            None if worlds is None else np.asarray(worlds, np.bool_),
        )  # fmt: skip


def check_points(points: np.ndarray, batch_size: int) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[0] != batch_size or points.shape[2] != 2:
        raise ValueError(f"points must have shape (B={batch_size}, Q, 2), got {points.shape}")
    return points
