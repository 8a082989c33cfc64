"""The compiled filament-plume step: every world's wind, release and transport for n puff steps in one call.

``FilamentPlume`` runs this kernel unless ``odor_marl.plume.compiled`` selects numpy; then it runs the numpy
references step by step (``ColouredNoise.run``, ``WindField.advance``, ``PuffSet.release``,
``PuffSet.transport``). The kernel evaluates the same expressions in the same order on the same random
numbers, world after world, so both paths give bit-identical plumes (tests/test_wind_kernel.py). Removed
puffs are dropped, not kept behind the live ones as the numpy compaction does: slots past ``n_live`` hold
no puff on either path.
"""

from __future__ import annotations

import numba
import numpy as np

from odor_marl.plume.rng import normal_scalar, uniform_scalar
from odor_marl.plume.wind import _INIT_COUNTERS, _N_CORNERS, _bicubic_point, advance_world

_X, _Y, _Z, _R_SQ, _SOURCE = range(5)  # the fields of PuffSet.data


def run_steps(n_steps: int, keys: np.ndarray, puff_step: np.ndarray, wind: tuple, noise: tuple, puffs: tuple,
              active: np.ndarray | None = None) -> None:  # fmt: skip
    """Advance every world (or those where ``active`` (B,) bool holds; the others stand still) by ``n_steps``
    puff steps, in place; worlds run in parallel threads (numba's thread count) when there are several.

    Args:
        keys: (B, 3) uint64 stream keys (wind noise, release, transport).
        puff_step: (B,) int64 puff steps so far (selects the release and transport numbers); advanced.
        wind: (grid (2, B, n_x + 2, n_y + 2), mean (2,), ramp_x, ramp_y, (adv_x, adv_y, dif_x, dif_y, dif_c),
            wind_steps per puff step, x_min, y_min, dx, dy) as ``WindField`` holds them.
        noise: (state (B, 8, 2), noise_step (B,) int64, M (2, 2), g (2,), substeps per wind step).
        puffs: (data (5, B, max_puffs), n_live (B,) int64, release CDF (K, n), sources (K, 2), dt,
            displacement std per axis, r^2 growth per step, initial r^2, (x_min, x_max, y_min, y_max),
            vertical dispersion).
    """
    run = _run_parallel if len(keys) > 1 and numba.get_num_threads() > 1 else _run_serial
    run(n_steps, keys, puff_step, wind, noise, puffs, np.ones(len(keys), np.bool_) if active is None else active)


def _run_worlds(n_steps: int, keys: np.ndarray, puff_step: np.ndarray, wind: tuple, noise: tuple,
                puffs: tuple, active: np.ndarray) -> None:  # fmt: skip
    """``run_steps``' loop: world after world (``prange`` runs them in threads when compiled parallel; each
    world touches only its own slices)."""
    grid, mean, ramp_x, ramp_y, coefs, wind_steps, gx_min, gy_min, dx, dy = wind
    adv_x, adv_y, dif_x, dif_y, dif_c = coefs
    state, noise_step, m, g, substeps = noise
    data, n_live, cdf, src_xy, dt, scale, spread, init_r_sq, bounds, vertical = puffs
    for b in numba.prange(keys.shape[0]):
        if not active[b]:
            continue
        corner = np.empty((wind_steps, _N_CORNERS))
        for _ in range(n_steps):
            _corner_noise(keys[b, 0], noise_step[b], state[b], m, g, substeps, corner)
            noise_step[b] += wind_steps * substeps
            advance_world(grid, b, corner, mean, ramp_x, ramp_y, adv_x, adv_y, dif_x, dif_y, dif_c)
            _release(keys[b, 1], puff_step[b], data[:, b], n_live, b, cdf, src_xy, init_r_sq)
            _transport(keys[b, 2], puff_step[b], data[:, b], n_live, b, grid, (gx_min, gy_min, dx, dy), dt, scale,
                       spread, bounds, vertical)  # fmt: skip
            puff_step[b] += 1


