"""Known answers for the world: the Eq. 14 reward on the analytic Gaussian plume, the Levy draws' laws and
independence over many steps, and the wind PDE (diffusion rate, advection speed, interpolation) against
closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odor_marl import SearchCore, make_config
from odor_marl.plume.config import PlumeConfig
from odor_marl.plume.filament import world_seeds
from odor_marl.plume.puffs import PuffSet
from odor_marl.plume.rng import stream_keys, uniform
from odor_marl.plume.wind import WindField
from odor_marl.world.actions import levy_action, wrap_angle

# ------------------------------------------------------------------------------------------ Eq. 14 reward

WIND_DIR = 0.2  # rad: the wind blows towards +x rotated by 0.2, so theta_u = 0.2 - pi
HEADING = 2.0  # rad: kept by alpha = 1 (no turn noise), beta = 0 (no upwind bias)


def _hand_reading(pos: np.ndarray) -> float:
    """The Gaussian plume by hand (PlumeConfig defaults: 10 puffs/s of Q = 8.3e8 from (5, 0), U = 1 m/s,
    vertical dispersion; here centre_rel_diff_scale = 10 m/s at 0.01 s, so sigma^2 = 0.001 + (0.001 + 10^2 *
    0.01) tau: sigma = 4.5 m at 20 m), times the sensor scale 1e-9."""
    along = np.array([math.cos(WIND_DIR), math.sin(WIND_DIR)])
    rel = pos - np.array([5.0, 0.0])
    s, n = rel @ along, rel @ np.array([-along[1], along[0]])
    var = 0.001 + (0.001 + 100.0 * 0.01) * s / 1.0
    return 10 * 8.3e8 / (2 * math.pi * 1.0 * var) * math.exp(-(n**2) / (2 * var)) * 1e-9


def _reward_world(reward: str) -> SearchCore:
    start = np.array([5.0, 0.0]) + 20.0 * np.array([math.cos(WIND_DIR), math.sin(WIND_DIR)])  # on the plume axis
    cfg = make_config("paper", model="gaussian", wind_direction=WIND_DIR, start_x=(start[0],) * 2,
                      start_y=(start[1],) * 2, start_heading=HEADING, reward_c0=0.05, step_penalty=-0.5,
                      reward=reward, centre_rel_diff_scale=10.0)  # fmt: skip
    core = SearchCore(cfg)
    core.reset(seed=3)
    return core


@pytest.mark.parametrize("reward", ["paper", "authors"])
def test_step_reward_is_eq_14_on_the_gaussian_plume(reward):
    """Over three steps, reward = -0.5 + C / 0.05 * cos(theta_u - theta_a) (times the step length for "authors"),
    with C the hand-computed reading at the new position, theta_a = 2 rad, theta_u = 0.2 - pi."""
    core = _reward_world(reward)
    action = levy_action(3.0, 1.0, 0.0)[None, None]  # mu = 3: steps of 0.5-1 m
    cosine = math.cos((WIND_DIR - math.pi) - HEADING)  # cos(-4.94) = 0.227
    for _ in range(3):
        before, path = core.pos[0, 0].copy(), core.path[0, 0]
        _, r, terminated, truncated = core.step(action)
        assert not terminated[0, 0] and not truncated[0, 0]
        length = core.path[0, 0] - path
        assert core.heading[0, 0] == pytest.approx(HEADING, abs=1e-12)
        np.testing.assert_allclose(core.pos[0, 0], before + length * np.array([math.cos(HEADING), math.sin(HEADING)]))
        c = _hand_reading(core.pos[0, 0])
        assert c > 0.03 and core.reading[0, 0] == pytest.approx(c, rel=1e-9)
        gain = c / 0.05 * cosine * (length if reward == "authors" else 1.0)
        assert r[0, 0] == pytest.approx(-0.5 + gain, rel=1e-9)
        assert abs(gain - c / 0.05 * (length if reward == "authors" else 1.0)) > 0.1  # the cosine matters here


def test_authors_reward_scales_the_shaping_term_by_the_step_length():
    """Same worlds, same draws: (r_authors - step_penalty) = (r_paper - step_penalty) * step length, and the
    step lengths are not 1 (mu = 3 gives 0.5-1 m), so the two differ."""
    paper, authors = _reward_world("paper"), _reward_world("authors")
    action = levy_action(3.0, 1.0, 0.0)[None, None]
    lengths = []
    for _ in range(3):
        path = paper.path[0, 0]
        _, rp, _, _ = paper.step(action)
        _, ra, _, _ = authors.step(action)
        lengths.append(paper.path[0, 0] - path)
        assert ra[0, 0] + 0.5 == pytest.approx((rp[0, 0] + 0.5) * lengths[-1], rel=1e-9)
    assert min(lengths) >= 0.5 - 1e-9 and max(lengths) <= 1.0 + 1e-9 and min(lengths) < 0.9


# ----------------------------------------------------------------------------------------- Levy draws

ALPHA, MU, B, N, T = 0.5, 2.0, 8, 40, 40


def _levy_run():
    """B x N robots taking T Levy steps with alpha = 0.5, beta = 0, mu = 2 in a 1 km box (no one leaves);
    returns the turn angles, step lengths (T, B, N), the world seeds and the robots' headings."""
    cfg = make_config("paper", model="gaussian", x_min=-500.0, x_max=500.0, y_min=-500.0, y_max=500.0,
                      start_x=(100.0, 110.0), start_y=(-5.0, 5.0), start_heading=None, n_robots=N, max_steps=T,
                      end_when_all_found=False)  # fmt: skip
    core = SearchCore(cfg, batch_size=B)
    core.reset(seed=11)
    action = np.broadcast_to(levy_action(MU, ALPHA, 0.0), (B, N, 3))
    turns, lengths = [], []
    for _ in range(T):
        heading, path = core.heading.copy(), core.path.copy()
        core.step(action)
        turns.append(wrap_angle(core.heading - heading))
        lengths.append(core.path - path)
    assert (core.status == 3).all()  # every robot ran all T steps (truncated)
    return np.array(turns), np.array(lengths), world_seeds(11, B) + cfg.seed_offset


