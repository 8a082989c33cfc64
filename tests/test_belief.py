"""The world's belief over the source position: its summary features on hand-made beliefs, worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from odor_marl.world.belief import BELIEF_FEATURES, Belief
from odor_marl.world.detection import DetectionMap


def _belief(cooperative: bool = False, n_sources: int = 1) -> Belief:
    """A 4 x 2 arena of 1 m cells (centres x = 0.5 .. 3.5, y = 0.5, 1.5); P(hit) 0.8 within 1 m along the row of
    the source, 0.1 elsewhere (offsets -2..2 m); ``n_sources`` sources."""
    table = np.full((5, 5), 0.1)
    table[1:4, 2] = 0.8
    return Belief(DetectionMap(table[None], (1.0,), 1.0, -2.0, -2.0, 1), (0.0, 4.0, 0.0, 2.0), 1.0,
                  success_radius=0.1, cooperative=cooperative, n_sources=n_sources)  # fmt: skip


def test_belief_features_on_hand_made_beliefs():
    """Robot 0 at (2.5, 0.5) facing +x, its belief split between cells (3.5, 0.5) and (0.5, 0.5): 1 bit, the mean
    (2.0, 0.5) 0.5 m behind it, spread 1.5 m, half the mass ahead and half behind, a hit here with chance
    0.5 x 0.8 + 0.5 x 0.1. Robot 1 at (0.5, 0.5) facing +y, all its belief at (3.5, 1.5): 0 bits, the mean 1 m
    ahead and 3 m to its right, no spread, all the mass on its right, a hit here with chance 0.1."""
    belief = _belief()
    belief.reset(1, 2)
    belief.p[:] = 0.0
    belief.p[0, 0, 3, 0] = belief.p[0, 0, 0, 0] = 0.5
    belief.p[0, 1, 3, 1] = 1.0
    out = belief.features(np.array([[[2.5, 0.5], [0.5, 0.5]]]), np.array([[0.0, np.pi / 2]]))
    assert out.shape == (1, 2, len(BELIEF_FEATURES))
    expected = [[1.0, -0.5, 0.0, 1.5, 0.5, 0.0, 0.5, 0.0, 0.45],
                [0.0, 1.0, -3.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.1]]  # fmt: skip
    assert np.allclose(out[0], expected)


def test_a_team_reads_one_belief_and_the_features_stay_in_their_bounds():
    belief = _belief(cooperative=True)
    belief.reset(3, 2)
    rng = np.random.default_rng(0)
    for _ in range(4):
        pos = np.stack([rng.uniform(0, 4, (3, 2)), rng.uniform(0, 2, (3, 2))], -1)
        belief.update(pos, np.ones((3, 2), bool), rng.random((3, 2)) < 0.4)
    pos = np.stack([rng.uniform(0, 4, (3, 2)), rng.uniform(0, 2, (3, 2))], -1)
    heading = rng.uniform(-np.pi, np.pi, (3, 2))
    out = belief.features(pos, heading)
    low, high = belief.feature_bounds()
    assert np.isfinite(out).all() and (out >= low).all() and (out <= high).all()
    assert np.allclose(out[..., 4:8].sum(-1), 1.0)  # the four quarters hold all the mass
    assert out[..., 0] == pytest.approx(out[..., 0][:, :1].repeat(2, 1))  # both robots read the team's belief
    uniform = _belief(cooperative=True)
    uniform.reset(1, 1)
    assert uniform.features(np.array([[[2.0, 1.0]]]), np.zeros((1, 1)))[0, 0, 0] == pytest.approx(3.0)  # log2 8


@pytest.mark.parametrize("task", ["search_lateral_v0", "search_team_v0", "search_two_sources_v0"])
def test_the_cores_belief_is_the_one_infotaxis_keeps(task):
    """A core observing "belief" keeps, step after step, exactly the belief that infotaxis (same map, threshold
    and sharing) builds from the same readings, whatever the robots do; its features are that belief's, in the
    observation's columns (in worlds still running: a finished world's belief is left as it was, where infotaxis
    renormalises it once more); the blind twin is the belief of robots that only ever missed."""
    from baselines.infotaxis import Infotaxis
    from odor_marl.evaluation.controller import Sensed
    from odor_marl.world.config import make_config
    from odor_marl.world.core import SearchCore
    from odor_marl.world.detection import stored_detection_map
    from odor_marl.world.observations import feature_names

    config = make_config(f"{task}_test", action_model="direct",
                         observations=["concentration", "heading", "belief"], n_neighbours=0)  # fmt: skip
    core = SearchCore(config, 6)
    obs = core.reset(seed=3)
    p = config.plume
    info = Infotaxis(stored_detection_map(config), (p.x_min, p.x_max, p.y_min, p.y_max), 0.1, config.success_radius,
                     n_sources=p.n_sources)  # the two-source task: both keep the K-source belief
    info.reset(6, config.n_robots)
    cols = [feature_names(config).index(name) for name in BELIEF_FEATURES]
    hits = 0
    for _ in range(40):
        actions = info.act(obs, Sensed.from_core(core))  # updates infotaxis's belief with the readings now
        going = core.active.any(axis=1)  # a finished world's belief is no longer updated (infotaxis renormalises it)
        assert np.array_equal(info.belief[going], core.belief.p[going])
        assert np.allclose(info.belief, core.belief.p, rtol=1e-12, atol=0.0)
        expected = np.clip(info.state.features(core.pos, core.heading), *(b[cols] for b in core.obs_bounds))
        assert np.array_equal(obs[..., cols][core.active], expected.astype(np.float32)[core.active])
        hits += int((core.reading > 0.1)[core.active].sum())
        obs, *_ = core.step(actions)
    assert hits > 0 and not np.array_equal(core.blind_belief.p, core.belief.p)
    assert core.belief.found.any()  # sources found (and, on two sources, explained away)
    blind = core.blind_observation()[..., cols]
    assert np.array_equal(blind, np.clip(core.blind_belief.features(core.pos, core.heading),
                                         *(b[cols] for b in core.obs_bounds)).astype(np.float32))  # fmt: skip


def test_a_belief_threshold_the_map_lacks_is_refused_by_name():
    from odor_marl.world.config import make_config
    from odor_marl.world.core import SearchCore

    with pytest.raises(ValueError, match="belief_threshold = 0.2 is not one of this world's detection map thresholds"):
        SearchCore(make_config("search_lateral_v0", observations=["belief"], belief_threshold=0.2), 1)


def test_the_hand_made_situations_have_their_geometry():
    """``situations`` on a 40 x 40 m arena of 0.5 m cells, P(hit) 0.1 everywhere, the robot at (20, 20) facing
    0.7 rad: blobs of sigma 1 m at (along, left) c_k have their mean at the centres' mean c, the radial spread
    sqrt(mean |c_k - c|^2 + 2 sigma^2), a single blob all its mass in its quarter; a split pair equal masses on
    its two sides (facing along the grid); the prior its log2(cells) bits; the four masses sum to one, and every
    hit chance is 0.1."""
    from odor_marl.world.belief import SITUATIONS, situations

    belief = Belief(DetectionMap(np.full((1, 3, 3), 0.1), (1.0,), 1.0, -1.0, -1.0, 1), (0.0, 40.0, 0.0, 40.0), 1.0,
                    cell=0.5)  # fmt: skip
    out, aligned = situations(belief, (20.0, 20.0), 0.7), situations(belief, (20.0, 20.0), 0.0)
    assert list(out) == [name for name, _ in SITUATIONS]
    at = {k: i for i, k in enumerate(BELIEF_FEATURES)}
    masses = [at[k] for k in ("mass_ahead", "mass_left", "mass_behind", "mass_right")]
    quarter = {(5.0, 0.0): "mass_ahead", (15.0, 0.0): "mass_ahead", (0.0, 5.0): "mass_left",
               (0.0, -5.0): "mass_right", (-5.0, 0.0): "mass_behind"}  # fmt: skip
    for name, blobs in SITUATIONS:
        f = out[name]
        assert f[at["p_hit_here"]] == pytest.approx(0.1)
        assert f[masses].sum() == pytest.approx(1)
        if not blobs:
            assert f[at["belief_entropy"]] == pytest.approx(np.log2(80 * 80))
            assert abs(f[at["belief_along"]]) < 1e-9 and abs(f[at["belief_left"]]) < 1e-9
            continue
        centres = np.array([b[:2] for b in blobs])
        if any(b[2] != 1.0 for b in blobs):
            continue
        mean = centres.mean(0)
        assert f[[at["belief_along"], at["belief_left"]]] == pytest.approx(mean, abs=1e-3)
        spread = np.sqrt(((centres - mean) ** 2).sum(1).mean() + 2)
        assert f[at["belief_spread"]] == pytest.approx(spread, abs=1e-3)
        if len(blobs) == 1:
            assert f[at[quarter[tuple(blobs[0][:2])]]] == pytest.approx(1.0, abs=1e-3)
        else:
            split = aligned[name]  # facing along the grid: the two sides are mirror images cell for cell
            assert split[at["mass_left"]] == pytest.approx(split[at["mass_right"]], abs=1e-12)


def test_the_two_source_belief_after_a_hit_and_a_miss_by_hand():
    """Two sources, the robot at (1.0, 0.5) (w = 0.8 at cells (0.5, 0.5) and (1.5, 0.5), 0.1 at the other six;
    uniform prior 1/8): a hit from another source has chance W = (2 x 0.8 + 6 x 0.1) / 8 = 0.275, so a hit
    multiplies a cell by 1 - (1 - w)(1 - W): 0.855 and 0.3475, the posterior 0.855 / 3.795 and 0.3475 / 3.795 (one
    source: 0.8 / 2.2 and 0.1 / 2.2). A miss is the one-source update (to rounding): (1 - w) / sum."""
    where, hit = np.array([[[1.0, 0.5]]]), np.ones((1, 1), bool)
    two, one = _belief(n_sources=2), _belief()
    for b in (two, one):
        b.reset(1, 1)
        b.update(where, np.ones((1, 1), bool), hit)
    near = np.zeros((4, 2), bool)
    near[:2, 0] = True
    assert np.allclose(two.p[0, 0], np.where(near, 0.855, 0.3475) / 3.795, rtol=1e-12, atol=0)
    assert np.allclose(one.p[0, 0], np.where(near, 0.8, 0.1) / 2.2, rtol=1e-12, atol=0)
    # the chance of a hit here now: 1 - (1 - W')^2 with W' = sum P w under the posterior
    w_next = (2 * 0.8 * 0.855 + 6 * 0.1 * 0.3475) / 3.795
    p_hit = two.features(where, np.zeros((1, 1)))[0, 0, BELIEF_FEATURES.index("p_hit_here")]
    assert p_hit == pytest.approx(1 - (1 - w_next) ** 2, rel=1e-12)
    for b in (two, one):
        b.reset(1, 1)
        b.update(where, np.ones((1, 1), bool), ~hit)
    assert np.allclose(two.p, one.p, rtol=1e-12, atol=0)
    assert np.allclose(one.p[0, 0], np.where(near, 0.2, 0.9) / 5.8, rtol=1e-12, atol=0)


def test_sources_found_twice_count_once():
    """K' = K - the sources found: robots stopped within two success radii of one that found before them (or in
    the same step, a lower index) found the same source; K' is never below 1."""
    belief = _belief(n_sources=3, cooperative=True)
    belief.reset(1, 4)
    belief.found[0, 0] = [True, True, False, True]
    belief.found_at[0, 0] = [[0.5, 0.5], [0.6, 0.5], [0.0, 0.0], [3.5, 1.5]]  # robots 0 and 1 at one source
    assert belief.unfound().tolist() == [[1]]
    belief.found[0, 0, 3] = False
    assert belief.unfound().tolist() == [[2]]
    belief.found[0, 0] = True
    belief.found_at[0, 0, 2] = [2.0, 1.0]
    assert belief.unfound().tolist() == [[1]]  # four finds of three sources: at least one left, by definition
    with pytest.raises(ValueError, match="n_sources = 0 must be an integer >= 1"):
        _belief(n_sources=0)