_run_serial = numba.njit(cache=True)(_run_worlds)
_run_parallel = numba.njit(cache=True, parallel=True)(_run_worlds)


@numba.njit(cache=True)
def _corner_noise(key: np.uint64, first: int, state: np.ndarray, m: np.ndarray, g: np.ndarray, substeps: int,
                  out: np.ndarray) -> None:  # fmt: skip
    """``ColouredNoise.run`` for one world: advance ``state`` (8, 2) by out.shape[0] * substeps Euler steps
    from noise step ``first``; ``out`` (wind steps, 8) gets the outputs x after every ``substeps``-th step."""
    for t in range(out.shape[0] * substeps):
        base = np.uint64(_INIT_COUNTERS) + np.uint64(first + t) * np.uint64(_N_CORNERS)
        for c in range(_N_CORNERS):
            n = normal_scalar(key, base + np.uint64(c))
            x, v = state[c, 0], state[c, 1]
            state[c, 0] = m[0, 0] * x + m[0, 1] * v + g[0] * n
            state[c, 1] = m[1, 0] * x + m[1, 1] * v + g[1] * n
            if (t + 1) % substeps == 0:
                out[(t + 1) // substeps - 1, c] = state[c, 0]


@numba.njit(cache=True)
def _release(key: np.uint64, step: int, data: np.ndarray, n_live: np.ndarray, b: int, cdf: np.ndarray,
             src_xy: np.ndarray, init_r_sq: float) -> None:  # fmt: skip
    """``PuffSet.release`` for world b: a Poisson count per source (inverse CDF), appended after the live
    puffs; the cap ``max_puffs`` clips later sources first. ``data`` (5, max_puffs) is world b's block."""
    n_src, room = cdf.shape[0], data.shape[1] - n_live[b]
    first, total = n_live[b], 0
    for k in range(n_src):
        u = uniform_scalar(key, np.uint64(step) * np.uint64(n_src) + np.uint64(k))
        count = 0
        for p in cdf[k]:
            count += u > p
        count = min(count, room - total)
        for slot in range(first + total, first + total + count):
            data[_X, slot], data[_Y, slot] = src_xy[k, 0], src_xy[k, 1]
            data[_Z, slot], data[_R_SQ, slot], data[_SOURCE, slot] = 0.0, init_r_sq, k
        total += count
    n_live[b] = first + total


@numba.njit(cache=True)
def _transport(key: np.uint64, step: int, data: np.ndarray, n_live: np.ndarray, b: int, grid: np.ndarray,
               geometry: tuple, dt: float, scale: float, spread: float, bounds: tuple,
               vertical: bool) -> None:  # fmt: skip
    """``PuffSet.transport`` for world b: each live puff moves by the wind at its position times dt plus
    white noise, grows by ``spread`` in r^2; those that leave ``bounds`` are dropped, the rest stay in order."""
    gx_min, gy_min, dx, dy = geometry
    x_min, x_max, y_min, y_max = bounds
    n_axes = 3 if vertical else 2
    kept = 0
    for i in range(n_live[b]):
        u, v = _bicubic_point(grid, b, data[_X, i], data[_Y, i], gx_min, gy_min, dx, dy)
        base = (np.uint64(step) * np.uint64(data.shape[1]) + np.uint64(i)) * np.uint64(3)
        x = data[_X, i] + (u * dt + normal_scalar(key, base) * scale)
        y = data[_Y, i] + (v * dt + normal_scalar(key, base + np.uint64(1)) * scale)
        z = data[_Z, i] + normal_scalar(key, base + np.uint64(2)) * scale if n_axes == 3 else data[_Z, i]
        if x >= x_min and x <= x_max and y >= y_min and y <= y_max:
            data[_X, kept], data[_Y, kept], data[_Z, kept] = x, y, z
            data[_R_SQ, kept], data[_SOURCE, kept] = data[_R_SQ, i] + spread, data[_SOURCE, i]
            kept += 1
    n_live[b] = kept
