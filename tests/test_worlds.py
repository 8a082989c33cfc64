"""The paper's two worlds (literal and calibrated), the seed plan that keeps trials apart, and the
calibration that picks the calibrated world's wind meander."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.studies.calibration import CalibrateConfig, calibrate, crossing
from odor_marl.seeds import (
    CALIBRATION_FIRST,
    TEST_OFFSET,
    TRAINING_OFFSET,
    WORLD_CALIBRATION_FIRST,
    check_test_trials,
    training_seeds,
)
from odor_marl.world.config import CALIBRATED_NOISE_GAIN, make_config


def test_test_envs_differ_from_training_in_plumes_not_in_the_start_box():
    train, test, wide = make_config("paper"), make_config("paper_test"), make_config("paper_wide_test")
    assert (test.start_x, test.start_y) == (train.start_x, train.start_y) == ((23.0, 27.0), (-2.0, 2.0))
    assert (wide.start_x, wide.start_y) == ((20.0, 30.0), (-3.0, 3.0))
    assert train.seed_offset == 0 and test.seed_offset == wide.seed_offset == TEST_OFFSET
    assert test.plume == train.plume and train.plume.noise_gain == 5.0  # the literal world keeps the paper's gain
    cal, cal_test = make_config("paper_calibrated"), make_config("paper_calibrated_test")
    assert cal.plume.noise_gain == cal_test.plume.noise_gain == CALIBRATED_NOISE_GAIN < 5.0
    assert cal_test.seed_offset == TEST_OFFSET and cal.start_x == train.start_x


def test_the_seed_blocks_never_meet():
    seeds, teacher_trials, test_trials, episodes = 25, 50, 200, 3000
    teacher = {s * teacher_trials + i for s in range(seeds) for i in range(teacher_trials)}
    plumes = set(range(seeds))  # the replayed training plumes (teacher-data realisations: training side)
    training = {x for s in range(seeds) for x in training_seeds(s, 0, episodes)}
    tests = {TEST_OFFSET + s * test_trials + i for s in range(seeds) for i in range(test_trials)}
    teacher_cal = {TEST_OFFSET + CALIBRATION_FIRST + i for i in range(1200)}
    world_cal = {TEST_OFFSET + WORLD_CALIBRATION_FIRST + i for i in range(1000)}
    blocks = [teacher | plumes, training, tests, teacher_cal, world_cal]
    for i, a in enumerate(blocks):
        for b in blocks[i + 1 :]:
            assert not a & b
    assert min(training) == TRAINING_OFFSET
    check_test_trials(25, 200)
    with pytest.raises(ValueError, match="calibration trials"):
        check_test_trials(26, 200)


def test_crossing_interpolates_the_monotone_fit():
    gains = np.array([1.0, 2.0, 3.0, 4.0])
    assert crossing(gains, np.array([0.95, 0.9, 0.8, 0.7]), 0.85) == pytest.approx(2.5)
    # A bump against the trend is pooled with its neighbour (isotonic fit 0.875, 0.875), then interpolated.
    assert crossing(gains, np.array([0.95, 0.85, 0.9, 0.7]), 0.85) == pytest.approx(3.0 + 0.025 / 0.175)
    assert crossing(gains, np.array([0.8, 0.7, 0.6, 0.5]), 0.85) is None
    assert crossing(gains, np.array([0.99, 0.95, 0.9, 0.9]), 0.85) is None


def test_calibrate_command_small_run_and_resume(tmp_path, capsys):
    from experiments.cli import main

    args = ["study", "calibrate", "--out", str(tmp_path), "--set", "trials=12", "gains=[1, 8]"]
    assert main(args) == 0
    out = capsys.readouterr().out
    result = json.loads((tmp_path / "calibration.json").read_text())
    assert [r["noise_gain"] for r in result["rows"]] == [1.0, 8.0] and "wind direction std" in out
    calm, wild = result["rows"]
    assert calm["wind_dir_std_deg"] < wild["wind_dir_std_deg"]  # the gain sets the meander
    stamp = (tmp_path / "cells.json").stat().st_mtime_ns
    again = calibrate(tmp_path, CalibrateConfig(trials=12, gains=(1.0, 8.0)), progress=False)
    assert again["rows"] == result["rows"] and (tmp_path / "cells.json").stat().st_mtime_ns == stamp  # resumed
