"""The world's belief over the source position: its summary features on hand-made beliefs, worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from odor_marl.world.belief import BELIEF_FEATURES, Belief
from odor_marl.world.detection import DetectionMap


def _belief(cooperative: bool = False) -> Belief:
    """A 4 x 2 arena of 1 m cells (centres x = 0.5 .. 3.5, y = 0.5, 1.5); P(hit) 0.8 within 1 m along the row of
    the source, 0.1 elsewhere (offsets -2..2 m)."""
    table = np.full((5, 5), 0.1)
    table[1:4, 2] = 0.8
    return Belief(DetectionMap(table[None], (1.0,), 1.0, -2.0, -2.0, 1), (0.0, 4.0, 0.0, 2.0), 1.0,
                  success_radius=0.1, cooperative=cooperative)  # fmt: skip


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


@pytest.mark.parametrize("task", ["search_lateral_v0", "search_team_v0"])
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
    info = Infotaxis(stored_detection_map(config), (p.x_min, p.x_max, p.y_min, p.y_max), 0.1, config.success_radius)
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
