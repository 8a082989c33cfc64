"""The compiled ``SearchCore.step`` (``odor_marl.world.core_kernel``) is bit-identical to its numpy statement: every
output and every piece of state after every step, on configs that reach every branch (the three action models,
every observation feature, several robots and sources, the authors' reward and no shaping, sensor noise, a
detection threshold, partial resets), and it leaves the arrays a caller holds (the last observations) alone, as
the numpy step does."""

from __future__ import annotations

import numpy as np
import pytest

from odor_marl import SearchCore, make_config
from odor_marl.world.actions import ACTION_MODELS
from odor_marl.world.observations import FEATURES

STATE = ("pos", "heading", "path", "steps", "status", "reading", "prev_reading", "wind", "found_by", "found_step",
         "found_source", "since", "trace", "travel", "travel_start", "obs", "t")  # fmt: skip
ALL_FEATURES = list(FEATURES)  # every feature of the one table, and below every action model of the other
CASES = {
    "paper": ("paper", {}),
    "multi_4x2": ("multi_4x2", {}),
    "two sources, direct": ("search_two_sources_v0", {"action_model": "direct"}),
    "team, wind model, every feature": ("search_team_v0", {"action_model": "wind", "observations": ALL_FEATURES,
                                                           "n_robots": 3, "n_neighbours": 2}),  # fmt: skip
    "authors' reward, noise, threshold": ("paper", {"reward": "authors", "sensor_noise": 0.5,
                                                    "detection_threshold": 0.05, "max_step": 2.0}),  # fmt: skip
    "no shaping, team": ("search_team_v0", {"reward": "no shaping", "action_model": "direct"}),
    "multi_8x3, all found does not end": ("multi_8x3", {"end_when_all_found": False, "success_radius": 6.0}),
    **{f"every feature, {model}": ("search_team_v0", {"action_model": model, "observations": ALL_FEATURES,
                                                      "n_robots": 3, "n_neighbours": 2}) for model in ACTION_MODELS},
}


@pytest.mark.parametrize("case", CASES)
def test_the_compiled_step_equals_the_numpy_step(case):
    name, overrides = CASES[case]
    config = make_config(name, **overrides)
    cores = [SearchCore(config, 5), SearchCore(config, 5)]
    for core in cores:
        core.reset(seed=11)
    rng = np.random.default_rng(3)
    for step in range(config.max_steps + 5):
        actions = rng.uniform(-1.4, 1.4, (5, config.n_robots, config.action_size))  # out-of-range values clip
        numpy_out = cores[0]._step_numpy(actions, cores[0].active)
        compiled_out = cores[1]._step_compiled(actions, cores[1].active)
        for a, b in zip(numpy_out, compiled_out, strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b), (case, step)
        for field in STATE:
            assert np.array_equal(getattr(cores[0], field), getattr(cores[1], field)), (case, step, field)
        if step == 20:  # two worlds restart alone, the others go on
            for core in cores:
                core.reset(seed=[40, 41], worlds=[1, 3])
    assert (cores[1].status != 0).any()  # episodes ended on the way


def test_the_compiled_step_leaves_the_last_observations_alone():
    core = SearchCore(make_config("multi_4x2"), 2)
    first = core.reset(seed=0)
    kept = first.copy()
    out = core._step_compiled(np.zeros((2, 4, 3)), core.active)
    assert np.array_equal(first, kept) and out[0] is not first


@pytest.mark.parametrize("statement", ["_step_numpy", "_step_compiled"])
def test_the_memory_features_reset_at_a_detection_in_both_statements(statement):
    """Robots walking upwind (wind model, offset 0) on the paper's plume detect often: after every step, in either
    statement, the clock and the travel are 0 exactly where the new reading exceeds ``memory_threshold`` and
    otherwise go on (the clock by ``step_duration`` to its cap, the travel by the move split along and across the
    upwind read before it), the travel since the start never resets, and the trace is the exponential filter
    of the readings; finished robots keep theirs."""
    config = make_config("paper", action_model="wind", observations=["concentration", "since_detection", "travel",
                                                                     "trace"], memory_threshold=0.5)  # fmt: skip
    core = SearchCore(config, 16)
    core.reset(seed=5)
    actions = np.tile([0.0, -0.4], (16, 1, 1))  # offset 0 from upwind, a 0.3 m step
    decay = np.exp(-config.step_duration / config.trace_tau)
    detections = misses = 0
    for _ in range(25):
        act, pos, upwind = core.active.copy(), core.pos.copy(), np.arctan2(-core.wind[..., 1], -core.wind[..., 0])
        since, travel, start, trace = core.since.copy(), core.travel.copy(), core.travel_start.copy(), core.trace.copy()
        getattr(core, statement)(actions, act)
        moved = core.pos - pos
        split = np.stack([moved[..., 0] * np.cos(upwind) + moved[..., 1] * np.sin(upwind),
                          moved[..., 1] * np.cos(upwind) - moved[..., 0] * np.sin(upwind)], -1)  # fmt: skip
        hit = act & (core.reading > config.memory_threshold)
        go_on = act & ~hit
        detections, misses = detections + hit.sum(), misses + go_on.sum()
        assert (core.since[hit] == 0.0).all() and (core.travel[hit] == 0.0).all()
        assert np.allclose(core.since[go_on], np.minimum(since[go_on] + config.step_duration, config.memory_horizon))
        assert np.allclose(core.travel[go_on], travel[go_on] + split[go_on])
        assert np.allclose(core.travel_start[act], start[act] + split[act])
        assert np.allclose(core.trace[act], decay * trace[act] + (1 - decay) * core.reading[act])
        idle = ~act
        assert (core.since[idle] == since[idle]).all() and (core.trace[idle] == trace[idle]).all()
    assert detections >= 20 and misses >= 20, (detections, misses)