def test_a_found_source_is_explained_away_from_the_start():
    """Two sources; robot 2 reads for three steps and then stops at (3.5, 1.0), a source. The belief is then the
    one of a single unfound source whose readings were all taken knowing that source: it equals (to rounding) the
    one-source belief of a team in which a fourth robot had found (3.5, 1.0) before the first step, robot 2's
    stop itself being off the arena there (so not a find), every step's readings the same."""
    rng = np.random.default_rng(5)
    two, one = _belief(n_sources=2, cooperative=True), _belief(cooperative=True)
    two.reset(2, 3)
    one.reset(2, 4)
    one.found[:, 0, 3], one.found_at[:, 0, 3] = True, [3.5, 1.0]
    for step in range(6):
        pos = np.stack([rng.uniform(0, 4, (2, 3)), rng.uniform(0, 2, (2, 3))], -1)
        running = np.ones((2, 3), bool)
        if step >= 3:
            running[:, 2] = False
        hit = rng.random((2, 3)) < 0.5
        stopped = pos.copy()
        stopped[:, 2] = [3.5, 1.0] if step >= 3 else stopped[:, 2]
        two.update(stopped, running, hit)
        away = pos.copy()
        away[:, 2] = [-5.0, -5.0] if step >= 3 else away[:, 2]
        one.update(np.concatenate([away, np.zeros((2, 1, 2))], 1), np.concatenate([running, np.zeros((2, 1), bool)],
                   1), np.concatenate([hit, np.zeros((2, 1), bool)], 1))  # fmt: skip
        if step < 3:
            assert not np.allclose(two.p, one.p, rtol=1e-6, atol=0)  # two sources not yet explained
    assert two.unfound().tolist() == [[1], [1]]
    assert np.allclose(two.p, one.p, rtol=1e-10, atol=1e-300)
