"""Odour puffs of the filament model (pompy's PlumeModel), batched over B worlds.

Puffs live in pre-allocated (B, max_puffs) arrays. The live puffs of world b always fill slots
[0, n_live[b]) in release order (a stable compaction after each step keeps them packed), so every
step works on the leading ``width = max(n_live)`` slots only (a view, no copy). Each step:

1. each source releases a Poisson(rate * dt) number of puffs at its position (z = 0),
2. every puff moves by the local wind plus a centre-relative white-noise velocity (x, y, and z when
   vertical dispersion is on) and its r^2 grows by ``puff_spread_rate * dt``,
3. puffs outside the area are removed.

Random numbers come from ``rng`` with counters (step, slot, axis), so world b of a batch is
bit-identical to the same seed run alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
from scipy.stats import poisson

from odor_marl.plume import compiled, rng
from odor_marl.plume.config import PlumeConfig

_TWO_PI_POW_1_5 = (2.0 * np.pi) ** 1.5
#: From this many query points per world on, ``concentration_at`` with a cut-off sorts each world's puffs by
#: x once and visits only those within reach of each query (a grid search's batched candidates, detection
#: maps); below it a plain scan of every puff is cheaper.
INDEXED_QUERIES = 8
_VIEWS = ("x", "y", "z", "r_sq", "source")


class PuffSet:
    """Puff state: ``x``, ``y``, ``z``, ``r_sq`` and ``source`` (its index, as a float) of shape
    (B, max_puffs), views of one block ``data``; world b's live puffs are its first ``n_live[b]`` slots."""

    def __init__(self, config: PlumeConfig) -> None:
        self.config = config
        self.src_xy = np.array(config.sources, dtype=float)  # (K, 2)
        self._cdf: dict[float, np.ndarray] = {}
        self.resize(0)

    def resize(self, batch_size: int) -> None:
        """Empty arrays for ``batch_size`` worlds."""
        # One (5, B, max_puffs) block, so the compaction reorders every field with one gather.
        self.data = np.zeros((5, batch_size, self.config.max_puffs))
        self.x, self.y, self.z, self.r_sq, self.source = self.data
        self.r_sq[:] = self.config.puff_init_r_sq  # dead slots keep a valid radius
        self.n_live = np.zeros(batch_size, dtype=np.int64)

    def __getstate__(self) -> dict:
        """Pickle and deepcopy keep ``data`` only: the field views are rebuilt from it, so a copy's views
        still alias its block (copied views would split from it and the copy would diverge)."""
        return {k: v for k, v in vars(self).items() if k not in _VIEWS}

    def __setstate__(self, state: dict) -> None:
        vars(self).update(state)
        self.x, self.y, self.z, self.r_sq, self.source = self.data

    @property
    def width(self) -> int:
        """Slots >= width are dead in every world."""
        return int(self.n_live.max()) if self.n_live.size else 0

    @property
    def alive(self) -> np.ndarray:
        """(B, max_puffs) live-slot mask."""
        return np.arange(self.config.max_puffs) < self.n_live[:, None]

    def _release_cdf(self, dt: float) -> np.ndarray:
        """(K, n) Poisson CDF of the release count per step, up to where it reaches 1 in float64."""
        if dt not in self._cdf:
            lam = np.asarray(self.config.rates) * dt
            n = int(lam.max() + 12 * np.sqrt(lam.max()) + 20)  # P(count >= n) < 1e-20
            self._cdf[dt] = poisson.cdf(np.arange(n)[None, :], lam[:, None])
        return self._cdf[dt]

    def replace_worlds(self, worlds: np.ndarray, other: PuffSet) -> None:
        """Take the puffs of ``other``'s worlds 0, 1, ... for ``worlds`` (a partial reset)."""
        self.data[:, worlds] = other.data
        self.n_live[worlds] = other.n_live

    def release(self, key: np.ndarray, step: np.ndarray, dt: float) -> None:
        """Poisson release at every source, appended after the live puffs; ``key`` (B,) uint64, ``step`` (B,)
        each world's puff step (selects its random numbers)."""
        cfg = self.config
        k = cfg.n_sources
        counters = np.asarray(step, dtype=np.uint64)[:, None] * np.uint64(k) + np.arange(k, dtype=np.uint64)
        u = rng.uniform(key[:, None], counters)  # (B, K)
        counts = (u[..., None] > self._release_cdf(dt)[None]).sum(axis=-1)  # inverse Poisson CDF
        room = cfg.max_puffs - self.n_live
        cum = np.minimum(np.cumsum(counts, axis=1), room[:, None])  # the cap clips later sources first
        n_new = cum[:, -1]
        if not n_new.any():
            return
        span = int((self.n_live + n_new).max())
        rank = np.arange(span) - self.n_live[:, None]  # 0-based rank of each new puff, (B, span)
        new = (rank >= 0) & (rank < n_new[:, None])
        src = np.minimum((rank[..., None] >= cum[:, None, :]).sum(axis=-1), k - 1)  # which source
        self.x[:, :span] = np.where(new, self.src_xy[src, 0], self.x[:, :span])
        self.y[:, :span] = np.where(new, self.src_xy[src, 1], self.y[:, :span])
        self.z[:, :span][new] = 0.0
        self.r_sq[:, :span][new] = cfg.puff_init_r_sq
        self.source[:, :span] = np.where(new, src, self.source[:, :span])
        self.n_live += n_new

    def transport(
        self, key: np.ndarray, step: np.ndarray, dt: float, wind: Callable[[np.ndarray, np.ndarray], np.ndarray]
    ) -> None:
        """Move the live puffs for ``dt`` s in ``wind(x, y) -> (..., 2)``; remove those that leave; ``step`` (B,)
        each world's puff step."""
        cfg = self.config
        w = self.width
        if w == 0:
            return
        x, y, z, r_sq = self.x[:, :w], self.y[:, :w], self.z[:, :w], self.r_sq[:, :w]
        vel = wind(x, y)  # (B, w, 2)
        n_axes = 3 if cfg.vertical_dispersion else 2
        slots = np.asarray(step, dtype=np.uint64)[:, None] * np.uint64(cfg.max_puffs) + np.arange(w, dtype=np.uint64)
        counters = slots[..., None] * np.uint64(3) + np.arange(n_axes, dtype=np.uint64)  # (B, w, axes)
        # White-noise velocity of std s at dt_ref has displacement std s * sqrt(dt_ref * dt) over dt.
        noise = rng.normal(key[:, None, None], counters) * (
            cfg.centre_rel_diff_scale * np.sqrt(cfg.centre_rel_diff_dt * dt)
        )
        x += vel[..., 0] * dt + noise[..., 0]
        y += vel[..., 1] * dt + noise[..., 1]
        if cfg.vertical_dispersion:
            z += noise[..., 2]
        r_sq += cfg.puff_spread_rate * dt
        keep = (x >= cfg.x_min) & (x <= cfg.x_max) & (y >= cfg.y_min) & (y <= cfg.y_max)
        keep &= np.arange(w) < self.n_live[:, None]
        # Stable compaction: survivors move to the front in their order, the removed follow in theirs.
        order = np.argsort(~keep, axis=1, kind="stable")
        self.data[:, :, :w] = np.take_along_axis(self.data[:, :, :w], order[None], axis=2)
        self.n_live = keep.sum(axis=1)

    def concentration_at(self, qx: np.ndarray, qy: np.ndarray, per_source: bool = False) -> np.ndarray:
        """Gaussian-puff sum at query points on z = 0 (model units).

        Each puff contributes Q / ((2 pi)^1.5 r^3) exp(-|p - p_i|^2 / (2 r^2)) (3-D Gaussian, r^2 = r_sq).

        Args:
            qx, qy: (B, n) query coordinates (m).
            per_source: also split by source.
        Returns:
            (B, n) summed, or (B, n, K) per source.
        """
        cfg = self.config
        k = cfg.n_sources
        if compiled.USE_NUMBA:
            out = np.zeros((*qx.shape, k))
            cutoff = -np.inf if cfg.conc_cutoff is None else -0.5 * cfg.conc_cutoff**2
            # Many queries per world against a cut-off: look up the puffs near each query in x-sorted
            # order instead of scanning them all (the same sums in the same slot order, bit-identical).
            indexed = cfg.conc_cutoff is not None and qx.shape[-1] >= INDEXED_QUERIES
            kernel = _concentration_indexed if indexed else _concentration_compiled
            kernel(self.data, self.n_live, np.asarray(qx, dtype=float), np.asarray(qy, dtype=float),
                   cfg.puff_mol_amount, cutoff, per_source, out)  # fmt: skip
            return out if per_source else out[..., 0]
        w = self.width
        if w == 0:
            return np.zeros((*qx.shape, k) if per_source else qx.shape)
        r_sq = self.r_sq[:, None, :w]
        d_sq = (self.x[:, None, :w] - qx[..., None]) ** 2 + (self.y[:, None, :w] - qy[..., None]) ** 2
        d_sq += self.z[:, None, :w] ** 2
        live = np.arange(w) < self.n_live[:, None]
        amp = np.where(live, cfg.puff_mol_amount / (_TWO_PI_POW_1_5 * r_sq[:, 0] ** 1.5), 0.0)
        expo = d_sq / (-2.0 * r_sq)
        if cfg.conc_cutoff is not None:  # far puffs add exactly 0 (exp(-inf)); one full-array exp keeps
            expo = np.where(expo > -0.5 * cfg.conc_cutoff**2, expo, -np.inf)  # batches bit-identical
        contrib = amp[:, None, :] * np.exp(expo)
        # Sequential sums (cumsum), not pairwise ones: trailing dead slots then add exact zeros, so a
        # world's result does not depend on the width other worlds of its batch need.
        if not per_source:
            return np.cumsum(contrib, axis=-1)[..., -1]
        src = self.source[:, None, :w]
        return np.stack([np.cumsum(np.where(src == j, contrib, 0.0), axis=-1)[..., -1] for j in range(k)], axis=-1)

    def concentration_grid(self, world: int, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Exact concentration (model units) on the grid ys x xs of world ``world``: shape (len(ys), len(xs)).

        Uses the separability of the Gaussian: C = sum_i a_i g_i(y) h_i(x), one matrix product.
        """
        n = self.n_live[world]
        px, py, pz, r_sq = (a[world, :n] for a in (self.x, self.y, self.z, self.r_sq))
        amp = self.config.puff_mol_amount / (_TWO_PI_POW_1_5 * r_sq**1.5) * np.exp(-(pz**2) / (2 * r_sq))
        gx = np.exp(-((np.asarray(xs)[None, :] - px[:, None]) ** 2) / (2 * r_sq[:, None]))
        gy = np.exp(-((np.asarray(ys)[None, :] - py[:, None]) ** 2) / (2 * r_sq[:, None]))
        return (gy * amp[:, None]).T @ gx


@numba.njit(cache=True, inline="always")
def _add_puff(data: np.ndarray, b: int, i: int, x: float, y: float, amount: float, cutoff: float, per_source: bool,
              out: np.ndarray) -> None:  # fmt: skip
    """Add puff i of world b's contribution at (x, y) on z = 0 to ``out`` (K,) (or its first entry), the numpy
    reference's expressions; nothing where its exponent is <= ``cutoff``."""
    r_sq = data[3, b, i]
    d_sq = (data[0, b, i] - x) ** 2 + (data[1, b, i] - y) ** 2
    d_sq += data[2, b, i] ** 2
    expo = d_sq / (-2.0 * r_sq)
    if expo > cutoff:
        j = int(data[4, b, i]) if per_source else 0
        out[j] += amount / (_TWO_PI_POW_1_5 * r_sq**1.5) * np.exp(expo)


@numba.njit(cache=True)
def _concentration_compiled(data: np.ndarray, n_live: np.ndarray, qx: np.ndarray, qy: np.ndarray, amount: float,
                            cutoff: float, per_source: bool, out: np.ndarray) -> None:  # fmt: skip
    """``concentration_at``'s numpy sums, puff by puff in slot order (the same expressions), into ``out``
    (B, n, K) (per source) or its first column (summed); puffs with exponent <= ``cutoff`` add nothing."""
    for b in range(qx.shape[0]):
        for q in range(qx.shape[1]):
            for i in range(n_live[b]):
                _add_puff(data, b, i, qx[b, q], qy[b, q], amount, cutoff, per_source, out[b, q])


@numba.njit(cache=True)
def _concentration_indexed(data: np.ndarray, n_live: np.ndarray, qx: np.ndarray, qy: np.ndarray, amount: float,
                           cutoff: float, per_source: bool, out: np.ndarray) -> None:  # fmt: skip
    """``_concentration_compiled`` for a finite ``cutoff``, visiting only the puffs that can reach a query.

    A puff adds something only where d^2 < c^2 r^2 (c^2 = -2 cutoff), so only puffs closer than
    reach = c r_max in x and in y can (r_max the world's largest radius, widened by a rounding margin).
    Each world's puffs are bucketed on a grid of cells ``reach`` wide (a counting sort, which keeps slot
    order within a cell); a query visits the 3 x 3 cells around it, puts their puffs back in slot order
    and sums them with the same expressions and the same test as the full scan: bit for bit its result.
    """
    c = np.sqrt(-2.0 * cutoff)
    buf = np.empty(data.shape[2], dtype=np.int64)
    for b in range(qx.shape[0]):
        n = n_live[b]
        if n == 0:
            continue
        px, py = data[0, b, :n], data[1, b, :n]
        reach = c * np.sqrt(np.max(data[3, b, :n])) * (1.0 + 1e-9) + 1e-12
        x0, y0 = np.min(px), np.min(py)
        nx = int((np.max(px) - x0) / reach) + 1
        ny = int((np.max(py) - y0) / reach) + 1
        cell = np.empty(n, dtype=np.int64)
        start = np.zeros(nx * ny + 1, dtype=np.int64)
        for i in range(n):
            cell[i] = min(int((px[i] - x0) / reach), nx - 1) * ny + min(int((py[i] - y0) / reach), ny - 1)
            start[cell[i] + 1] += 1
        for k in range(nx * ny):
            start[k + 1] += start[k]
        fill = start[:-1].copy()
        slots = np.empty(n, dtype=np.int64)
        for i in range(n):  # in slot order: each cell lists its puffs in slot order
            slots[fill[cell[i]]] = i
            fill[cell[i]] += 1
        for q in range(qx.shape[1]):
            fx, fy = (qx[b, q] - x0) / reach, (qy[b, q] - y0) / reach
            if not (-1.0 <= fx < nx + 1.0 and -1.0 <= fy < ny + 1.0):
                continue  # farther than reach from every puff
            cx, cy = int(np.floor(fx)), int(np.floor(fy))
            m = 0
            for ix in range(max(cx - 1, 0), min(cx + 2, nx)):
                for iy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    k = ix * ny + iy
                    for t in range(start[k], start[k + 1]):
                        buf[m] = slots[t]
                        m += 1
            for u in range(1, m):  # insertion sort: back to slot order (a handful of puffs)
                v, w = buf[u], u - 1
                while w >= 0 and buf[w] > v:
                    buf[w + 1] = buf[w]
                    w -= 1
                buf[w + 1] = v
            for t in range(m):
                _add_puff(data, b, buf[t], qx[b, q], qy[b, q], amount, cutoff, per_source, out[b, q])
