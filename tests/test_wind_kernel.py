"""The compiled plume kernels are bit-identical to their numpy references: wind grids, the wind lookup, uniform
and normal random numbers, and whole plume episodes (the compiled puff step)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from odor_marl.plume import FilamentPlume, PlumeConfig, compiled, rng
from odor_marl.plume.wind import WindField

_CONFIGS = {
    "default": {},
    "other grid": dict(
        wind_grid=(14, 9),
        wind_diffusivity=(7.5, 31.0),
        wind_speed=2.3,
        wind_direction=0.7,
        noise_gain=4.0,
        wind_dt=0.02,
    ),
}


def _run_wind(config: PlumeConfig, batch: int, use_numba: bool, monkeypatch: pytest.MonkeyPatch) -> list[np.ndarray]:
    """Grids (copies) after each chunk of wind steps, from a perturbed reset state."""
    monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
    field = WindField(config)
    field.reset(np.arange(7, 7 + batch, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15))
    perturb = np.random.default_rng(batch).normal(scale=0.3, size=field.grid[:, :, 1:-1, 1:-1].shape)
    field.grid[:, :, 1:-1, 1:-1] += perturb  # a non-uniform start, so advection acts from step one
    grids = []
    for n in (1, 2, 0, 17, 60, 120):
        field.advance(n)
        grids.append(field.grid.copy())
    return grids


@pytest.mark.parametrize("integration", ["dt", "sqrt_dt"])
@pytest.mark.parametrize("config_name", list(_CONFIGS))
@pytest.mark.parametrize("batch", [1, 3, 64])
def test_kernel_grids_equal_numpy(batch: int, config_name: str, integration: str, monkeypatch: pytest.MonkeyPatch):
    """200 wind steps in chunks: every grid, ghost ring included, equal to the last bit."""
    config = PlumeConfig(noise_integration=integration, **_CONFIGS[config_name])
    fast = _run_wind(config, batch, True, monkeypatch)
    reference = _run_wind(config, batch, False, monkeypatch)
    assert not np.array_equal(reference[0], reference[-1])  # the field does evolve
    for got, want in zip(fast, reference, strict=True):
        assert np.array_equal(got, want)


_EPISODES = {
    "three sources, cut-off": dict(
        sources=((5.0, 0.0), (5.0, 6.0), (8.0, -5.0)), release_rate=(10.0, 6.0, 3.0), conc_cutoff=3.0
    ),
    "two sources": dict(sources=((5.0, 0.0), (5.0, 6.0)), release_rate=(10.0, 6.0)),
    "capped, flat, sqrt_dt": dict(
        sources=((5.0, 0.0), (5.0, 6.0)),
        release_rate=(10.0, 6.0),
        max_puffs=150,
        vertical_dispersion=False,
        noise_integration="sqrt_dt",
    ),
}


def _episode(use_numba: bool, monkeypatch: pytest.MonkeyPatch, **overrides) -> list[np.ndarray]:
    """Concentrations (per source), winds, the grid and the live puffs of each of 3 worlds (60 points per
    world), each second of a 60 s episode."""
    monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
    plume = FilamentPlume(PlumeConfig(**overrides), batch_size=3)
    plume.reset(seed=[4, 11, 2])
    gx, gy = np.meshgrid(np.linspace(6.0, 39.0, 12), np.linspace(-8.0, 8.0, 5), indexing="ij")
    points = np.broadcast_to(np.stack([gx.ravel(), gy.ravel()], axis=-1), (3, 60, 2))
    out = []
    for _ in range(60):
        plume.advance(1.0)
        out += [
            plume.concentration_at(points, per_source=True),
            plume.concentration_at(points),
            plume.wind_at(points),
            plume.wind.grid.copy(),
            plume.n_live.copy(),
            *(plume.puffs.data[:, b, :n].copy() for b, n in enumerate(plume.n_live)),
        ]
    return out


@pytest.mark.parametrize("name", list(_EPISODES))
def test_plume_episode_equal_with_and_without_kernel(name: str, monkeypatch: pytest.MonkeyPatch):
    """A whole FilamentPlume episode (warm-up, then 60 s) is identical on both paths: the compiled step
    (kernel.run_steps) and the numpy references step by step; in one case the puff cap binds."""
    fast = _episode(True, monkeypatch, **_EPISODES[name])
    reference = _episode(False, monkeypatch, **_EPISODES[name])
    assert fast[0].max() > 0  # the points see odour
    assert (max(n.max() for n in fast[4::8]) == 150) == ("capped" in name)
    for got, want in zip(fast, reference, strict=True):
        assert np.array_equal(got, want)


def test_uniform_equals_numpy(monkeypatch: pytest.MonkeyPatch):
    """The compiled hash gives the numpy reference's floats: broadcast arrays, extreme keys and counters, empty."""
    keys = np.concatenate([rng.stream_keys(np.arange(50), 3).ravel(), np.array([0, 1, 2**63, 2**64 - 1], np.uint64)])
    counters = np.concatenate([np.arange(2000, dtype=np.uint64), np.array([2**32, 2**63, 2**64 - 2, 2**64 - 1],
                                                                          np.uint64)])  # fmt: skip
    out = {}
    for use_numba in (True, False):
        monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
        out[use_numba] = (
            rng.uniform(keys[:, None], counters[None, ::-1]),
            rng.normal(keys[:, None], counters),
            rng.uniform(keys[3:4], np.array([17])),
            rng.uniform(np.array([5]), np.zeros((0, 1), np.int64)),
        )
    for got, want in zip(out[True], out[False], strict=True):
        assert np.shape(got) == np.shape(want) and np.array_equal(got, want)
    assert 0.0 < out[True][0].min() and out[True][0].max() < 1.0


