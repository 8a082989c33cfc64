"""The learning study's settings (``LearningConfig``), its arms and rewards, and ``World``: what one world of the
study is (``experiments.studies.learning`` runs it; ``experiments.studies.fuzzy_infotaxis`` builds the v1 worlds)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from experiments.executor import BACKENDS
from experiments.studies.memory import MemoryConfig
from mcofis.config import DDPGConfig, MCOTSKConfig
from mcofis.model import MCOTSK
from odor_marl.benchmark import SUITE, SUITE_V1
from odor_marl.checks import check_choice, check_int, check_names, check_number, check_text, coerce_numbers
from odor_marl.evaluation.controller import Controller
from odor_marl.world.config import SearchConfig

ARMS = ("bc", "dagger", "dagger + ddpg (paper)", "dagger + ddpg (horizon)", "dagger + ddpg (anchored)",
        "dagger + ppo", "dagger + ppo (central value)", "dagger + es", "ppo only", "cem")  # fmt: skip
#: The paper's world, calibrated (the teacher at the paper's ~85 %), beside the benchmark's tasks.
PAPER_WORLD = "paper_calibrated"
#: The learners' reward: "paper" (Eq. 14 as the task sets it: -10 for leaving the area, -1 a step) or "no early
#: exit" (ours): leaving costs the step penalty of every step, ``boundary_penalty = step_penalty * max_steps``, so
#: that ending an unsuccessful search by leaving the area is never worth more than searching to the step limit;
#: "no early exit, no shaping" (ours) also drops Eq. 14's shaping term (``SearchConfig.reward = "no shaping"``): -1 a
#: step until the source (+20) or the step limit, so the return counts only how soon a source is found.
REWARDS = ("paper", "no early exit", "no early exit, no shaping")
#: The clone's error on a turn output that spans a whole circle (the v1 worlds' ``direct`` turn in [-pi, pi]):
#: "mse", Eq. 6's plain error, or "circular" (ours, ``SupervisedConfig.circular``): the error wrapped, so that the
#: teacher's turns of +pi and -pi, one move, count as one.
TURN_LOSSES = ("mse", "circular")
#: DDPG with a horizon that fits a task of 80-150 steps (the ``ddpg.*`` section's defaults in this study).
HORIZON_DDPG = DDPGConfig(gamma=0.99, buffer_size=200_000, batch_size=128)


@dataclass(frozen=True)
class LearningConfig:
    """The tasks, ``seeds`` and ``arms``; each unit's sizes: teacher data, the actor's rules, every learner's
    ``budget`` of robot-steps (the paper-settings DDPG arm ``paper_budget``; ``ppo_worlds``, ``es_worlds``,
    ``ddpg_worlds`` episodes at once) on ``training_plumes`` recorded plume realisations (0: a fresh live plume
    every episode), the anchored DDPG arm's ``DDPGConfig.anchor`` (``ddpg_anchor``), the curve's points, the
    calibration trials (the teacher's tuning, DAgger's stop and the curves), the CEM's (as the memory study's) and
    the test trials; ``benchmark``: the ``odor-marl benchmark`` folder the report compares with; ``reward``: the
    learners' (``REWARDS``); ``turn_loss``: the clones' fit of a whole-circle turn
    (``TURN_LOSSES``; only the v1 worlds have one)."""

    tasks: tuple[str, ...] = SUITE + (PAPER_WORLD,)
    seeds: int = 5
    arms: tuple[str, ...] = ARMS
    teacher_trials: int = 100
    n_rules: int = 16
    budget: int = 1_000_000
    paper_budget: int = 30_000
    ppo_worlds: int = 64
    es_worlds: int = 128
    ddpg_worlds: int = 16
    ddpg_anchor: float = 1.6  # of 0.1, 0.4 (TD3+BC's) and 1.6, the best on search_team_v0's calibration trials
    training_plumes: int = 1000
    curve_points: int = 10
    calibration_trials: int = 200
    cem_trials: int = 100
    cem_iterations: int = 8
    cem_population: int = 24
    cem_elite: int = 6
    test_trials: int = 500
    benchmark: str = "results/benchmark"
    reward: str = "paper"
    turn_loss: str = "circular"
    backend: str = "sequential"
    address: str | None = None

    def __post_init__(self) -> None:
        coerce_numbers(self)
        object.__setattr__(self, "tasks", check_names("tasks", self.tasks, SUITE + (PAPER_WORLD,) + SUITE_V1))
        object.__setattr__(self, "arms", check_names("arms", self.arms, ARMS))
        check_text("benchmark", self.benchmark)
        self.memory()  # the shared settings (seeds, teacher data, rules, calibration, CEM, test trials), checked there
        for name in ("ppo_worlds", "es_worlds", "ddpg_worlds", "curve_points"):
            check_int(name, getattr(self, name), 1, 10**6)
        check_int("training_plumes", self.training_plumes, 0, 10**5)
        check_int("budget", self.budget, 1, 10**9)
        check_int("paper_budget", self.paper_budget, 1, 10**9)
        check_number("ddpg_anchor", self.ddpg_anchor, 0.0, 1e6, low_open=True)
        check_choice("backend", self.backend, BACKENDS)
        check_choice("reward", self.reward, REWARDS)
        check_choice("turn_loss", self.turn_loss, TURN_LOSSES)

    def memory(self) -> MemoryConfig:
        """The memory study's settings this study shares (teacher tuning, the CEM, the paper-budget DDPG arm)."""
        return MemoryConfig(tasks=SUITE, seeds=self.seeds, teacher_trials=self.teacher_trials,
                            n_rules=self.n_rules, calibration_trials=self.calibration_trials,
                            cem_trials=self.cem_trials, cem_iterations=self.cem_iterations,
                            cem_population=self.cem_population, cem_elite=self.cem_elite,
                            test_trials=self.test_trials)  # fmt: skip


@dataclass(frozen=True)
class World:
    """One world of the study: its training and test envs, its teacher in each, the actor's shape, its teacher
    data's trials, what describes the teacher, the from-scratch arm's start (a seed -> the authors' grid
    initialisation) and the actor's outputs that turn through a whole circle (``SupervisedConfig.circular``)."""

    train: SearchConfig
    test: SearchConfig
    teacher: Controller
    test_teacher: Controller
    actor: MCOTSKConfig
    teacher_trials: int
    about: dict
    grid_actor: Callable[[int], MCOTSK]
    whole_turns: tuple[int, ...] = ()


__all__ = ["ARMS", "HORIZON_DDPG", "PAPER_WORLD", "REWARDS", "TURN_LOSSES", "LearningConfig", "World"]
