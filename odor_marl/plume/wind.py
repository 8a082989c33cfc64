"""Farrell et al. (2002) wind field on a coarse grid, batched over B worlds.

The field (u, v) lives on the n_x x n_y interior nodes spanning the area plus one ring of ghost
nodes. Each step (pompy's WindModel.update):

1. the 8 corner values (u and v at the 4 ghost corners) follow coloured noise around the mean wind,
2. the ghost ring interpolates linearly between its corners,
3. the interior takes an explicit Euler step of
   du/dt = -(u du/dx + v du/dy) + k_x/2 d2u/dx2 + k_y/2 d2u/dy2 (and the same for v)
   with centred differences.

Off-grid velocities use bicubic convolution (Keys 1981, a = -0.75: C1 and interpolating) over the
full grid, ghost ring included (equal to torch's bicubic ``grid_sample`` to rounding, tested); pompy uses a
cubic spline over the interior nodes. Our choice, for speed, validated by the statistics test against pompy.

The ghost ring and PDE (``advance_world``), the corner noise and the lookup (``_bicubic_point``) are
compiled with numba and evaluate every expression of their numpy references (``_advance_numpy``,
``ColouredNoise.run``, ``_bicubic_numpy``) in the same order, so both give bit-identical winds
(tests/test_wind_kernel.py); ``odor_marl.plume.compiled`` selects the path. ``odor_marl.plume.kernel`` runs
them inside the compiled plume step.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.linalg import cholesky

from odor_marl.plume import compiled, rng
from odor_marl.plume.config import PlumeConfig

_N_CORNERS = 8  # u and v at 4 corners, in pompy's order (u_tl, u_tr, u_bl, u_br, v_tl, v_tr, v_bl, v_br)
_INIT_COUNTERS = 2 * _N_CORNERS  # counters reserved for the stationary initial state


class ColouredNoise:
    """The corner noise: a damped oscillator x'' + 2 zeta w x' + w^2 x = G w^2 n(t), per channel.

    Integrated with Euler steps of ``noise_dt`` on the state s = (x, x'): s <- M s + g n with
    M = I + dt A and g = (0, G w^2) * (dt for "dt", sqrt(dt) for "sqrt_dt"), exactly as pompy's
    ColouredNoiseGenerator does for its two options. ``state`` has shape (B, 8, 2).
    """

    def __init__(self, config: PlumeConfig) -> None:
        self.m, self.g, cov = config.noise_recursion()  # cov: stationary, for a warm initial state
        self._chol = cholesky(cov, lower=True) if np.any(cov) else np.zeros((2, 2))
        self.state = np.zeros((0, _N_CORNERS, 2))

    @property
    def stationary_std(self) -> float:
        """Stationary standard deviation of each corner's noise output x (m/s)."""
        return float(np.hypot(*self._chol[0]))

    def reset(self, key: np.ndarray) -> None:
        """Draw each world's state from the stationary distribution; ``key`` (B,) uint64."""
        z = rng.normal(key[:, None], np.arange(_INIT_COUNTERS, dtype=np.uint64)).reshape(-1, _N_CORNERS, 2)
        (l00, _), (l10, l11) = self._chol  # elementwise, not matmul: bit-identical for any batch size
        self.state = np.stack([l00 * z[..., 0], l10 * z[..., 0] + l11 * z[..., 1]], axis=-1)

    def run(self, key: np.ndarray, first_step: np.ndarray, n_steps: int, every: int) -> np.ndarray:
        """Advance ``n_steps`` noise steps; return the outputs x after every ``every``-th step.

        One Euler step per noise step, elementwise: x <- m00 x + m01 x' + g0 n, x' <- m10 x + m11 x' + g1 n
        (the compiled plume step evaluates the same expressions in the same order).

        Args:
            key: (B,) uint64 stream keys.
            first_step: (B,) or scalar: each world's index of the first step (selects its random numbers).
        Returns:
            (n_steps // every, B, 8) noise outputs (m/s).
        """
        first = np.broadcast_to(np.asarray(first_step, dtype=np.uint64), key.shape)
        step = first[:, None] + np.arange(n_steps, dtype=np.uint64)  # (B, n_steps)
        counters = np.uint64(_INIT_COUNTERS) + step * np.uint64(_N_CORNERS)
        n = rng.normal(key[:, None, None], counters[:, :, None] + np.arange(_N_CORNERS, dtype=np.uint64))
        (m00, m01), (m10, m11) = self.m
        g0, g1 = self.g
        x, v = self.state[..., 0], self.state[..., 1]  # (B, 8)
        out = []
        for t in range(n_steps):
            x, v = m00 * x + m01 * v + g0 * n[:, t], m10 * x + m11 * v + g1 * n[:, t]
            if (t + 1) % every == 0:
                out.append(x)
        self.state = np.stack([x, v], axis=-1)
        return np.stack(out) if out else np.zeros((0, *x.shape))


class WindField:
    """Batched coarse-grid wind; ``grid`` has shape (2, B, n_x + 2, n_y + 2) holding u and v in m/s."""

    def __init__(self, config: PlumeConfig) -> None:
        self.config = config
        nx, ny = config.wind_grid
        self.dx, self.dy = config.grid_spacing
        self.mean = config.wind_speed * np.array([np.cos(config.wind_direction), np.sin(config.wind_direction)])
        self.noise = ColouredNoise(config)
        self.substeps = round(config.wind_dt / config.noise_dt)
        # Ghost-ring ramps: node i of an edge of n nodes sits at fraction i / (n - 1) from its first corner.
        self._ramp_x = np.linspace(0.0, 1.0, nx + 2)
        self._ramp_y = np.linspace(0.0, 1.0, ny + 2)
        self.grid = np.zeros((2, 0, nx + 2, ny + 2))
        self._noise_step = np.zeros(0, dtype=np.int64)

    @property
    def batch_size(self) -> int:
        return self.grid.shape[1]

    def reset(self, key: np.ndarray) -> None:
        """Uniform mean wind, corner noise from its stationary distribution; ``key`` (B,) uint64."""
        nx, ny = self.config.wind_grid
        self.key = key
        self.grid = np.broadcast_to(self.mean[:, None, None, None], (2, len(key), nx + 2, ny + 2)).copy()
        self.noise.reset(key)
        self._noise_step = np.zeros(len(key), dtype=np.int64)
        _set_ring_numpy(self.grid, self.noise.state[..., 0], self.mean, self._ramp_x, self._ramp_y)

    def replace_worlds(self, worlds: np.ndarray, other: WindField) -> None:
        """Take the whole state of ``other``'s worlds 0, 1, ... for ``worlds`` (a partial reset)."""
        self.grid[:, worlds] = other.grid
        self.key[worlds] = other.key
        self.noise.state[worlds] = other.noise.state
        self._noise_step[worlds] = other._noise_step

    def advance(self, n_steps: int) -> None:
        """Take ``n_steps`` wind steps of ``wind_dt`` (each: noise, ghost ring, interior PDE)."""
        if n_steps == 0:
            return
        corner_noise = self.noise.run(self.key, self._noise_step, n_steps * self.substeps, self.substeps)
        self._noise_step += n_steps * self.substeps
        step = _advance_compiled if compiled.USE_NUMBA else _advance_numpy
        step(self.grid, np.ascontiguousarray(corner_noise), self.mean, self._ramp_x, self._ramp_y, *self.coefficients)

    @property
    def coefficients(self) -> tuple[float, float, float, float, float]:
        """The Euler update's coefficients with dt folded in (centred differences): adv_x, adv_y (-dt / (2 d),
        s/m), dif_x, dif_y (k dt / (2 d^2)) and dif_c = -2 (dif_x + dif_y)."""
        kx, ky = self.config.wind_diffusivity
        dt = self.config.wind_dt
        dif_x, dif_y = 0.5 * kx * dt / self.dx**2, 0.5 * ky * dt / self.dy**2
        return -0.5 * dt / self.dx, -0.5 * dt / self.dy, dif_x, dif_y, -2.0 * (dif_x + dif_y)

    def velocity_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Wind (m/s) at points x, y of shape (B, n) (one row per world); returns shape (B, n, 2).

        Bicubic convolution (Keys, a = -0.75) over the whole grid, ghost ring included, so cells at the
        edge of the area use the ghost nodes as their outer stencil points; points beyond the ghost ring
        take the value at its edge.
        """
        c = self.config
        out = np.empty((*np.shape(x), 2))
        lookup = _bicubic_compiled if compiled.USE_NUMBA else _bicubic_numpy
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        lookup(self.grid, x, y, c.x_min, c.y_min, self.dx, self.dy, out)
        return out


@numba.njit(cache=True)
def _keys_weights(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Keys (1981) cubic convolution weights, a = -0.75, of the 4 nodes at offsets -1, 0, 1, 2 from a point
    at fraction ``t`` in [0, 1) of its cell: scalars (the compiled lookup) or arrays (the numpy reference),
    the same expressions either way."""
    a = -0.75
    x0, x1, x2, x3 = t + 1.0, t, 1.0 - t, 2.0 - t
    return (((a * x0 - 5.0 * a) * x0 + 8.0 * a) * x0 - 4.0 * a,
            ((a + 2.0) * x1 - (a + 3.0)) * x1 * x1 + 1.0,
            ((a + 2.0) * x2 - (a + 3.0)) * x2 * x2 + 1.0,
            ((a * x3 - 5.0 * a) * x3 + 8.0 * a) * x3 - 4.0 * a)  # fmt: skip


def _bicubic_numpy(grid: np.ndarray, x: np.ndarray, y: np.ndarray, x_min: float, y_min: float, dx: float,
                   dy: float, out: np.ndarray) -> None:  # fmt: skip
    """Numpy reference of the wind lookup: ``grid`` (2, B, n_x + 2, n_y + 2), points x, y (B, n) (m) -> ``out``
    (B, n, 2). Grid index of x: (x - x_min) / dx + 1 (the ghost ring is index 0), clipped to the grid; the
    4 x 4 node taps are clipped too. Interpolates along x, then y."""
    n_x, n_y = grid.shape[2], grid.shape[3]
    fx = np.clip((x - x_min) / dx + 1.0, 0.0, n_x - 1.0)
    fy = np.clip((y - y_min) / dy + 1.0, 0.0, n_y - 1.0)
    ix, iy = np.floor(fx), np.floor(fy)
    wx, wy = _keys_weights(fx - ix), _keys_weights(fy - iy)
    ix, iy = ix.astype(np.int64), iy.astype(np.int64)
    cols = [np.clip(ix + k - 1, 0, n_x - 1) for k in range(4)]
    rows = [np.clip(iy + k - 1, 0, n_y - 1) for k in range(4)]
    world = np.arange(grid.shape[1])[:, None]
    for c in range(2):
        g = grid[c]
        along_x = [wx[0] * g[world, cols[0], r] + wx[1] * g[world, cols[1], r] + wx[2] * g[world, cols[2], r]
                   + wx[3] * g[world, cols[3], r] for r in rows]  # fmt: skip
        out[..., c] = wy[0] * along_x[0] + wy[1] * along_x[1] + wy[2] * along_x[2] + wy[3] * along_x[3]


@numba.njit(cache=True)
def _bicubic_point(grid: np.ndarray, b: int, px: float, py: float, x_min: float, y_min: float, dx: float,
                   dy: float) -> tuple[float, float]:  # fmt: skip
    """``_bicubic_numpy`` at one point of world b: (u, v), the same expressions in the same order."""
    n_x, n_y = grid.shape[2], grid.shape[3]
    fx = min(max((px - x_min) / dx + 1.0, 0.0), n_x - 1.0)
    fy = min(max((py - y_min) / dy + 1.0, 0.0), n_y - 1.0)
    ix, iy = np.floor(fx), np.floor(fy)
    wx = _keys_weights(fx - ix)
    wy = _keys_weights(fy - iy)
    i, j = int(ix), int(iy)
    cols = (max(i - 1, 0), min(i, n_x - 1), min(i + 1, n_x - 1), min(i + 2, n_x - 1))
    rows = (max(j - 1, 0), min(j, n_y - 1), min(j + 1, n_y - 1), min(j + 2, n_y - 1))
    return (_bicubic_sum(grid[0, b], cols, rows, wx, wy), _bicubic_sum(grid[1, b], cols, rows, wx, wy))


@numba.njit(cache=True)
def _bicubic_sum(g: np.ndarray, cols: tuple, rows: tuple, wx: tuple, wy: tuple) -> float:
    """sum_r wy[r] (sum_k wx[k] g[cols[k], rows[r]]), each sum left to right (as the numpy reference)."""
    total = 0.0
    for n in range(4):
        r = rows[n]
        along_x = wx[0] * g[cols[0], r] + wx[1] * g[cols[1], r] + wx[2] * g[cols[2], r] + wx[3] * g[cols[3], r]
        total = wy[0] * along_x if n == 0 else total + wy[n] * along_x
    return total


@numba.njit(cache=True)
def _bicubic_compiled(grid: np.ndarray, x: np.ndarray, y: np.ndarray, x_min: float, y_min: float, dx: float,
                      dy: float, out: np.ndarray) -> None:  # fmt: skip
    """``_bicubic_numpy`` compiled, point by point."""
    for b in range(x.shape[0]):
        for k in range(x.shape[1]):
            out[b, k, 0], out[b, k, 1] = _bicubic_point(grid, b, x[b, k], y[b, k], x_min, y_min, dx, dy)


def _set_ring_numpy(grid: np.ndarray, noise: np.ndarray, mean: np.ndarray, ramp_x: np.ndarray,
                    ramp_y: np.ndarray) -> None:  # fmt: skip
    """Ghost ring of ``grid`` (2, B, n_x + 2, n_y + 2) from corner noise (B, 8) (m/s): corners = mean (2,) +
    noise, linear along each edge (pompy's ramp; ``ramp_x`` (n_x + 2,), ``ramp_y`` (n_y + 2,) in [0, 1]).

    Corners tl, tr, bl, br sit at grid index (0, 0), (-1, 0), (0, -1), (-1, -1); the x edges are written
    last, so they hold the corners.
    """
    corners = noise.reshape(-1, 2, 4) + mean[None, :, None]  # (B, component, corner)
    tl, tr, bl, br = corners.transpose(2, 1, 0)[..., None]  # each (2, B, 1)
    grid[:, :, :, 0] = tl + (tr - tl) * ramp_x  # (2, B, n_x + 2)
    grid[:, :, :, -1] = bl + (br - bl) * ramp_x
    grid[:, :, 0, :] = tl + (bl - tl) * ramp_y
    grid[:, :, -1, :] = tr + (br - tr) * ramp_y


def _advance_numpy(grid: np.ndarray, corner_noise: np.ndarray, mean: np.ndarray, ramp_x: np.ndarray,
                   ramp_y: np.ndarray, adv_x: float, adv_y: float, dif_x: float, dif_y: float,
                   dif_c: float) -> None:  # fmt: skip
    """Numpy reference of the wind steps: per row of ``corner_noise`` (n_steps, B, 8), the ghost ring of
    ``grid`` (2, B, n_x + 2, n_y + 2), then one Jacobi Euler step of the interior, in place.

    ``adv_*`` (-dt / (2 d), s/m) and ``dif_*`` (k dt / (2 d^2), dimensionless) fold dt into the centred
    differences; ``dif_c = -2 (dif_x + dif_y)``.
    """
    inner = grid[:, :, 1:-1, 1:-1]
    east, west = grid[:, :, 2:, 1:-1], grid[:, :, :-2, 1:-1]
    north, south = grid[:, :, 1:-1, 2:], grid[:, :, 1:-1, :-2]
    # In-place arithmetic on preallocated buffers.
    change, term = np.empty(inner.shape), np.empty(inner.shape)
    u_adv, v_adv = np.empty(inner.shape[1:]), np.empty(inner.shape[1:])
    for noise in corner_noise:
        _set_ring_numpy(grid, noise, mean, ramp_x, ramp_y)
        np.multiply(inner[0], adv_x, out=u_adv)
        np.multiply(inner[1], adv_y, out=v_adv)
        np.subtract(east, west, out=change)  # advection -u df/dx - v df/dy
        change *= u_adv
        np.subtract(north, south, out=term)
        term *= v_adv
        change += term
        np.add(east, west, out=term)  # diffusion k_x/2 d2f/dx2 + k_y/2 d2f/dy2
        term *= dif_x
        change += term
        np.add(north, south, out=term)
        term *= dif_y
        change += term
        np.multiply(inner, dif_c, out=term)
        change += term
        inner += change


@numba.njit(cache=True)
def _advance_compiled(grid: np.ndarray, corner_noise: np.ndarray, mean: np.ndarray, ramp_x: np.ndarray,
                      ramp_y: np.ndarray, adv_x: float, adv_y: float, dif_x: float, dif_y: float,
                      dif_c: float) -> None:  # fmt: skip
    """``_advance_numpy`` compiled: the same arguments, the same operations in the same order per node.

    Worlds are independent, so each runs all its steps in turn (``advance_world``).
    """
    for b in range(corner_noise.shape[1]):
        advance_world(grid, b, corner_noise[:, b], mean, ramp_x, ramp_y, adv_x, adv_y, dif_x, dif_y, dif_c)


@numba.njit(cache=True)
def advance_world(grid: np.ndarray, b: int, corner_noise: np.ndarray, mean: np.ndarray, ramp_x: np.ndarray,
                  ramp_y: np.ndarray, adv_x: float, adv_y: float, dif_x: float, dif_y: float,
                  dif_c: float) -> None:  # fmt: skip
    """The wind steps of world b, one per row of ``corner_noise`` (n_steps, 8): ghost ring, then the interior.

    Within a step every change is computed from the old grid before any node is updated (the Jacobi update
    of the numpy code). No fastmath, so no reassociation or fused multiply-add: bit-identical to numpy.
    """
    nx, ny = grid.shape[2] - 2, grid.shape[3] - 2
    change = np.empty((2, nx, ny))
    for t in range(corner_noise.shape[0]):
        for c in range(2):  # ghost ring, x edges last (as _set_ring_numpy)
            tl = corner_noise[t, 4 * c] + mean[c]
            tr = corner_noise[t, 4 * c + 1] + mean[c]
            bl = corner_noise[t, 4 * c + 2] + mean[c]
            br = corner_noise[t, 4 * c + 3] + mean[c]
            for i in range(nx + 2):
                grid[c, b, i, 0] = tl + (tr - tl) * ramp_x[i]
                grid[c, b, i, ny + 1] = bl + (br - bl) * ramp_x[i]
            for j in range(ny + 2):
                grid[c, b, 0, j] = tl + (bl - tl) * ramp_y[j]
                grid[c, b, nx + 1, j] = tr + (br - tr) * ramp_y[j]
        for i in range(1, nx + 1):
            for j in range(1, ny + 1):
                u_adv = grid[0, b, i, j] * adv_x
                v_adv = grid[1, b, i, j] * adv_y
                for c in range(2):
                    east, west = grid[c, b, i + 1, j], grid[c, b, i - 1, j]
                    north, south = grid[c, b, i, j + 1], grid[c, b, i, j - 1]
                    d = (east - west) * u_adv
                    d += (north - south) * v_adv
                    d += (east + west) * dif_x
                    d += (north + south) * dif_y
                    d += grid[c, b, i, j] * dif_c
                    change[c, i - 1, j - 1] = d
        for c in range(2):
            for i in range(nx):
                for j in range(ny):
                    grid[c, b, i + 1, j + 1] += change[c, i, j]
