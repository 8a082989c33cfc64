"""``--set`` reaches every setting of a run's config tree, by bare name or by section, and refuses the rest."""

from __future__ import annotations

import pytest

from experiments.paper.reproduce import default_tree, envs
from experiments.settings import apply, field_names, parse_set


def test_set_reaches_every_section_of_the_reproduction():
    tree = default_tree()
    train_env, _ = envs(tree)
    for section, cfg in tree.items():
        for name in field_names(cfg):  # every field is reachable (set to its current value: a no-op)
            owner = cfg if section != "env" else train_env if hasattr(train_env, name) else train_env.plume
            current = getattr(owner, name)
            assert apply(tree, {f"{section}.{name}": current})[section] == (
                {name: current} if section == "env" else cfg
            )
    out = apply(tree, parse_set(["rho=0.99", "noise_gain=2.5", "train.episodes=40", "supervised.batch_size=64",
                                 "n_rules=6", "test_trials=50", "start_y=[-1, 1]",
                                 "world=paper_calibrated"]))  # fmt: skip
    assert out["ddpg"].rho == 0.99 and out["train"].episodes == 40 and out["supervised"].batch_size == 64
    assert out["model"].n_rules == 6 and out["reproduce"].test_trials == 50
    train, test = envs(out)
    assert train.plume.noise_gain == test.plume.noise_gain == 2.5 and train.start_y == test.start_y == (-1.0, 1.0)
    assert test.seed_offset > 0 and out["reproduce"].test_env_name == "paper_calibrated_test"
    assert tree["ddpg"].rho == 0.9  # the original tree is untouched


def test_set_refuses_unknown_and_ambiguous_keys():
    tree = default_tree()
    with pytest.raises(ValueError, match="unknown setting"):
        apply(tree, {"rhoo": 1})
    with pytest.raises(ValueError, match="ambiguous: say .*batch_size or .*batch_size"):
        apply(tree, {"batch_size": 8})
    with pytest.raises(ValueError, match="no section"):
        apply(tree, {"critic.hidden": 8})
    with pytest.raises(ValueError, match="outside the allowed range"):
        apply(tree, {"rho": 2.0})
    with pytest.raises(ValueError, match="key=value"):
        parse_set(["rho"])


def test_unknown_names_get_a_did_you_mean():
    from experiments.commands import policy
    from odor_marl.world.config import make_config

    with pytest.raises(ValueError, match=r"unknown setting \(did you mean 'noise_gain'\?\)"):
        apply({"search": make_config("paper")}, {"noise_gian": 2})
    with pytest.raises(ValueError, match=r"did you mean 'paper_test'\?"):
        make_config("papr_test")
    with pytest.raises(ValueError, match=r"did you mean 'upwind'\?"):
        policy("upwnd")
    with pytest.raises(ValueError, match=r"the sections are \['search'\]"):
        apply({"search": make_config("paper")}, {"zzzzz": 2})
