"""The studies at toy sizes: the null models, odour masking, the sensitivity map, the ablations and the ceiling."""

from __future__ import annotations

import json

import numpy as np
import pytest

from baselines import FuzzyLevyTaxis, Straight, Upwind
from odor_marl import make_config
from odor_marl.evaluation.controller import OdourBlind, Sensed
from odor_marl.evaluation.monte_carlo import run_trials
from odor_marl.world.observations import odour_columns

TOY = {"episodes": 4, "snapshot_every": 2, "test_trials": 8, "teacher_trials": 4}


def test_straight_keeps_its_heading_and_solves_the_paper_rectangle():
    for preset in ("paper_test", "paper_wide_test"):
        t = run_trials(Straight(), make_config(preset), 100, seed=0, record=True)
        heading = np.diff(t.trajectory[:3, :, 0], axis=0)
        np.testing.assert_allclose(np.arctan2(heading[..., 1], heading[..., 0]) % (2 * np.pi), np.pi, atol=1e-9)
        # Facing -x, the line y = y0 passes within 2 m of (5, 0) when |y0| < 2, on a chord of 2 sqrt(4 - y0^2) m;
        # steps of at most 1 m land on it once it is at least 1 m long, whatever the wind.
        y0 = np.abs(t.trajectory[0, :, 0, 1])
        assert t.success[y0 <= np.sqrt(4 - 0.25)].all() and not t.success[y0 > 2].any()


def test_odour_blind_masks_the_readings_and_nothing_else():
    cfg = make_config("multi_4x2")
    assert odour_columns(make_config("paper")) == [0, 1]
    assert odour_columns(cfg)[:2] == [0, 1] and len(odour_columns(cfg)) == 2 + 3  # own C, dC; 3 neighbours' C

    class Spy:
        action_model = "levy"

        def reset(self, b, n):
            pass

        def act(self, obs, sensed):
            self.seen = (obs, sensed)
            return np.zeros((*obs.shape[:2], 3))

    spy = Spy()
    obs = np.arange(2 * 4 * 15, dtype=np.float32).reshape(2, 4, 15) + 1
    sensed = Sensed(np.ones((2, 4)), np.ones((2, 4)), np.ones((2, 4, 2)), np.zeros((2, 4)))
    OdourBlind(spy, odour_columns(cfg)).act(obs, sensed)
    seen, seen_sensed = spy.seen
    assert (seen[..., odour_columns(cfg)] == 0).all() and (seen_sensed.reading == 0).all()
    keep = [i for i in range(15) if i not in odour_columns(cfg)]
    np.testing.assert_array_equal(seen[..., keep], obs[..., keep])
    assert (seen_sensed.wind == 1).all() and (obs[..., 0] != 0).all()  # the caller's arrays are untouched
    # Upwind ignores odour: masking it changes nothing; the teacher uses it.
    paper = make_config("paper_test")
    masked = run_trials(OdourBlind(Upwind(), [0, 1]), paper, 20, seed=3)
    assert np.array_equal(masked.success, run_trials(Upwind(), paper, 20, seed=3).success)
    blind_teacher = run_trials(OdourBlind(FuzzyLevyTaxis(), [0, 1]), paper, 20, seed=3, record=True)
    assert not np.array_equal(blind_teacher.trajectory, run_trials(FuzzyLevyTaxis(), paper, 20, seed=3,
                                                                   record=True).trajectory)  # fmt: skip


@pytest.mark.slow
def test_sensitivity_map_small(tmp_path):
    from experiments.studies.sensitivity import SensitivityConfig, sensitivity

    result = sensitivity(tmp_path, SensitivityConfig(gains=(1.0, 5.0), trials=6), progress=False)
    cells = [r["cell"] for r in result["rows"]]
    assert "rectangle, gain 1" in cells and "wide box, gain 5" in cells and "rectangle, gain 5, k = 10" in cells
    calm = next(r for r in result["rows"] if r["cell"] == "rectangle, gain 1")
    wild = next(r for r in result["rows"] if r["cell"] == "rectangle, gain 5")
    assert calm["wind_dir_std_deg"] < wild["wind_dir_std_deg"] and calm["straight"] == 1.0
    assert (tmp_path / "fig_sensitivity.png").stat().st_size > 1000


