"""Infotaxis against answers worked out by hand: the posterior after hits and misses on a toy likelihood,
the expected-entropy scores and the chosen move on a toy belief, the compiled scores against their numpy
statement, and success in the analytic plume; the detection map against the analytic plume's footprint."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.infotaxis import Infotaxis, binary_entropy
from odor_marl.evaluation.controller import Sensed
from odor_marl.evaluation.monte_carlo import run_trials
from odor_marl.plume import compiled
from odor_marl.plume.gaussian import GaussianPlume
from odor_marl.world.config import make_config
from odor_marl.world.detection import DetectionMap, estimate_detection_map, stored_detection_map, world_key


def toy(table: np.ndarray, threshold: float = 1.0, **kw) -> Infotaxis:
    """A 3 x 1 arena of 1 m cells (centres x = 0.5, 1.5, 2.5; y = 0.5) with a map over offsets -2..2 x -2..2."""
    detection = DetectionMap(table[None], (threshold,), 1.0, -2.0, -2.0, 1)
    return Infotaxis(detection, (0.0, 3.0, 0.0, 1.0), threshold, success_radius=0.1, **kw)


def sensed(x: float, reading: float, running: bool = True) -> Sensed:
    one = np.ones((1, 1))
    return Sensed(reading * one, 0 * one, np.zeros((1, 1, 2)), 0 * one, np.array([[[x, 0.5]]]), np.array([[running]]))


def offset_table(near: float, far: float) -> np.ndarray:
    """P(hit) = ``near`` at |dx| <= 1 m (same row), ``far`` elsewhere."""
    t = np.full((5, 5), far)
    t[1:4, 2] = near
    return t


def test_posterior_after_a_hit_and_two_misses_is_bayes_rule_by_hand():
    info = toy(offset_table(0.8, 0.1))
    info.reset(1, 1)
    # Robot at x = 0.5 (cell 0): it is not at the source (radius 0.1 covers cell 0's centre), so P(cell 0) = 0.
    # A hit there: likelihood 0.8 for cell 1 (dx = -1), 0.1 for cell 2 (dx = -2).
    info.update(sensed(0.5, 5.0))
    expected = np.array([0.0, 0.8, 0.1]) / 0.9
    assert np.allclose(info.belief[0, 0, :, 0], expected)
    # A miss at x = 2.5 (cell 2 checked): cell 1 at dx = +1 -> 1 - 0.8.
    info.update(sensed(2.5, 0.0))
    expected = np.array([0.0, 1.0, 0.0])
    assert np.allclose(info.belief[0, 0, :, 0], expected)
    # A robot that has stopped inside the arena found a source there: its reading no longer counts and its
    # cell is set aside; with no cell left the belief is kept as it was, not NaN.
    info.update(sensed(1.5, 0.0, running=False))
    assert np.allclose(info.belief[0, 0, :, 0], expected)


def test_expected_entropy_of_each_move_by_hand_and_the_chosen_move():
    """Belief 1/2, 1/4, 1/4 over the three cells; the robot at cell 1 may step to cell 0 or 2 (left or
    right; up and down leave the arena)."""
    table = offset_table(0.6, 0.2)
    for use_numba in (True, False):
        compiled.USE_NUMBA = use_numba
        try:
            info = toy(table, n_moves=4)
            info.reset(1, 1)
            info.belief[0, 0, :, 0] = [0.5, 0.25, 0.25]
            scores = info.scores(sensed(1.5, 0.0))[0, 0]  # moves: +x, +y, -x, -y
        finally:
            compiled.USE_NUMBA = True
        assert np.isinf(scores[1]) and np.isinf(scores[3])
        for move, found, rest, w in ((0, 0.25, [0.5, 0.25], [0.2, 0.6]), (2, 0.5, [0.25, 0.25], [0.6, 0.2])):
            q = np.array(rest) / sum(rest)
            p_hit = q @ np.array(w)
            h = -(q * np.log(q)).sum()
            info_gain = binary_entropy(p_hit) - q @ binary_entropy(np.array(w))
            assert scores[move] == pytest.approx((1 - found) * (h - info_gain), rel=1e-12)
        # Stepping onto the likelier cell (0.3034 against 0.4184 nats): half the time it ends the search.
        assert int(np.argmin(scores)) == 2 and scores[2] == pytest.approx(0.3034, abs=1e-4)


def test_compiled_scores_equal_their_numpy_statement():
    """Random beliefs, two robots sharing one belief, a found source; both objectives; one and three sources."""
    rng = np.random.default_rng(0)
    detection = DetectionMap(rng.uniform(0.0, 0.9, (1, 21, 11)), (0.5,), 1.0, -10.0, -5.0, 1)
    for space_aware, n_sources in ((False, 1), (True, 1), (False, 3), (True, 3)):
        info = Infotaxis(detection, (0.0, 10.0, 0.0, 6.0), 0.5, success_radius=1.5, space_aware=space_aware,
                         n_sources=n_sources)  # fmt: skip
        info.reset(3, 2)
        info.state.p = rng.dirichlet(np.ones(60), (3, 1)).reshape(3, 1, 10, 6)
        info.belief[1, 0, :3] = 0.0  # some impossible cells
        info.state.found[2, 0, 1], info.state.found_at[2, 0, 1] = True, (2.0, 3.0)
        pos = rng.uniform([1, 1], [9, 5], (3, 2, 2))
        zero = np.zeros((3, 2))
        s = Sensed(zero, zero, np.zeros((3, 2, 2)), zero, pos, np.ones((3, 2), bool))
        fast = info.scores(s)
        compiled.USE_NUMBA = False
        try:
            slow = info.scores(s)
        finally:
            compiled.USE_NUMBA = True
        assert np.allclose(fast, slow, rtol=1e-10, atol=1e-12) and np.array_equal(np.isinf(fast), np.isinf(slow))


def gaussian_world(**fields):
    return make_config("paper_test", plume={"model": "gaussian"}, **fields)


def test_detection_map_of_the_analytic_plume_is_its_footprint():
    """The Gaussian plume is steady, so P(hit) is ~1 where its reading exceeds the threshold and ~0 where
    not (Jeffreys' estimate from 2 x 3 readings per bin: 6.5 / 7 and 0.5 / 7)."""
    config = gaussian_world()
    detection = estimate_detection_map(config, (1.0,), realisations=2, steps=3)
    plume = GaussianPlume(config.plume)
    for dx, dy in ((10.0, 0.0), (20.0, 1.0), (10.0, 6.0), (-3.0, 0.0), (30.0, 9.0)):
        reading = plume.concentration_at(np.array([[[5.0 + dx, dy]]]))[0, 0] * plume.sensor_scale
        assert detection.at(dx, dy, 1.0) == pytest.approx(6.5 / 7 if reading > 1.0 else 0.5 / 7)
    assert detection.samples == 6 and detection.world == world_key(config)


def test_detection_maps_save_load_and_refuse_another_world(tmp_path):
    detection = estimate_detection_map(gaussian_world(), (0.5, 2.0), realisations=1, steps=1)
    back = DetectionMap.load(detection.save(tmp_path / "map.npz"))
    assert np.array_equal(back.p_hit, detection.p_hit) and back.thresholds == (0.5, 2.0)
    assert back.world == detection.world
    back.check_world(gaussian_world(max_steps=30))  # the episode's length is not part of the world
    with pytest.raises(ValueError, match="noise_gain"):
        back.check_world(gaussian_world(noise_gain=2.0))
    with pytest.raises(ValueError, match="not in this map's thresholds"):
        back.table(1.0)


def test_infotaxis_finds_the_source_of_the_analytic_plume_from_the_paper_rectangle():
    """Space-aware infotaxis > 95 % in 60 steps (it scored 100 / 100 here). Plain infotaxis is slower in a
    steady plume: on its axis every hypothesis upwind predicts a hit, so walking upwind carries no
    information; it scored 76 / 100 here (64 / 100 with threshold 1), where Upwind, with no meander to
    defeat it, scores 100 / 100."""
    config = gaussian_world()
    detection = estimate_detection_map(config, (0.1,), realisations=1, steps=10)
    p = config.plume
    area = (p.x_min, p.x_max, p.y_min, p.y_max)
    aware = run_trials(Infotaxis(detection, area, 0.1, config.success_radius, space_aware=True), config, 100, 0)
    assert aware.success.mean() > 0.95


def test_every_task_has_its_stored_detection_map():
    from odor_marl.world.tasks import TASKS

    for task in TASKS.values():
        for name in (task.name, task.test):
            assert stored_detection_map(make_config(name)).p_hit.shape[0] >= 1


def test_a_stopped_robots_readings_leave_the_cooperative_belief_unchanged():
    """Two robots share one belief over a 4 x 1 arena (cells x = 0.5 .. 3.5): robot 0 runs at x = 0.5 and misses;
    robot 1 stopped at x = 3.5 (it found a source there). Whatever robot 1 reads, hit or miss, the belief is
    robot 0's update alone, by hand: step 1 (nothing found yet when the likelihood is formed) cells 1, 2 take
    the miss likelihoods 1 - 0.8 and 1 - 0.1; step 2 robot 0's hit chance carries the found source's plume,
    w = 1 - (1 - w_cell)(1 - w_found) with w_found = 0.1 at its 3 m offset (the map's edge bin)."""
    detection = DetectionMap(offset_table(0.8, 0.1)[None], (1.0,), 1.0, -2.0, -2.0, 1)
    step1 = np.array([0.0, 0.2, 0.9, 0.0]) / 1.1
    miss2 = np.array([0.0, 1 - 0.82, 1 - 0.19, 0.0])
    step2 = step1 * miss2 / (step1 * miss2).sum()
    beliefs = []
    for robot1_reading in (0.0, 5.0):
        info = Infotaxis(detection, (0.0, 4.0, 0.0, 1.0), 1.0, success_radius=0.1, cooperative=True)
        info.reset(1, 2)
        two = Sensed(np.array([[0.0, robot1_reading]]), np.zeros((1, 2)), np.zeros((1, 2, 2)), np.zeros((1, 2)),
                     np.array([[[0.5, 0.5], [3.5, 0.5]]]), np.array([[True, False]]))  # fmt: skip
        info.update(two)
        assert np.allclose(info.belief[0, 0, :, 0], step1)
        info.update(two)
        assert np.allclose(info.belief[0, 0, :, 0], step2)
        beliefs.append(info.belief.copy())
    assert np.array_equal(*beliefs)


def test_infotaxis_through_the_worlds_belief_moves_as_before_on_every_v0_task():
    """The belief moved from infotaxis into ``odor_marl.world.belief``: plain and space-aware infotaxis give, bit
    for bit, the trials they gave before (digests recorded with the old code; on the two-source task the
    one-source belief, ``n_sources=1``, which they had then)."""
    import hashlib
    import json
    from pathlib import Path

    from experiments.studies.benchmark import infotaxis_for
    from odor_marl.world.tasks import task

    golden = json.loads((Path(__file__).parent / "data" / "infotaxis_moves.json").read_text())["digests"]
    for key, digest in golden.items():
        name, variant = key.split(", ")
        config = make_config(task(name).test)
        detection = stored_detection_map(config)
        policy = infotaxis_for(config, detection, detection.thresholds[1], variant == "space-aware", n_sources=1)
        trials = run_trials(policy, config, 6, 0, record=True)
        h = hashlib.sha256()
        for field in ("status", "steps", "path", "found_step"):
            h.update(np.ascontiguousarray(getattr(trials, field)).tobytes())
        assert h.hexdigest() == digest, key


@pytest.mark.slow
def test_the_k_source_belief_finds_both_sources_where_one_source_infotaxis_fails():
    """On ``search_two_sources_v0``'s first 20 calibration trials (threshold 0.1): a belief over one source, taking
    hits from both plumes as evidence about a single source, finds both in at most half of them; the two-source
    belief (each unfound source independent, a found one explained away) in at least 17 (measured: 7 and 19)."""
    from experiments.studies.benchmark import infotaxis_for
    from odor_marl.seeds import BENCHMARK_FIRST

    config = make_config("search_two_sources_v0_test")
    detection = stored_detection_map(config)
    wins = {k: run_trials(infotaxis_for(config, detection, 0.1, False, n_sources=k), config, 20,
                          BENCHMARK_FIRST).success.sum() for k in (1, 2)}  # fmt: skip
    assert wins[1] <= 10 and wins[2] >= 17, wins