def test_environment_switch_selects_numpy():
    """``ODOR_MARL_NO_NUMBA=1`` at import selects the numpy paths; the default is the kernels."""
    code = "from odor_marl.plume import compiled; print(compiled.USE_NUMBA)"
    for value, want in (("1", "False"), ("", "True")):
        env = {**os.environ, "ODOR_MARL_NO_NUMBA": value}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        assert out.stdout.strip() == want


def test_wind_lookup_equals_torch_bicubic_inside_the_ghost_ring(monkeypatch: pytest.MonkeyPatch):
    """Both lookups equal torch's bicubic grid_sample (Keys, a = -0.75, align_corners, border) to rounding
    within the ghost ring, and each other exactly; beyond the ring both give the edge value."""
    torch = pytest.importorskip("torch")
    config = PlumeConfig()
    field = WindField(config)
    field.reset(np.arange(3, dtype=np.uint64))
    field.grid += np.random.default_rng(0).normal(size=field.grid.shape)
    lo = (config.x_min - field.dx, config.y_min - field.dy)
    hi = (config.x_max + field.dx, config.y_max + field.dy)
    points = np.random.default_rng(1).uniform(lo, hi, size=(3, 4000, 2))
    got = {}
    for use_numba in (True, False):
        monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
        got[use_numba] = field.velocity_at(points[..., 0], points[..., 1])
    assert np.array_equal(got[True], got[False])
    where = (points - lo) / (np.array(hi) - lo) * 2 - 1
    want = torch.nn.functional.grid_sample(
        torch.from_numpy(field.grid).permute(1, 0, 3, 2), torch.from_numpy(where[:, None]), mode="bicubic",
        padding_mode="border", align_corners=True,
    )[:, :, 0].permute(0, 2, 1).numpy()  # fmt: skip
    np.testing.assert_allclose(got[True], want, rtol=0, atol=1e-13)
    beyond = field.velocity_at(np.full((3, 1), hi[0] + 5.0), np.full((3, 1), lo[1] - 5.0))[:, 0]
    assert np.array_equal(beyond, field.grid[:, :, -1, 0].T)


def test_batches_give_the_same_plume_on_any_thread_count_and_leave_torchs_threads_alone():
    """The compiled step runs a batch's worlds in numba's threads: 1 or 2 threads give the same bits, and
    starting the pool does not change torch's thread count (numba's OpenMP layer would)."""
    numba = pytest.importorskip("numba")
    torch = pytest.importorskip("torch")
    torch_threads, threads = torch.get_num_threads(), numba.get_num_threads()
    out = {}
    try:
        for n in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(n)
            plume = FilamentPlume(PlumeConfig(), batch_size=4)
            plume.reset(seed=3)
            plume.advance(5.0)
            out[n] = [plume.wind.grid.copy(), plume.n_live.copy(), plume.concentration_at(np.full((4, 2, 2), 20.0))]
    finally:
        numba.set_num_threads(threads)
    assert torch.get_num_threads() == torch_threads
    for got, want in zip(*out.values(), strict=True):
        assert np.array_equal(got, want)


@pytest.mark.parametrize("per_source", [False, True])
def test_indexed_concentration_equals_the_full_scan_bit_for_bit(per_source: bool):
    """The bucketed query (many points per world, a cut-off) sums the same puffs in the same slot order as
    the scan: equal bits at points on puffs, beside them, between them, beyond the area, in an empty world."""
    from odor_marl.plume import puffs
    from odor_marl.world.config import make_config

    cfg = make_config("search_two_sources_v0").plume
    plume = FilamentPlume(cfg, 3)
    plume.reset(seed=[0, 1, 2])
    plume.advance(12.0)
    plume.puffs.n_live[2] = 0  # an empty world
    gen = np.random.default_rng(5)
    q = 400
    qx, qy = gen.uniform(-2.0, 42.0, (3, q)), gen.uniform(-12.0, 12.0, (3, q))
    on = slice(0, 100)
    qx[:, on] = plume.puffs.x[:, :100] + gen.normal(0.0, 0.1, (3, 100))
    qy[:, on] = plume.puffs.y[:, :100] + gen.normal(0.0, 0.1, (3, 100))
    scan, indexed = np.zeros((3, q, 2)), np.zeros((3, q, 2))
    args = (plume.puffs.data, plume.puffs.n_live, qx, qy, cfg.puff_mol_amount, -0.5 * cfg.conc_cutoff**2, per_source)
    puffs._concentration_compiled(*args, scan)
    puffs._concentration_indexed(*args, indexed)
    assert np.array_equal(scan, indexed) and (scan[:2, on] > 0).any(-1).mean() > 0.5 and not scan[2].any()
    assert q >= puffs.INDEXED_QUERIES  # concentration_at takes this path for such a query
    expected = scan if per_source else scan[..., 0]
    assert np.array_equal(plume.concentration_at(np.stack([qx, qy], -1), per_source), expected)
