"""DAgger (Ross, Gordon and Bagnell 2011) for the supervised stage: the teacher labels the states the student visits.

Behaviour cloning (``mcofis.supervised``, the paper's arm) fits the teacher's actions on the teacher's own states;
in closed loop the student's small errors take it to states the teacher never visited (covariate shift). DAgger
rolls out a mixture, each robot's action at each step the teacher's with probability beta and the student's
otherwise, records the teacher's action at every state reached (the teacher keeps its own memory along the
mixture's trajectory), adds these pairs to the data set and refits the student (warm-started, the same
early-stopped MSE fit), with beta decaying per round. The student kept is the one with the best calibration
success (round 0 is the clone); the rounds stop once it is within ``tolerance`` of the teacher's.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from mcofis.config import DAggerConfig, SupervisedConfig
from mcofis.controller import ActorController
from mcofis.model import MCOTSK
from mcofis.supervised import train_supervised
from odor_marl.evaluation.controller import Controller
from odor_marl.evaluation.rollout import rollout
from odor_marl.world.config import SearchConfig
from odor_marl.world.core import SearchCore


def labelled_rollouts(student: Controller, teacher: Controller, config: SearchConfig, trials: int, seed: int,
                      beta: float) -> dict[str, np.ndarray]:  # fmt: skip
    """``trials`` episodes (world seeds ``seed``, ..., ``seed + trials - 1``) of the beta-mixture of teacher and
    student; one row per running robot and step: ``state`` (n, D) the observation, ``action`` (n, A) the
    teacher's action there in [-1, 1], ``teacher_acted`` (n,) whether the teacher's action was taken. The
    mixture's coin flips come from ``seed`` alone."""
    if student.action_model != teacher.action_model:
        raise ValueError(f"the student acts in {student.action_model!r}, the teacher in {teacher.action_model!r}")
    config = replace(config, action_model=teacher.action_model)
    core, rng = SearchCore(config, batch_size=trials), np.random.default_rng([seed, trials])
    teacher.reset(trials, config.n_robots)
    student.reset(trials, config.n_robots)
    rows: dict[str, list] = {"state": [], "action": [], "teacher_acted": []}

    def mixture(obs: np.ndarray, sensed) -> np.ndarray:
        label, own = teacher.act(obs, sensed), student.act(obs, sensed)
        coin = rng.random(obs.shape[:2]) < beta
        b, n = np.nonzero(core.active)
        rows["state"].append(obs[b, n])
        rows["action"].append(label[b, n])
        rows["teacher_acted"].append(coin[b, n])
        return np.where(coin[..., None], label, own)

    for _ in rollout(core, mixture, seed + np.arange(trials)):
        pass
    return {k: np.concatenate(v) for k, v in rows.items()}


def dagger(clone: MCOTSK, pairs: dict[str, np.ndarray], teacher: Controller, config: SearchConfig,
           score: Callable[[Controller], float], teacher_score: float, cfg: DAggerConfig | None = None,
           supervised: SupervisedConfig | None = None,
           first_seed: int = 10**6) -> tuple[MCOTSK, list[dict]]:  # fmt: skip
    """DAgger from ``clone`` (fitted to the teacher's ``pairs``: ``state``, ``action``) on ``config``'s training
    worlds; round i's episodes have seeds ``first_seed + (i - 1) * trials`` on. ``score``: a controller's
    calibration success, ``teacher_score`` the teacher's. Returns the best student and per round its beta,
    data-set size and calibration success."""
    cfg, supervised = cfg or DAggerConfig(), supervised or SupervisedConfig()
    states, actions = [pairs["state"]], [pairs["action"]]
    student = kept = clone
    best = score(ActorController(clone))
    history = [{"round": 0, "beta": 1.0, "pairs": int(len(states[0])), "calibration_success": best}]
    for i in range(1, cfg.iterations + 1):
        if best >= teacher_score - cfg.tolerance:
            break
        beta = cfg.beta * cfg.beta_decay ** (i - 1)
        new = labelled_rollouts(ActorController(student), teacher, config, cfg.trials,
                                first_seed + (i - 1) * cfg.trials, beta)  # fmt: skip
        states.append(new["state"])
        actions.append(new["action"])
        student, _ = train_supervised(np.concatenate(states), np.concatenate(actions),
                                      config=replace(supervised, seed=supervised.seed + i),
                                      model=copy.deepcopy(student))  # fmt: skip
        rate = score(ActorController(student))
        history.append({"round": i, "beta": beta, "pairs": int(sum(map(len, states))), "calibration_success": rate})
        if rate > best:
            best, kept = rate, student
    return kept, history
