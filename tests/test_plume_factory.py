"""The plume a config names: built-in models, a registered user model and a class path, through the env."""

from __future__ import annotations

import numpy as np
import pytest

from odor_marl import parallel_env
from odor_marl.evaluation.monte_carlo import record_plume
from odor_marl.plume import (
    FilamentPlume,
    GaussianPlume,
    PlumeConfig,
    RecordedPlume,
    allow_imports,
    make_plume,
    register_plume,  # fmt: skip
)
from odor_marl.world.config import make_config


class RampPlume:
    """A user's plume: wind 2 m/s towards -y, concentration 1e9 * x (model units) everywhere."""

    def __init__(self, config: PlumeConfig, batch_size: int) -> None:
        self.config, self.batch_size = config, batch_size
        self.sensor_scale = config.sensor_scale
        self.resets = 0

    n_sources = property(lambda self: self.config.n_sources)
    source_positions = property(lambda self: np.array(self.config.sources, float))

    def reset(self, seed) -> None:
        self.resets += 1

    def advance(self, duration: float) -> None:
        pass

    def wind_at(self, points: np.ndarray) -> np.ndarray:
        return np.broadcast_to([0.0, -2.0], points.shape).copy()

    def concentration_at(self, points: np.ndarray, per_source: bool = False) -> np.ndarray:
        return 1e9 * points[..., 0]


def test_the_config_names_the_plume_model():
    assert isinstance(make_plume(PlumeConfig(), 2), FilamentPlume)
    assert isinstance(make_plume(PlumeConfig(model="gaussian"), 2), GaussianPlume)
    assert isinstance(make_plume(PlumeConfig(model="recorded"), 2, 3, 1.0), RecordedPlume)
    with pytest.raises(ValueError, match="plume model"):
        make_config("paper", model="nonsense")


def test_a_class_path_is_imported_only_on_request():
    path = "odor_marl.plume.gaussian:GaussianPlume"
    with pytest.raises(ValueError, match="would run its code; allow it with --allow-import"):
        make_config("paper", model="os:system")
    with pytest.raises(ValueError, match="would run its code"):
        make_plume(PlumeConfig(model=path), 1)
    allow_imports()
    try:
        assert isinstance(make_plume(PlumeConfig(model=path), 1), GaussianPlume)
        with pytest.raises(ValueError, match="cannot import"):
            make_config("paper", model="no_such_module:Plume")
        with pytest.raises(ValueError, match="is not a class"):
            make_config("paper", model="os:system")
        with pytest.raises(ValueError, match="cannot be built"):
            make_plume(PlumeConfig(model="collections:OrderedDict"), 1)
    finally:
        allow_imports(False)


def test_the_monte_carlo_test_runs_the_configs_plume_model():
    config = make_config("paper_test", model="gaussian")
    assert isinstance(record_plume(config, 2), GaussianPlume)
    assert isinstance(record_plume(make_config("paper_test"), 2), RecordedPlume)
    with pytest.raises(ValueError, match="bank"):
        record_plume(make_config("paper_test", model="bank:/no/such/bank"), 2)


def test_the_env_runs_on_a_user_plume():
    register_plume("ramp", RampPlume)
    env = parallel_env("paper", model="ramp", start_heading=0.0)
    assert isinstance(env.core.plume, RampPlume)
    obs, _ = env.reset(seed=3)
    x0 = env.core.pos[0, 0, 0]
    np.testing.assert_allclose(obs["robot_0"][0], x0, rtol=1e-6)  # sensor_scale 1e-9 x 1e9 x
    # Full upwind steps (alpha = beta = 1, mu at its minimum): the wind blows towards -y, so +y is upwind.
    obs, *_ = env.step({"robot_0": np.array([-1.0, 1.0, 1.0])})
    np.testing.assert_allclose(env.core.heading[0, 0], np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(obs["robot_0"][1], 0.0, atol=1e-4)  # moved along y: the reading did not change
    assert env.core.plume.resets == 1


def test_a_recorded_plume_records_each_distinct_seed_once():
    cfg = PlumeConfig()
    live = FilamentPlume(cfg, 3)
    live.reset(seed=[7, 5, 7])
    rec = RecordedPlume(cfg, 3, n_intervals=2, interval=1.0)
    rec.reset(seed=[7, 5, 7])
    points = np.tile([[[20.0, 0.0], [10.0, 1.0]]], (3, 1, 1))
    for _ in range(2):
        live.advance(1.0)
        rec.advance(1.0)
        np.testing.assert_array_equal(rec.concentration_at(points), live.concentration_at(points))
        np.testing.assert_array_equal(rec.wind_at(points), live.wind_at(points))
    np.testing.assert_array_equal(rec.concentration_at(points)[0], rec.concentration_at(points)[2])
