"""Property-based checks (hypothesis) of the small pure functions everything else leans on."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from odor_marl import make_config
from odor_marl.plume import PlumeConfig
from odor_marl.world.actions import levy_action, levy_parameters, wrap_angle

finite = st.floats(-1e6, 1e6, allow_nan=False)


@given(finite)
def test_wrap_angle_is_in_range_and_equivalent(a):
    w = float(wrap_angle(a))
    assert -np.pi <= w < np.pi
    assert abs(np.sin(w) - np.sin(a)) < 1e-6 and abs(np.cos(w) - np.cos(a)) < 1e-6


@given(st.floats(1.02, 3.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_levy_action_inverts_the_env_rescale(mu, alpha, beta):
    action = levy_action(np.array(mu), np.array(alpha), np.array(beta))
    assert np.all(np.abs(action) <= 1.0)
    got = levy_parameters(action, make_config("paper"))
    np.testing.assert_allclose([float(g) for g in got], [mu, alpha, beta], rtol=1e-9, atol=1e-12)


@settings(max_examples=50)
@given(
    st.lists(st.tuples(st.floats(0.5, 39.5), st.floats(-9.5, 9.5)), min_size=1, max_size=4),
    st.floats(0.0, 50.0),
    st.sampled_from(["dt", "sqrt_dt"]),
)
def test_valid_plume_configs_round_trip(sources, rate, noise):
    cfg = PlumeConfig(sources=tuple(sources), release_rate=rate, noise_integration=noise)
    assert PlumeConfig(**cfg.to_dict()) == cfg
    assert cfg.rates == (rate,) * len(sources)
