"""``SearchConfig.source_region``: a source drawn per episode, the plume moved with it.

Known answers: the grown plume domain of the paper's area by hand; the drawn sources inside the region, uniform,
one per world and repeatable; starts that do not depend on the region; and, on the analytic Gaussian plume (a
function of the offset from its source), a world whose source was drawn at s reads, moves and finds exactly as a
fixed-source world with its source at s."""

from __future__ import annotations

import numpy as np
import pytest

from odor_marl import SearchCore, make_config
from odor_marl.plume import compiled
from odor_marl.world.belief import Belief
from odor_marl.world.core import FOUND
from odor_marl.world.sources import source_offsets

REGION = (5.0, 12.0, -4.0, 4.0)  # x_lo, x_hi, y_lo, y_hi (m) in the paper's 40 m x 20 m area, source at (5, 0)


def test_without_a_region_nothing_changes():
    config = make_config("paper")
    np.testing.assert_array_equal(source_offsets(config, [0, 5]), np.zeros((2, 2)))
    assert config.source_region is None and config.plume_domain is config.plume
    assert "source_region" not in config.to_dict()  # a v0 config's stored form and digests stay as they were
    assert config.source_boxes == ((5.0, 5.0, 0.0, 0.0),)


def test_plume_domain_grows_by_whole_cells_to_cover_every_offset():
    config = make_config("paper", source_region=REGION)
    d = config.plume_domain
    # offsets d in x [0, 7], y [-4, 4]; the area read at r - d needs x in [0 - 7, 40 - 0], y in [-10 - 4, 10 + 4];
    # cells of 2 m (21 x 11 nodes over 40 x 20 m): 4 cells below x (-8 m), 2 on each side of y (-14, 14)
    assert (d.x_min, d.x_max, d.y_min, d.y_max) == (-8.0, 40.0, -14.0, 14.0)
    assert d.wind_grid == (25, 15) and d.grid_spacing == config.plume.grid_spacing
    assert d.sources == config.plume.sources and d.wind_dt_limit == config.plume.wind_dt_limit
    assert config.source_boxes == (REGION,)
    assert make_config(config.to_dict()) == config  # the region survives the stored form


@pytest.mark.parametrize(("field", "message"), [
    ({"source_region": (5.0, 12.0, -4.0)}, "source_region must be"),
    ({"source_region": (12.0, 5.0, -4.0, 4.0)}, "source_region (x)[1]"),
    ({"source_region": (5.0, 12.0, -4.0, 11.0)}, "source_region (y)[1]"),
    ({"source_region": (5.0, 26.0, -4.0, 4.0)}, "robots could start at the source"),
])  # fmt: skip
def test_bad_regions_are_refused_by_name(field, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        make_config("paper", **field)


def test_a_second_source_keeps_its_offset_and_must_stay_inside():
    config = make_config("multi_4x2", source_region=(5.0, 10.0, -6.0, -2.0))  # sources (5, -4) and (5, 4)
    assert config.source_boxes == ((5.0, 10.0, -6.0, -2.0), (5.0, 10.0, 2.0, 6.0))
    with pytest.raises(ValueError, match="puts source 1 outside the area"):
        make_config("multi_4x2", source_region=(5.0, 10.0, -6.0, 3.0))


def _gaussian(**fields) -> dict:
    return {"model": "gaussian", "action_model": "direct", "start_heading": None, **fields}


def test_drawn_sources_are_uniform_in_the_region_one_per_world_and_repeatable():
    config = make_config("paper", source_region=REGION, **_gaussian())
    core = SearchCore(config, batch_size=4000)
    core.reset(seed=7)
    s = core.source_pos[:, 0]
    assert ((s >= [5.0, -4.0]) & (s <= [12.0, 4.0])).all()
    np.testing.assert_allclose(s.mean(0), [8.5, 0.0], atol=0.15)  # 3.5 sigma of the mean: sd 2.02 and 2.31 m
    np.testing.assert_allclose(s.std(0), [7 / 12**0.5, 8 / 12**0.5], rtol=0.05)
    assert np.corrcoef(s.T)[0, 1] == pytest.approx(0.0, abs=0.06)
    np.testing.assert_array_equal(core.offset, s - [5.0, 0.0])
    np.testing.assert_array_equal(source_offsets(config, 7 + np.arange(4000)), core.offset)  # without a core
    first = s.copy()
    core.reset(seed=[7 + 3], worlds=[3])  # world 3 of a batch seeded 7 has seed 10
    np.testing.assert_array_equal(core.source_pos[:, 0], first)  # a world restarted alone draws its own again
    core.reset(seed=8)
    np.testing.assert_array_equal(core.source_pos[:-1, 0], first[1:])  # each world's seed sets its source alone
    assert not np.isin(core.source_pos[-1, 0, 0], first[:, 0])
    fixed = SearchCore(make_config("paper", **_gaussian()), batch_size=4000)
    fixed.reset(seed=8)
    np.testing.assert_array_equal(fixed.pos, core.pos)  # the region's numbers come after the starts'
    np.testing.assert_array_equal(fixed.heading, core.heading)


@pytest.mark.parametrize("use_numba", [True, False])
def test_a_drawn_source_world_is_the_fixed_world_with_its_source_there(monkeypatch, use_numba):
    """The Gaussian plume depends on the offset from its source alone, so world b (source drawn at s_b) and a
    fixed-source world with its source at s_b, the same seed and actions, read the same to rounding, and reach
    and leave at the same steps."""
    monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
    fields = _gaussian(start_x=(15.0, 20.0), start_y=(-5.0, 5.0), max_steps=40, centre_rel_diff_scale=10.0,
                       action_model="wind")  # fmt: skip
    region = SearchCore(make_config("paper", source_region=REGION, **fields), batch_size=6)
    region.reset(seed=11)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, 6, 1, 2))
    actions[..., 0] *= 0.05  # within 9 degrees of upwind, so the robots that start level with their source reach it
    actions[..., 1] = 0.5 + 0.5 * np.abs(actions[..., 1])
    for b in range(6):
        fixed = SearchCore(make_config("paper", sources=(tuple(region.source_pos[b, 0]),), **fields), batch_size=1)
        fixed.reset(seed=11 + b)
        if b == 0:
            region_run = [region.reading.copy()]
            for a in actions:
                region.step(a)
                region_run.append((region.reading.copy(), region.status.copy(), region.pos.copy()))
        np.testing.assert_allclose(fixed.reading[0], region_run[0][b], rtol=1e-9, atol=1e-12)
        for t, a in enumerate(actions):
            fixed.step(a[b : b + 1])
            reading, status, pos = region_run[t + 1]
            np.testing.assert_allclose(fixed.reading[0], reading[b], rtol=1e-9, atol=1e-12)
            np.testing.assert_array_equal(fixed.status[0], status[b])
            np.testing.assert_array_equal(fixed.pos[0], pos[b])
    assert (region.status == FOUND).any() and (region.status != FOUND).any()  # some found their source, some not


