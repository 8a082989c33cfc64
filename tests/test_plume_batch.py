"""Reproducibility: same seed -> bit-identical plume; world b of a batch == that seed alone."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from odor_marl.plume import FilamentPlume, PlumeConfig

CONFIGS = {
    "paper": PlumeConfig(),
    "sqrt_dt": PlumeConfig(noise_integration="sqrt_dt"),
    "two_sources_cutoff": PlumeConfig(sources=((5.0, -4.0), (8.0, 4.0)), release_rate=(10.0, 4.0), conc_cutoff=4.0),
}
QUERY = np.array([[10.0, 0.0], [20.0, 0.0], [30.0, 0.0], [20.0, 3.0], [12.0, -4.0]])


def _snapshot(plume: FilamentPlume, world: int) -> dict[str, np.ndarray]:
    """Everything observable about one world: live puffs (in slot order), wind grid, readings."""
    p = plume.puffs
    live = p.alive[world]
    q = np.broadcast_to(QUERY, (plume.batch_size, *QUERY.shape))
    return {
        "x": p.x[world, live],
        "y": p.y[world, live],
        "z": p.z[world, live],
        "r_sq": p.r_sq[world, live],
        "source": p.source[world, live],
        "slots": np.flatnonzero(live),
        "wind": plume.wind.grid[:, world].copy(),
        "conc": plume.concentration_at(q, per_source=True)[world],
        "wind_at": plume.wind_at(q)[world],
    }


def _run(config: PlumeConfig, seed, batch: int, seconds: float = 25.0) -> FilamentPlume:
    plume = FilamentPlume(replace(config, warmup_time=20.0), batch_size=batch)
    plume.reset(seed=seed)
    plume.advance(seconds)
    return plume


@pytest.mark.parametrize("name", list(CONFIGS))
def test_world_of_a_batch_equals_the_same_seed_alone(name):
    cfg = CONFIGS[name]
    batch = _run(cfg, seed=[42, 7, 1234, 5], batch=4)
    for b, seed in enumerate([42, 7, 1234, 5]):
        alone = _run(cfg, seed=seed, batch=1)
        got, want = _snapshot(batch, b), _snapshot(alone, 0)
        for key in want:
            np.testing.assert_array_equal(got[key], want[key], err_msg=f"{name}: world {b}, {key}")


def test_int_seed_gives_consecutive_world_seeds():
    a = _run(CONFIGS["paper"], seed=10, batch=3)
    b = _run(CONFIGS["paper"], seed=[10, 11, 12], batch=3)
    np.testing.assert_array_equal(a.puffs.x, b.puffs.x)


def test_same_seed_is_bit_identical_and_different_seeds_differ():
    a, b, c = (_run(CONFIGS["paper"], seed=s, batch=2) for s in (3, 3, 4))
    for key, value in _snapshot(a, 1).items():
        np.testing.assert_array_equal(value, _snapshot(b, 1)[key])
    assert not np.array_equal(a.wind.grid, c.wind.grid)
    assert not np.array_equal(_snapshot(a, 0)["conc"], _snapshot(c, 0)["conc"])


def test_reset_restarts_the_same_plume():
    plume = _run(CONFIGS["paper"], seed=9, batch=1, seconds=5.0)
    first = _snapshot(plume, 0)
    plume.advance(13.0)
    plume.reset(seed=9)
    plume.advance(5.0)
    for key, value in _snapshot(plume, 0).items():
        np.testing.assert_array_equal(value, first[key])


def test_a_partial_reset_equals_a_fresh_reset_of_those_worlds():
    """Worlds restarted alone (on their own clocks) replay exactly the episodes of a fresh reset with their
    seeds, plume and robots alike, while the other worlds go on undisturbed."""
    from odor_marl import SearchCore, make_config

    cfg = make_config("multi_4x2", sensor_noise=0.1)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (30, 3, 4, 3))
    core = SearchCore(cfg, batch_size=3)
    core.reset(seed=[10, 11, 12])
    for k in range(7):
        core.step(actions[k])
    core.reset(seed=[20], worlds=[1])
    fresh = SearchCore(cfg, batch_size=1)
    fresh.reset(seed=20)
    undisturbed = SearchCore(cfg, batch_size=1)
    undisturbed.reset(seed=12)
    for k in range(7):
        undisturbed.step(actions[k][2:])
    np.testing.assert_array_equal(core.obs[1], fresh.obs[0])
    for k in range(7, 25):
        obs, reward, term, trunc = core.step(actions[k])
        f = fresh.step(actions[k][1:2])
        u = undisturbed.step(actions[k][2:])
        for got, want in ((obs[1], f[0][0]), (reward[1], f[1][0]), (term[1], f[2][0]), (obs[2], u[0][0])):
            np.testing.assert_array_equal(got, want)
    assert core.t.tolist() == [25, 18, 25]
    np.testing.assert_array_equal(core.state()[1], fresh.state()[0])


def test_advancing_some_worlds_leaves_the_others_and_matches_advancing_all():
    """``advance(d, worlds=mask)`` (the compiled path): the listed worlds end as if all had advanced, the others
    stand still; a SearchCore that advances only its running worlds gives the same trials as one that advances
    every world."""
    from odor_marl import make_config
    from odor_marl.evaluation.rollout import rollout
    from odor_marl.plume import compiled
    from odor_marl.world.core import SearchCore

    if not compiled.USE_NUMBA:
        pytest.skip("the numpy path advances every world")
    some, every = FilamentPlume(PlumeConfig(), 3), FilamentPlume(PlumeConfig(), 3)
    some.reset(7), every.reset(7)
    before = _snapshot(some, 1)
    some.advance(2.0, worlds=np.array([True, False, True]))
    every.advance(2.0)
    for w in (0, 2):
        for key, value in _snapshot(some, w).items():
            np.testing.assert_array_equal(value, _snapshot(every, w)[key], err_msg=key)
    for key, value in _snapshot(some, 1).items():
        np.testing.assert_array_equal(value, before[key], err_msg=key)
    assert some.time[1] == 0.0 and (some.time[[0, 2]] == every.time[[0, 2]]).all()

    config = make_config("paper_test", max_steps=60)
    outcomes = []
    for masked in (True, False):
        core = SearchCore(config, batch_size=6)
        core._advance_some = masked
        rng = np.random.default_rng(0)
        steps = list(rollout(core, lambda obs, sensed, g=rng: g.uniform(-1, 1, (6, 1, 3)), np.arange(6)))
        outcomes.append((core.status.copy(), core.steps.copy(), core.path.copy(), [s.obs for s in steps]))
    assert len(outcomes[0][3]) > min(outcomes[0][1].ravel()) + 1  # some worlds finished before others
    for a, b in zip(*outcomes, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