@pytest.fixture(scope="module")
def levy():
    turns, lengths, seeds = _levy_run()
    c = (1 - ALPHA) / (1 + ALPHA)
    u_turn = 0.5 + np.arctan(np.tan(turns / 2) / c) / np.pi  # inverts T = 2 atan(c tan(pi (u - 0.5)))
    return {"turns": turns, "lengths": lengths, "seeds": seeds, "u_turn": u_turn}


def test_levy_turns_pooled_over_steps_are_wrapped_cauchy(levy):
    """Wrapped Cauchy with concentration alpha: E cos T = alpha, E cos 2T = alpha^2, E sin T = 0, both over
    all steps and over the later half alone."""
    for turns in (levy["turns"], levy["turns"][T // 2 :]):
        n = turns.size
        assert np.cos(turns).mean() == pytest.approx(ALPHA, abs=5 * 0.62 / math.sqrt(n))
        assert np.cos(2 * turns).mean() == pytest.approx(ALPHA**2, abs=5 * 0.72 / math.sqrt(n))
        assert abs(np.sin(turns).mean()) < 5 * 0.62 / math.sqrt(n)


def test_levy_steps_pooled_over_steps_are_capped_pareto(levy):
    """L = 0.5 rnd^(1 / (1 - mu)) capped at 1 m; mu = 2: P(L = 1) = 2^(1 - mu) = 1/2, P(L <= l) = 1 - 1/(2l) for
    0.5 <= l < 1, E L = 0.5 + 0.5 ln 2."""
    L = levy["lengths"].ravel()
    se = 5 * 0.5 / math.sqrt(L.size)
    assert L.min() >= 0.5 - 1e-9 and L.max() <= 1.0 + 1e-9  # (lengths from differences of path sums)
    assert np.mean(L >= 1.0 - 1e-9) == pytest.approx(0.5, abs=se)
    for ell in (0.6, 0.7, 0.8, 0.9):
        assert np.mean(L <= ell) == pytest.approx(1 - 1 / (2 * ell), abs=se)
    assert L.mean() == pytest.approx(0.5 + 0.5 * math.log(2), abs=5 * 0.19 / math.sqrt(L.size))


def test_levy_uniforms_are_independent_over_time_and_robots(levy):
    """The turn uniforms recovered from the headings: uniform on (0, 1), lag-1 correlation ~ 0 within each
    robot, no two successive draws equal, and neighbouring robots' draws at the same step differ."""
    u = levy["u_turn"]
    assert u.mean() == pytest.approx(0.5, abs=0.01) and np.mean(u < 0.25) == pytest.approx(0.25, abs=0.02)
    lag = np.corrcoef(u[:-1].ravel(), u[1:].ravel())[0, 1]
    assert abs(lag) < 5 / math.sqrt(u[1:].size)
    assert np.mean(np.isclose(u[:-1], u[1:], rtol=0, atol=1e-9)) == 0.0
    assert np.mean(np.isclose(u[:, :, :-1], u[:, :, 1:], rtol=0, atol=1e-9)) == 0.0
    assert np.mean(np.isclose(u[:, :-1], u[:, 1:], rtol=0, atol=1e-9)) == 0.0  # worlds differ too
    # the step's two uniforms are independent: uncapped lengths give rnd = 0.5 / L exactly
    L = levy["lengths"]
    free = L < 1.0 - 1e-9
    u_step = 0.5 / L[free]
    assert abs(np.corrcoef(u[free], u_step)[0, 1]) < 5 / math.sqrt(free.sum())


def test_levy_uniforms_are_not_the_plume_streams(levy):
    """The robots' Levy draws are independent of the plume's streams 0-2 (the keys ``FilamentPlume.reset``
    derives from the same world seeds): at the robots' counters none is equal and none correlates."""
    u = levy["u_turn"]  # (T, B, N)
    counters = ((np.arange(T)[:, None] * N + np.arange(N)[None]) * 2).astype(np.uint64)  # (T, N): first of 2
    plume = stream_keys(levy["seeds"], 3)  # (B, 3)
    for j in range(3):
        for offset in (0, 1):
            v = uniform(plume[None, :, j, None], counters[:, None, :] + np.uint64(offset))  # (T, B, N)
            assert np.mean(np.isclose(u, v, rtol=0, atol=1e-9)) < 0.01
            assert abs(np.corrcoef(u.ravel(), v.ravel())[0, 1]) < 5 / math.sqrt(u.size)


# ---------------------------------------------------------------------------------------------- the wind


def _wind(**fields) -> tuple[WindField, np.ndarray, np.ndarray]:
    """A noise-free wind field of 2 worlds and the node coordinates (ghost ring included), (n_x + 2, n_y + 2)."""
    cfg = PlumeConfig(noise_gain=0.0, **fields)
    wind = WindField(cfg)
    wind.reset(np.array([1, 2], dtype=np.uint64))
    nx, ny = cfg.wind_grid
    dx, dy = cfg.grid_spacing
    xs = cfg.x_min + (np.arange(nx + 2) - 1) * dx
    ys = cfg.y_min + (np.arange(ny + 2) - 1) * dy
    x, y = np.meshgrid(xs, ys, indexing="ij")
    return wind, x, y


def test_wind_mode_decays_at_the_diffusion_rate():
    """With no mean wind, u = A sin(pi i / (n_x + 1)) sin(pi j / (n_y + 1)) (zero on the ghost ring) decays as
    exp(-k/2 (kx^2 + ky^2) t) (kx = pi / ((n_x + 1) dx)); exactly as the Euler factor (1 - dt lambda)^n with the
    discrete rate lambda; advection is O(A^2)."""
    wind, _, _ = _wind(wind_speed=0.0)
    cfg = wind.config
    nx, ny = cfg.wind_grid
    dx, dy = cfg.grid_spacing
    (kx, ky), dt = cfg.wind_diffusivity, cfg.wind_dt
    i, j = np.arange(nx + 2)[:, None], np.arange(ny + 2)[None]
    mode = np.sin(np.pi * i / (nx + 1)) * np.sin(np.pi * j / (ny + 1))
    amp = 1e-4
    wind.grid[0] = amp * mode
    wind.grid[1] = -2 * amp * mode
    n = 40
    wind.advance(n)
    wx, wy = np.pi / ((nx + 1) * dx), np.pi / ((ny + 1) * dy)
    analytic = math.exp(-(kx / 2 * wx**2 + ky / 2 * wy**2) * n * dt)  # 0.6410 for the defaults
    lam = kx / 2 * 4 / dx**2 * math.sin(wx * dx / 2) ** 2 + ky / 2 * 4 / dy**2 * math.sin(wy * dy / 2) ** 2
    euler = (1 - dt * lam) ** n
    inner = (slice(1, -1), slice(1, -1))
    for component, a in ((0, amp), (1, -2 * amp)):
        ratio = wind.grid[component][(slice(None), *inner)] / (a * mode[inner])
        np.testing.assert_allclose(ratio, analytic, rtol=2e-3)
        np.testing.assert_allclose(ratio, euler, rtol=1e-4)


def test_uniform_wind_is_preserved_exactly():
    """A uniform mean wind (the reset state, ring included) is a steady solution: unchanged to the last bit."""
    wind, _, _ = _wind(wind_speed=2.0, wind_direction=0.4)
    wind.advance(30)
    want = 2.0 * np.array([math.cos(0.4), math.sin(0.4)])
    assert np.array_equal(wind.grid, np.broadcast_to(want[:, None, None, None], wind.grid.shape))


def test_perturbation_is_advected_downwind_at_the_mean_speed():
    """A small bump in v on a uniform wind U = 1 m/s along +x: mass is conserved and its x-centroid moves by
    exactly U t (5 m in 5 s; the centred scheme moves the first moment by U dt per step), u stays U."""
    wind, x, y = _wind(wind_speed=1.0, wind_diffusivity=(1.0, 1.0))
    bump = 1e-3 * np.exp(-((x - 12.0) ** 2 + y**2) / (2 * 2.0**2))
    bump[[0, -1], :] = bump[:, [0, -1]] = 0.0
    wind.grid[1] = bump

    def centroid():
        v = wind.grid[1]
        return (v * x).sum(axis=(1, 2)) / v.sum(axis=(1, 2)), v.sum(axis=(1, 2))

    c0, m0 = centroid()
    wind.advance(round(5.0 / wind.config.wind_dt))
    c1, m1 = centroid()
    np.testing.assert_allclose(c0, 12.0, atol=1e-6)
    np.testing.assert_allclose(c1 - c0, 5.0, atol=2e-3)
    np.testing.assert_allclose(m1, m0, rtol=2e-3)
    np.testing.assert_allclose(wind.grid[0], 1.0, rtol=0, atol=1e-12)


def test_velocity_at_is_interpolating_on_the_nodes():
    """Bicubic convolution returns the node values on every node, ghost ring included; at a cell's midpoint
    in x (on a node row in y) the Keys a = -0.75 weights are (-3, 19, 19, -3) / 32."""
    wind, x, y = _wind()
    rng = np.random.default_rng(0)
    wind.grid[:] = rng.normal(size=wind.grid.shape)
    got = wind.velocity_at(np.broadcast_to(x.ravel(), (2, x.size)), np.broadcast_to(y.ravel(), (2, y.size)))
    want = np.moveaxis(wind.grid.reshape(2, 2, -1), 0, -1)  # (B, n, 2)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)
    i, j = 6, 4  # midpoint between nodes i and i + 1 of row j
    xm = 0.5 * (x[i, j] + x[i + 1, j])
    mid = wind.velocity_at(np.full((2, 1), xm), np.full((2, 1), y[i, j]))[:, 0]  # (B, 2)
    g = wind.grid[:, :, i - 1 : i + 3, j]  # (2, B, 4)
    keys = (g @ np.array([-3.0, 19.0, 19.0, -3.0]) / 32).T  # (B, 2)
    np.testing.assert_allclose(mid, keys, rtol=0, atol=1e-10)


# ------------------------------------------------------------------ the wind's reset state and its lookup


def test_reset_draws_the_corner_noise_from_its_stationary_covariance():
    """20,000 worlds x 8 corners: the sample covariance of (x, x') matches P = M P M^T + g g^T (the
    Cholesky factor applied as lower-triangular: x = l00 z0, x' = l10 z0 + l11 z1)."""
    config = PlumeConfig()
    field = WindField(config)
    field.reset(stream_keys(np.arange(20_000), 3)[:, 0])
    state = field.noise.state.reshape(-1, 2)
    want = config.noise_recursion()[2]
    got = np.cov(state.T)
    np.testing.assert_allclose(got, want, rtol=0.03, atol=0.03 * np.sqrt(want[0, 0] * want[1, 1]))
    assert abs(np.corrcoef(state.T)[0, 1] - want[0, 1] / np.sqrt(want[0, 0] * want[1, 1])) < 0.02


def test_the_ghost_ring_at_reset_and_after_one_step_is_linear_between_the_corners():
    """After reset, each ghost edge runs linearly from its corner to the next (fraction i / (n - 1)), the
    corners being the mean wind plus the noise outputs x; one wind step moves the grid."""
    config = PlumeConfig(wind_speed=1.3, wind_direction=0.4)
    field = WindField(config)
    field.reset(stream_keys(np.arange(3), 3)[:, 0])
    nx, ny = field.grid.shape[2], field.grid.shape[3]
    corners = field.noise.state[..., 0].reshape(3, 2, 4) + field.mean[None, :, None]  # tl, tr, bl, br
    tl, tr, bl, br = (corners[..., j].T[..., None] for j in range(4))  # (2, B, 1)
    fx, fy = np.arange(nx) / (nx - 1), np.arange(ny) / (ny - 1)
    np.testing.assert_allclose(field.grid[:, :, 1:-1, 0], (tl + (tr - tl) * fx)[:, :, 1:-1], rtol=1e-14)
    np.testing.assert_allclose(field.grid[:, :, 1:-1, -1], (bl + (br - bl) * fx)[:, :, 1:-1], rtol=1e-14)
    np.testing.assert_allclose(field.grid[:, :, 0, :], tl + (bl - tl) * fy, rtol=1e-14)
    np.testing.assert_allclose(field.grid[:, :, -1, :], tr + (br - tr) * fy, rtol=1e-14)
    before = field.grid.copy()
    field.advance(1)
    assert not np.array_equal(field.grid, before)


def test_the_corner_noise_returns_no_outputs_for_fewer_steps_than_one_interval():
    field = WindField(PlumeConfig())
    field.reset(stream_keys(np.arange(2), 3)[:, 0])
    out = field.noise.run(field.key, 0, 3, 5)
    assert out.shape == (0, 2, 8)


@pytest.mark.parametrize("area", [{}, {"x_min": -3.0, "x_max": 41.0, "y_min": -7.0, "y_max": 12.0}])
def test_the_lookup_takes_the_edge_value_beyond_the_ghost_ring_on_every_side(area: dict, monkeypatch):
    """Half a cell and far beyond each corner of the ghost ring (so beyond both of its sides), both lookups
    return the corner node's value exactly (the coordinates are clipped, so no stencil weights remain); also
    in an area that does not start at 0."""
    from odor_marl.plume import compiled

    config = PlumeConfig(**area)
    field = WindField(config)
    field.reset(stream_keys(np.arange(2), 3)[:, 0])
    field.grid += np.random.default_rng(5).normal(size=field.grid.shape)
    lo_x, hi_x = config.x_min - field.dx, config.x_max + field.dx
    lo_y, hi_y = config.y_min - field.dy, config.y_max + field.dy
    points, nodes = [], []
    for beyond in (0.5, 7.0):  # half a cell and far beyond each corner of the ghost ring
        bx, by = beyond * field.dx, beyond * field.dy
        points += [(lo_x - bx, lo_y - by), (hi_x + bx, lo_y - by), (lo_x - bx, hi_y + by), (hi_x + bx, hi_y + by)]
        nodes += [(0, 0), (-1, 0), (0, -1), (-1, -1)]
    p = np.broadcast_to(np.array(points), (2, len(points), 2))
    want = np.stack([field.grid[:, :, i, j].T for i, j in nodes], axis=1)  # (B, n, 2)
    for use_numba in (True, False):
        monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
        np.testing.assert_array_equal(field.velocity_at(p[..., 0], p[..., 1]), want)


# ------------------------------------------------------------- the puff set's numpy path on hand-made puffs


def _puffs(**overrides) -> PuffSet:
    puffs = PuffSet(PlumeConfig(sources=((5.0, 0.0), (5.0, 6.0)), release_rate=(10.0, 6.0), **overrides))
    puffs.resize(2)
    return puffs


@pytest.mark.parametrize("use_numba", [True, False])
def test_one_puff_gives_the_gaussian_and_an_empty_set_gives_zeros(use_numba: bool, monkeypatch):
    """One puff (r^2 = 0.04, at (10, 1, 0.1), source 1) in world 0, none in world 1: the reading at (10.3, 0.8)
    is Q / ((2 pi)^1.5 r^3) exp(-d^2 / (2 r^2)); per source it sits in column 1; summed by default."""
    from odor_marl.plume import compiled

    monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
    puffs = _puffs()
    q = np.array([[10.3], [10.3]]), np.array([[0.8], [0.8]])
    assert puffs.concentration_at(*q).shape == (2, 1) and not puffs.concentration_at(*q).any()
    assert puffs.concentration_at(*q, per_source=True).shape == (2, 1, 2)
    puffs.x[0, 0], puffs.y[0, 0], puffs.z[0, 0], puffs.r_sq[0, 0], puffs.source[0, 0] = 10.0, 1.0, 0.1, 0.04, 1.0
    puffs.x[0, 1:5], puffs.y[0, 1:5] = 10.3, 0.8  # stale slots past n_live, on the query point, add nothing
    puffs.n_live[:] = [1, 0]
    d_sq = 0.3**2 + 0.2**2 + 0.1**2
    want = 8.3e8 / ((2 * np.pi) ** 1.5 * 0.04**1.5) * np.exp(-d_sq / 0.08)
    got = puffs.concentration_at(*q)
    assert got.shape == (2, 1) and got[0, 0] == pytest.approx(want, rel=1e-12) and got[1, 0] == 0.0
    per = puffs.concentration_at(*q, per_source=True)
    assert per[0, 0, 1] == pytest.approx(want, rel=1e-12) and per[0, 0, 0] == 0.0 and not per[1].any()
    grid = puffs.concentration_grid(0, np.array([10.3, 11.0]), np.array([0.8]))
    np.testing.assert_allclose(grid[0, 0], want, rtol=1e-12)


def test_a_single_puff_moves_with_the_wind_and_leaves_at_the_edge():
    """No centre-relative noise, wind (2, -1) m/s: a lone puff moves by wind x dt and grows by spread x dt; the
    numpy transport drops it once it is past x_max, keeping the others in order."""
    puffs = _puffs(centre_rel_diff_scale=0.0, vertical_dispersion=False)
    puffs.x[0, 0], puffs.y[0, 0], puffs.r_sq[0, 0] = 20.0, 0.0, 0.001
    puffs.n_live[:] = [1, 0]
    wind = lambda x, y: np.broadcast_to(np.array([2.0, -1.0]), (*x.shape, 2))  # noqa: E731
    keys, step = np.arange(2, dtype=np.uint64), np.zeros(2, dtype=np.int64)
    puffs.transport(keys, step, 0.5, wind)
    assert (puffs.x[0, 0], puffs.y[0, 0]) == (21.0, -0.5) and puffs.r_sq[0, 0] == pytest.approx(0.001 + 0.0005)
    puffs.x[0, :3], puffs.y[0, :3] = [39.5, 10.0, 30.0], [0.0, 0.0, 1.0]
    puffs.n_live[:] = [3, 0]
    puffs.transport(keys, step + 1, 0.5, wind)
    assert puffs.n_live.tolist() == [2, 0] and puffs.x[0, :2].tolist() == [11.0, 31.0]


def test_a_copy_of_a_puff_set_keeps_its_views_on_its_own_block():
    """deepcopy / pickle keep only the block: the copy's x, y, ... are views of the copy's data, and changing
    the copy leaves the original alone."""
    import copy
    import pickle

    puffs = _puffs()
    puffs.x[0, 0] = 3.0
    for twin in (copy.deepcopy(puffs), pickle.loads(pickle.dumps(puffs))):
        assert "x" not in puffs.__getstate__() and "data" in puffs.__getstate__()
        twin.x[0, 0] = 7.0
        assert twin.data[0, 0, 0] == 7.0 and puffs.x[0, 0] == 3.0 and twin.source is not puffs.source


def test_reset_state_is_the_lower_cholesky_factor_times_its_normals():
    """The initial (x, x') of each corner is L z, L the lower Cholesky factor of the stationary covariance and
    z the 16 normals of counters 0-15 of the world's wind stream (pairs per corner), exactly."""
    from scipy.linalg import cholesky

    from odor_marl.plume.rng import normal

    config = PlumeConfig()
    field = WindField(config)
    keys = stream_keys(np.arange(3), 3)[:, 0]
    field.reset(keys)
    lower = cholesky(config.noise_recursion()[2], lower=True)
    z = normal(keys[:, None], np.arange(16, dtype=np.uint64)).reshape(3, 8, 2)
    want = np.stack([lower[0, 0] * z[..., 0], lower[1, 0] * z[..., 0] + lower[1, 1] * z[..., 1]], axis=-1)
    assert lower[1, 0] != 0.0 and np.array_equal(field.noise.state, want)
