"""Fuzzy infotaxis: a v1 world of the learning study where space-aware infotaxis teaches an MCOTSK that reads the
belief (``odor_marl.world.belief``) instead of keeping one, with the direct action model.

The teacher keeps a Bayesian belief over the source position and moves to reduce its expected entropy; the actor
sees its reading, the nine numbers that summarise the same belief in its own frame and its time since a detection,
neither its position nor the wind, so the decision is the actor's own. Both keep one belief, at the teacher's
calibration-best detection threshold.
"""

from __future__ import annotations

import math
from pathlib import Path

import torch

from experiments.cache import cached_json
from experiments.studies.benchmark import infotaxis_for, tune_infotaxis
from experiments.studies.learning_config import LearningConfig, World
from mcofis.config import MCOTSKConfig
from mcofis.model import MCOTSK
from odor_marl import numerics
from odor_marl.evaluation.monte_carlo import record_batches
from odor_marl.seeds import BENCHMARK_FIRST
from odor_marl.world.actions import ACTION_MODELS
from odor_marl.world.config import make_config
from odor_marl.world.detection import stored_detection_map
from odor_marl.world.observations import feature_bounds, feature_names
from odor_marl.world.tasks import task

#: What the fuzzy-infotaxis actor of a v1 task observes: its reading, the belief's nine numbers in its own frame
#: (``odor_marl.world.belief``: entropy, the mean's offset along and left, the spread, the mass ahead / left / behind
#: / right, the hit chance here) and its time since the last detection.
BELIEF_ACTOR = ("concentration", "belief", "since_detection")


def infotaxis_world(out: Path, name: str, cfg: LearningConfig) -> World:
    """v1 task ``name`` (its robots know their position, its source is drawn per episode) for fuzzy infotaxis: the
    teacher is space-aware infotaxis, its detection threshold chosen on the calibration trials (cached in
    ``out/NAME/teacher.json``); the actor an MCOTSK (Eqs. 1-5, no LayerNorm or ReLU) with the direct action model
    on ``BELIEF_ACTOR``, its belief kept at the teacher's threshold, so that the two read the same belief; its turn
    (a whole circle at the default ``max_turn`` = pi) is fitted with the circular error unless
    ``cfg.turn_loss = "mse"``."""
    plain = make_config(task(name).test)
    detection, n = stored_detection_map(plain), cfg.calibration_trials
    key = {"task": plain.to_dict(), "trials": n, "detection": detection.world, "numerics": numerics.record()}

    def tune() -> dict:
        plumes = list(record_batches(plain, n, BENCHMARK_FIRST))
        return {"teacher": "space-aware infotaxis", **tune_infotaxis(plain, detection, True, plumes)}

    tuned = cached_json(out / name / "teacher.json", key, "teacher", tune)
    threshold = tuned["params"][0]
    fields = {"observations": BELIEF_ACTOR, "n_neighbours": 0, "action_model": "direct", "belief_threshold": threshold}
    train, test = make_config(name, **fields), make_config(task(name).test, **fields)
    names, model = feature_names(train), ACTION_MODELS["direct"]
    actor = MCOTSKConfig(n_inputs=len(names), n_rules=cfg.n_rules, n_outputs=2, layer_norm=False, relu=False,
                         output_bounds=model.bounds(train), output_names=model.names, input_names=names,
                         action_model="direct")  # fmt: skip

    def grid(seed: int) -> MCOTSK:  # the RL-only start: the authors' grid over the inputs' bounds
        torch.manual_seed(seed)
        (start := MCOTSK(actor)).init_grid(tuple(zip(*(b.tolist() for b in feature_bounds(train)), strict=True)))
        return start

    whole = (0,) if train.max_turn == math.pi else ()  # the turn spans [-pi, pi]: +-pi is one move
    return World(train, test, infotaxis_for(train, detection, threshold, True),
                 infotaxis_for(test, detection, threshold, True), actor, cfg.teacher_trials, tuned, grid,
                 whole)  # fmt: skip


__all__ = ["BELIEF_ACTOR", "infotaxis_world"]
