"""Known answers for the action models (odor_marl/world/actions.py), written to kill the mutants that survived
the other tests (scripts/mutation.py): Eq. 11 at given uniform numbers, the direct model, and the inverse
maps' clipping, shapes and dtype."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odor_marl import make_config
from odor_marl.world.actions import LEVY_BOUNDS, decode, direct_action, levy_action, levy_turn


def test_levy_turn_at_given_uniform_numbers():
    """T_a = bias + 2 atan((1 - alpha) / (1 + alpha) tan(pi (rnd - 0.5))) at rnd = 0.6, 0.75, 0.9 (alpha = 0.5,
    beta = 0: bias = heading); for alpha = 0 the turn is 2 pi (rnd - 0.5)."""
    rnd = np.array([0.6, 0.75, 0.9])
    spread = 2 * np.arctan(np.tan(np.pi * (rnd - 0.5)) / 3)  # (1 - 0.5) / (1 + 0.5) = 1 / 3
    np.testing.assert_allclose(levy_turn(0.5, 0.0, 0.3, 2.0, rnd), 0.3 + spread, rtol=0, atol=1e-12)
    np.testing.assert_allclose(spread, [0.2158, 0.6435, 1.5964], atol=1e-4)
    np.testing.assert_allclose(levy_turn(0.0, 0.0, 0.3, 2.0, rnd), 0.3 + 2 * np.pi * (rnd - 0.5), atol=1e-12)


def test_decode_levy_turns_with_the_first_uniform_number():
    """rnd[..., 0] drives the turn (alpha = 0: 2 pi (0.75 - 0.5) = pi / 2) and rnd[..., 1] the step."""
    cfg = make_config("paper")
    action = levy_action(3.0, 0.0, 0.0)[None]  # mu = 3, alpha = 0 (uniform turn), beta = 0
    heading, step = decode(action, np.array([0.1]), np.array([2.0]), np.array([[0.75, 0.25]]), cfg)
    assert heading[0] == pytest.approx(0.1 + math.pi / 2, abs=1e-12)
    assert step[0] == pytest.approx(min(0.5 * 0.25 ** (1 / (1 - 3.0)), 1.0))  # 0.5 * 0.25^-0.5 = 1.0


def test_decode_direct_model():
    """Direct actions: turn = a_0 max_turn, step = (a_1 + 1) / 2 max_step, heading wrapped."""
    cfg = make_config("paper", action_model="direct", max_turn=math.pi / 2, max_step=2.0)
    actions = np.array([[0.5, -1.0], [-0.5, 0.0], [1.0, 1.0]])
    heading, step = decode(actions, np.array([0.2, 0.2, 3.0]), np.zeros(3), np.zeros((3, 2)), cfg)
    np.testing.assert_allclose(heading, [0.2 + math.pi / 4, 0.2 - math.pi / 4, 3.0 + math.pi / 2 - 2 * math.pi],
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(step, [0.0, 1.0, 2.0], atol=1e-12)


def test_levy_action_clips_and_stacks_on_the_last_axis():
    """Parameters outside the bounds clip to -1 and 1; arrays (2,) give actions (2, 3), row by row."""
    a = levy_action(np.array([0.0, 2.01]), np.array([3.0, 0.25]), np.array([-2.0, 0.75]))
    assert a.shape == (2, 3)
    np.testing.assert_allclose(a, [[-1.0, 1.0, -1.0], [0.0, -0.5, 0.5]], atol=1e-12)


def test_levy_action_computes_in_float64():
    """float32 parameter arrays give the float64 action: 2 (mu - 1.02) / (3 - 1.02) - 1 of the float32 values."""
    mu, alpha, beta = (np.array([v], np.float32) for v in (2.0, 0.3, 0.6))
    a = levy_action(mu, alpha, beta)
    assert a.dtype == np.float64
    m, al, be = (float(v[0]) for v in (mu, alpha, beta))
    np.testing.assert_array_equal(a, [[2 * (m - 1.02) / (3.0 - 1.02) - 1, 2 * al - 1, 2 * be - 1]])


def test_levy_action_refuses_bounds_of_another_length():
    """Two bounds for three parameters raise (zip strict), not a silent 2-column action."""
    with pytest.raises(ValueError):
        levy_action(2.0, 0.5, 0.5, bounds=LEVY_BOUNDS[:2])


def test_direct_action_known_answers():
    """turn / max_turn and 2 step / max_step - 1, clipped to [-1, 1], stacked on the last axis, broadcast."""
    np.testing.assert_allclose(direct_action(math.pi / 2, 0.25), [0.5, -0.5], atol=1e-12)
    np.testing.assert_allclose(direct_action(0.3, 1.5, max_turn=0.6, max_step=2.0), [0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(direct_action(np.array([2 * math.pi, -2 * math.pi, 0.0]), np.array([3.0, -1.0, 0.5])),
                               [[1.0, 1.0], [-1.0, -1.0], [0.0, 0.0]], atol=1e-12)  # fmt: skip
    a = direct_action(np.array([0.0, math.pi / 4]), 1.0)
    assert a.shape == (2, 2)
    np.testing.assert_allclose(a, [[0.0, 1.0], [0.25, 1.0]], atol=1e-12)