@pytest.mark.slow
def test_ablations_small(tmp_path):
    from experiments.paper.ablations import AblationConfig, ablations, folder_name

    cfg = AblationConfig(world="paper", seeds=2, variants=("paper", "rho 0.99 (authors)"), base=tuple(TOY.items()))
    result = ablations(tmp_path, cfg, log=lambda *_: None)
    assert list(result["rows"]) == ["paper", "rho 0.99 (authors)"]
    for v in cfg.variants:
        saved = json.loads((tmp_path / folder_name(v) / "config.json").read_text())
        assert saved["ddpg"]["rho"] == (0.99 if "rho" in v else 0.9) and saved["reproduce"]["trials"] == "validation"
    row = result["rows"]["paper"]
    assert row["stable"] == (row["worst_vs_clone"] >= -0.05) and "vs_straight" in row
    assert "| rho 0.99 (authors) |" in (tmp_path / "ablations.md").read_text()


@pytest.mark.slow
def test_ceiling_small(tmp_path):
    from experiments.studies.ceiling import CeilingConfig, ceiling

    cfg = CeilingConfig(trials=8, held_out=8, iterations=1, population=3, elite=1)
    result = ceiling(tmp_path, cfg)
    assert set(result["searches"]) == {"teacher form, 9 rules", "MCOTSK from the clone"}
    assert set(result["references"]) == {"teacher (calibrated rules)", "Upwind", "Straight", "clone"}
    assert (tmp_path / "ceiling_mcotsk.pt").exists()
    again = ceiling(tmp_path, cfg)  # resumed: the searches are not run again
    name = "teacher form, 9 rules"
    assert again["searches"][name]["history"] == result["searches"][name]["history"]


def test_cells_resume_only_what_did_not_change(tmp_path):
    """A rerun reuses a cell only with the same settings, controllers and world: adding a controller or
    changing a cell's world recomputes (the cache once lacked a newly added controller)."""
    from experiments.studies.cells import run_cells

    path = tmp_path / "cells.json"
    cells = {"calm": make_config("paper_test", noise_gain=1.0), "wild": make_config("paper_test", noise_gain=5.0)}
    first = run_cells(path, {"s": 1}, cells, {"upwind": Upwind()}, 4, 0, progress=False)
    again = run_cells(path, {"s": 1}, cells, {"upwind": Upwind()}, 4, 0, progress=False)
    assert again == first
    more = run_cells(path, {"s": 1}, cells, {"upwind": Upwind(), "straight": Straight()}, 4, 0, progress=False)
    assert set(more["calm"]["policies"]) == {"upwind", "straight"}
    cells["wild"] = make_config("paper_test", noise_gain=4.0)
    changed = run_cells(path, {"s": 1}, cells, {"upwind": Upwind(), "straight": Straight()}, 4, 0, progress=False)
    assert changed["wild"]["config"]["plume"]["noise_gain"] == 4.0 and changed["calm"] == more["calm"]


@pytest.mark.parametrize("damage", [5.0, float("nan"), -1.0, "null", "not json"])
def test_a_damaged_cell_cache_is_recomputed_not_reported(tmp_path, damage):
    """A cached cell edited by hand (a rate of 500 %, NaN or -100 %) or a damaged file is never trusted."""
    from experiments.studies.cells import run_cells

    path = tmp_path / "cells.json"
    cells = {"calm": make_config("paper_test", noise_gain=1.0)}
    first = run_cells(path, {"s": 1}, cells, {"upwind": Upwind()}, 4, 0, progress=False)
    if isinstance(damage, float):
        saved = json.loads(path.read_text())
        saved["cells"]["calm"]["policies"]["upwind"]["success_rate"] = damage
        path.write_text(json.dumps(saved))
    else:
        path.write_text(damage)
    assert run_cells(path, {"s": 1}, cells, {"upwind": Upwind()}, 4, 0, progress=False) == first
