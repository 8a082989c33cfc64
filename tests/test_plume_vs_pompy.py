"""Our plume against pompy 0.1.1, the reference implementation of the same model.

``scripts/pompy_reference.py`` ran pompy (dt = 0.01 s, 4 seeds x 600 s per noise integration) and stored
the statistics in ``tests/data/pompy_reference.json``. Here our model runs 8 seeds x 600 s at its own
time steps and must agree on every statistic within 4 standard errors of the difference of the means
(from both sides' seed-to-seed spread) plus a small floor (``odor_marl.plume.stats.compare``), and the
same comparison must catch deliberately broken models.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from odor_marl.plume import PlumeConfig
from odor_marl.plume.stats import compare, model_statistics

REFERENCE = json.loads((Path(__file__).parent / "data" / "pompy_reference.json").read_text())
SEEDS = range(8)


def _reference(variant: str) -> list[dict]:
    return REFERENCE["variants"][variant]["runs"]


def _ours(config: PlumeConfig) -> list[dict]:
    return model_statistics(config, seeds=SEEDS, duration=REFERENCE["settings"]["duration_s"], sample_dt=config.puff_dt)


def test_reference_was_made_with_our_default_parameters():
    s, c = REFERENCE["settings"], PlumeConfig()
    assert (s["region"]["x_min"], s["region"]["x_max"], s["region"]["y_min"], s["region"]["y_max"]) == (
        c.x_min,
        c.x_max,
        c.y_min,
        c.y_max,
    )
    w = s["wind"]
    assert (w["n_x"], w["n_y"]) == c.wind_grid and (w["k_x"], w["k_y"]) == c.wind_diffusivity
    assert (w["noise_gain"], w["noise_damp"], w["noise_bandwidth"]) == (
        c.noise_gain,
        c.noise_damping,
        c.noise_bandwidth,
    )
    assert (w["u_av"], w["v_av"]) == (c.wind_speed, 0.0) and s["dt"] == c.noise_dt
    p = s["plume"]
    assert tuple(p["source_pos"][:2]) == c.sources[0] and p["puff_release_rate"] == c.rates[0]
    assert p["centre_rel_diff_scale"] == c.centre_rel_diff_scale and s["dt"] == c.centre_rel_diff_dt
    assert np.isclose(p["puff_init_rad"] ** 2, c.puff_init_r_sq) and p["puff_spread_rate"] == c.puff_spread_rate
    assert p["max_num_puffs"] == c.max_puffs and s["puff_molecular_amount"] == c.puff_mol_amount


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["dt", "sqrt_dt"])
def test_statistics_match_pompy(variant):
    failures = compare(_ours(PlumeConfig(noise_integration=variant)), _reference(variant))
    assert not failures, failures


@pytest.mark.slow
@pytest.mark.parametrize("variant, min_failures", [("dt", 6), ("sqrt_dt", 1)])
def test_comparison_catches_unscaled_centre_relative_noise(variant, min_failures):
    """The classic bug: a white-noise *velocity* of std 2 m/s applied at dt = 0.2 s without the
    sqrt(0.01 / dt) factor, i.e. a 20x larger puff diffusivity."""
    cfg = PlumeConfig(noise_integration=variant)
    broken = replace(
        cfg, centre_rel_diff_scale=cfg.centre_rel_diff_scale * np.sqrt(cfg.puff_dt / cfg.centre_rel_diff_dt)
    )
    assert len(compare(_ours(broken), _reference(variant))) >= min_failures


@pytest.mark.slow
def test_comparison_catches_farrell_noise_at_the_wrong_step():
    """Farrell's update scales the noise by dt, so running it at 0.05 s instead of 0.01 s widens the
    wind's swing by sqrt(5): the wind-direction spread and the probe statistics must flag it."""
    broken = replace(PlumeConfig(noise_integration="dt"), noise_dt=0.05)
    names = [f[0] for f in compare(_ours(broken), _reference("dt"))]
    assert "wind_dir_std_deg" in names and len(names) >= 4
