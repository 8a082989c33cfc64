"""The plume model against analytic answers: single puffs, uniform-wind transport, release, wind field."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from odor_marl.plume import FilamentPlume, GaussianPlume, PlumeConfig
from odor_marl.plume.rng import stream_keys
from odor_marl.plume.wind import ColouredNoise

CALM = PlumeConfig(noise_gain=0.0, centre_rel_diff_scale=0.0, vertical_dispersion=False, warmup_time=0.0)


def _one_puff(config: PlumeConfig, xyz: tuple[float, float, float], r_sq: float) -> FilamentPlume:
    """A plume holding exactly one live puff (release rate 0)."""
    plume = FilamentPlume(replace(config, release_rate=0.0))
    plume.reset(seed=0)
    p = plume.puffs
    p.x[0, 0], p.y[0, 0], p.z[0, 0], p.r_sq[0, 0] = xyz[0], xyz[1], xyz[2], r_sq
    p.n_live[0] = 1
    return plume


def test_single_puff_concentration_is_the_3d_gaussian():
    cfg = CALM
    r_sq, z = 0.04, 0.1
    plume = _one_puff(cfg, (12.0, 1.0, z), r_sq)
    q = np.array([[[12.0, 1.0], [12.3, 1.0], [12.0, 0.6], [20.0, 1.0]]])
    d_sq = np.array([0.0, 0.09, 0.16, 64.0]) + z**2
    expected = cfg.puff_mol_amount / ((2 * np.pi * r_sq) ** 1.5) * np.exp(-d_sq / (2 * r_sq))
    np.testing.assert_allclose(plume.concentration_at(q)[0], expected, rtol=1e-12)
    # The picture grid uses a separable product; it must give the same field.
    xs, ys = np.array([12.0, 12.3]), np.array([0.6, 1.0])
    grid = plume.concentration_grid(xs, ys)
    np.testing.assert_allclose(grid[1], expected[:2], rtol=1e-12)
    np.testing.assert_allclose(grid[0, 0], expected[2], rtol=1e-12)


def test_single_puff_integrates_to_its_content():
    """Integral over the plane through a puff's centre = Q / sqrt(2 pi r^2) (the 3-D Gaussian's marginal)."""
    r_sq = 0.02
    plume = _one_puff(CALM, (20.0, 0.0, 0.0), r_sq)
    h = 0.01
    xs = np.arange(19.0, 21.0, h)
    ys = np.arange(-1.0, 1.0, h)
    total = plume.concentration_grid(xs, ys).sum() * h * h
    np.testing.assert_allclose(total, CALM.puff_mol_amount / np.sqrt(2 * np.pi * r_sq), rtol=1e-6)


def test_per_source_split_sums_to_total():
    cfg = replace(PlumeConfig(sources=((5.0, -3.0), (5.0, 3.0)), release_rate=(10.0, 5.0)), warmup_time=20.0)
    plume = FilamentPlume(cfg, batch_size=2)
    plume.reset(seed=3)
    q = np.stack(np.meshgrid(np.linspace(6, 30, 7), np.linspace(-5, 5, 5)), -1).reshape(1, -1, 2).repeat(2, 0)
    per = plume.concentration_at(q, per_source=True)
    assert per.shape == (2, q.shape[1], 2)
    np.testing.assert_allclose(per.sum(-1), plume.concentration_at(q), rtol=1e-12, atol=0)
    assert (per[..., 0] > 0).any() and (per[..., 1] > 0).any()
    # Source 1 sits at y = 3: its share dominates above the axis.
    upper = q[0, :, 1] > 1
    assert per[:, upper, 1].sum() > per[:, upper, 0].sum()


@pytest.mark.parametrize("direction", [0.0, 0.4, -2.0])
def test_puffs_advect_with_a_uniform_noise_free_wind(direction):
    cfg = replace(
        CALM, wind_direction=direction, wind_speed=0.8, x_min=-40.0, y_min=-40.0, y_max=40.0, sources=((0.0, 0.0),)
    )
    plume = FilamentPlume(cfg)
    plume.reset(seed=1)
    plume.advance(5.0)
    p = plume.puffs
    live = p.alive[0]
    age_steps = np.round((p.r_sq[0, live] - cfg.puff_init_r_sq) / (cfg.puff_spread_rate * cfg.puff_dt)).astype(int)
    assert live.sum() > 20
    # A puff released at the start of step k has moved for (steps since then) * dt at the mean wind.
    travel = age_steps * cfg.puff_dt * cfg.wind_speed
    np.testing.assert_allclose(p.x[0, live], travel * np.cos(direction), atol=1e-9)
    np.testing.assert_allclose(p.y[0, live], travel * np.sin(direction), atol=1e-9)
    # And the wind itself stays exactly uniform.
    np.testing.assert_allclose(plume.wind.grid[0], cfg.wind_speed * np.cos(direction), atol=1e-12)
    np.testing.assert_allclose(plume.wind.grid[1], cfg.wind_speed * np.sin(direction), atol=1e-12)


def test_radius_grows_linearly_with_age():
    cfg = replace(CALM, puff_spread_rate=0.003)
    plume = FilamentPlume(cfg)
    plume.reset(seed=2)
    plume.advance(8.0)
    p = plume.puffs
    live = p.alive[0]
    # With a uniform 1 m/s wind along +x, the age of a puff is its distance from the source / 1 m/s.
    age = p.x[0, live] - cfg.sources[0][0]
    np.testing.assert_allclose(p.r_sq[0, live], cfg.puff_init_r_sq + cfg.puff_spread_rate * age, rtol=1e-9)


def test_release_counts_follow_the_poisson_rate():
    rate, seconds, worlds = 7.0, 30.0, 64
    cfg = replace(CALM, release_rate=rate, wind_speed=0.0, max_puffs=2000)
    plume = FilamentPlume(cfg, batch_size=worlds)
    plume.reset(seed=10)
    counts = []
    for _ in range(round(seconds)):
        before = plume.n_live.copy()
        plume.advance(1.0)
        counts.append(plume.n_live - before)  # no puff leaves: no wind, no noise
    counts = np.array(counts).ravel()
    mean, var, n = counts.mean(), counts.var(ddof=1), counts.size
    # Mean of n Poisson(7) draws: std sqrt(7 / n); the dispersion index var / mean is 1 +- sqrt(2 / n).
    assert abs(mean - rate) < 4 * np.sqrt(rate / n)
    assert abs(var / mean - 1) < 4 * np.sqrt(2 / n)


def test_the_puff_cap_is_respected():
    cfg = replace(CALM, release_rate=50.0, wind_speed=0.0, max_puffs=120)
    plume = FilamentPlume(cfg, batch_size=3)
    plume.reset(seed=0)
    plume.advance(10.0)
    assert (plume.n_live == 120).all()


@pytest.mark.parametrize("integration, expected", [("sqrt_dt", 1.0), ("dt", np.sqrt(0.01))])
def test_corner_noise_has_the_oscillators_stationary_std(integration, expected):
    """Continuous-time std of x'' + 2 z w x' + w^2 x = G w^2 n is G w^2 / sqrt(4 z w^3); Farrell's update
    at step h scales it by sqrt(h)."""
    cfg = PlumeConfig(noise_integration=integration)
    analytic = cfg.noise_gain * cfg.noise_bandwidth**2 / np.sqrt(4 * cfg.noise_damping * cfg.noise_bandwidth**3)
    noise = ColouredNoise(cfg)
    np.testing.assert_allclose(noise.stationary_std, expected * analytic, rtol=0.02)
    # Samples drawn from the stationary state keep that spread after a long run.
    keys = stream_keys(np.arange(512), 1)[:, 0]
    noise.reset(keys)
    out = noise.run(keys, 0, 2000, 2000)[-1]
    assert abs(out.std() / noise.stationary_std - 1) < 0.05


@pytest.mark.parametrize("integration", ["dt", "sqrt_dt"])
def test_wind_keeps_its_mean(integration):
    cfg = replace(PlumeConfig(noise_integration=integration), warmup_time=0.0)
    plume = FilamentPlume(cfg, batch_size=32)
    plume.reset(seed=5)
    centre = np.array([[[20.0, 0.0]]]).repeat(32, 0)
    samples = []
    for _ in range(40):
        plume.advance(5.0)
        samples.append(plume.wind_at(centre)[:, 0])
    samples = np.array(samples)  # (time, world, 2)
    world_means = samples.mean(axis=0)
    sem = world_means.std(axis=0, ddof=1) / np.sqrt(32)
    np.testing.assert_array_less(np.abs(world_means.mean(axis=0) - [1.0, 0.0]), 4 * sem + 1e-3)


@pytest.mark.parametrize("integration", ["dt", "sqrt_dt"])
def test_long_runs_stay_finite(integration):
    plume = FilamentPlume(PlumeConfig(noise_integration=integration), batch_size=4)
    plume.reset(seed=7)
    plume.advance(600.0)
    for arr in (plume.wind.grid, plume.puffs.x, plume.puffs.y, plume.puffs.z, plume.puffs.r_sq):
        assert np.isfinite(arr).all()
    q = np.array([[[10.0, 0.0], [30.0, 2.0]]]).repeat(4, 0)
    assert np.isfinite(plume.concentration_at(q)).all() and np.isfinite(plume.wind_at(q)).all()
    assert (plume.n_live > 0).all()


def test_cutoff_error_is_bounded_and_measured():
    exact_cfg = PlumeConfig()
    plume = FilamentPlume(exact_cfg, batch_size=2)
    plume.reset(seed=11)
    q = np.stack(np.meshgrid(np.linspace(5, 39, 35), np.linspace(-4, 4, 17)), -1).reshape(1, -1, 2).repeat(2, 0)
    exact = plume.concentration_at(q)
    p = plume.puffs
    amp_sum = (exact_cfg.puff_mol_amount / ((2 * np.pi * p.r_sq) ** 1.5) * p.alive).sum(axis=1)  # (B,)
    for cut in (2.0, 3.0, 5.0):
        plume.config = plume.puffs.config = replace(exact_cfg, conc_cutoff=cut)
        approx = plume.concentration_at(q)
        err = exact - approx
        assert (err >= -1e-6 * exact.max()).all()  # only positive terms are dropped
        bound = amp_sum[:, None] * np.exp(-(cut**2) / 2)
        assert (err <= bound + 1e-9 * exact.max()).all()
        rel = np.abs(err).max() / exact.max()
        assert rel < np.exp(-(cut**2) / 2) * 50  # measured: far below the crude bound
        if cut == 2.0:
            assert rel > 0  # the cut-off really drops something


def test_time_mean_matches_the_analytic_gaussian_plume():
    """In a uniform, noise-free wind the filament model's mean concentration is the Gaussian plume."""
    cfg = replace(PlumeConfig(noise_gain=0.0), warmup_time=60.0)
    worlds, samples = 32, 200
    plume = FilamentPlume(cfg, batch_size=worlds)
    plume.reset(seed=100)
    points = np.array([[[15.0, 0.0], [25.0, 0.0], [25.0, 1.0], [35.0, 0.5]]])
    total = np.zeros((worlds, points.shape[1]))
    for _ in range(samples):
        plume.advance(1.0)
        total += plume.concentration_at(points.repeat(worlds, 0))
    per_world = total / samples
    mean = per_world.mean(axis=0)
    sem = per_world.std(axis=0, ddof=1) / np.sqrt(worlds)
    analytic = GaussianPlume(cfg).concentration_at(points)[0]
    # Sampling error (3 sem, ~7 %) plus 2 % for the along-wind diffusion the analytic form neglects;
    # measured: within 1 sem at all four points.
    np.testing.assert_array_less(np.abs(mean - analytic), 3 * sem + 0.02 * analytic)
