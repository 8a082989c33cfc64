"""DAgger (``mcofis.dagger``): the data set of one round on toy teachers, and a round on a benchmark task."""

from __future__ import annotations

import numpy as np

from baselines.constant import ConstantAction
from mcofis.config import DAggerConfig
from mcofis.dagger import dagger, labelled_rollouts
from odor_marl import make_config
from odor_marl.evaluation.datasets import collect_pairs


def test_one_round_labels_the_states_the_mixture_visits_with_the_teachers_actions():
    """beta = 0: the student drives, so the states are exactly those of the student's own rollouts
    (``collect_pairs``), each labelled with the teacher's action; beta = 1: the teacher's own data."""
    env = make_config("search_lateral_v0", action_model="direct")
    teacher, student = ConstantAction("direct", [0.3, 0.9]), ConstantAction("direct", [-0.2, 0.5])
    data = labelled_rollouts(student, teacher, env, trials=6, seed=40, beta=0.0)
    own = collect_pairs(student, env, trials=6, seed=40)
    np.testing.assert_array_equal(data["state"], own["state"])
    np.testing.assert_array_equal(data["action"], np.tile([0.3, 0.9], (len(own["state"]), 1)))
    assert not data["teacher_acted"].any()
    data = labelled_rollouts(student, teacher, env, trials=6, seed=40, beta=1.0)
    np.testing.assert_array_equal(data["state"], collect_pairs(teacher, env, trials=6, seed=40)["state"])
    half = labelled_rollouts(student, teacher, env, trials=6, seed=40, beta=0.5)["teacher_acted"]
    assert 0.35 < half.mean() < 0.65


def test_a_round_adds_the_visited_states_and_keeps_the_best_student(memory_clone, memory_teacher):
    clone, env = memory_clone
    pairs = collect_pairs(memory_teacher, env, 4, 0)
    scores = iter([0.1, 0.3])  # round 0 (the clone), round 1

    student, history = dagger(clone, pairs, memory_teacher, env, lambda c: next(scores), teacher_score=0.5,
                              cfg=DAggerConfig(iterations=1, trials=5, beta=0.5))  # fmt: skip
    assert [h["round"] for h in history] == [0, 1] and history[1]["beta"] == 0.5
    assert history[1]["pairs"] > len(pairs["state"]) and history[1]["calibration_success"] == 0.3
    assert student is not clone
    # Within tolerance of the teacher already: no round is run and the clone is kept.
    student, history = dagger(clone, pairs, memory_teacher, env, lambda c: 0.49, teacher_score=0.5)
    assert student is clone and len(history) == 1
