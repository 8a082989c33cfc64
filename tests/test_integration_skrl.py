"""skrl's IPPO on the frozen ParallelEnv (examples/skrl_ippo.py), through skrl's PettingZoo wrapper."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.integration

pytest.importorskip("skrl")


def test_skrl_ippo_smoke(capsys, load_example):
    # two updates, one finished episode
    assert load_example("skrl_ippo").main(["--timesteps", "200", "--rollouts", "100"]) == 0
    out = capsys.readouterr().out
    assert "mean episode reward" in out and "Policy loss (robot_0)" in out