def test_numpy_and_compiled_steps_agree_bit_for_bit_with_a_region(monkeypatch):
    config = make_config("search_lateral_v0", source_region=(5.0, 9.0, -6.0, 6.0))
    runs = []
    for use_numba in (True, False):
        monkeypatch.setattr(compiled, "USE_NUMBA", use_numba)
        core = SearchCore(config, batch_size=3)
        core.reset(seed=3)
        rng = np.random.default_rng(1)
        out = []
        for _ in range(15):
            out.append(core.step(rng.uniform(-1, 1, (3, config.n_robots, config.action_size))))
        runs.append((out, core.pos.copy(), core.source_pos.copy()))
    (a, pos_a, src_a), (b, pos_b, src_b) = runs
    np.testing.assert_array_equal(pos_a, pos_b)
    np.testing.assert_array_equal(src_a, src_b)
    for x, y in zip(a, b, strict=True):
        for u, v in zip(x, y, strict=True):
            np.testing.assert_array_equal(u, v)


def test_the_belief_starts_on_the_region():
    from odor_marl.world.detection import stored_detection_map

    config = make_config("search_lateral_v0")
    p = config.plume
    area, detection = (p.x_min, p.x_max, p.y_min, p.y_max), stored_detection_map(config)
    flat = Belief(detection, area, 0.1)
    flat.reset(2, 1)
    np.testing.assert_array_equal(flat.p, 1.0 / flat.p[0, 0].size)
    prior = Belief(detection, area, 0.1, cell=1.0, region=(5.0, 8.0, -2.0, 2.0))
    prior.reset(2, 1)
    inside = prior.p[0, 0] > 0
    xs, ys = prior.xs[inside.any(1)], prior.ys[inside.any(0)]
    # cells of 1 m that meet x in [5, 8], y in [-2, 2]: centres x 4.5 ... 8.5, y -2.5 ... 2.5 (edges touching count)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (4.5, 8.5, -2.5, 2.5)
    assert inside.sum() == 5 * 6 and prior.p[0, 0][inside] == pytest.approx(1 / 30)
    prior.p[1] = 0.0
    prior.restart(np.array([1]))
    np.testing.assert_array_equal(prior.p[1], prior.p[0])
